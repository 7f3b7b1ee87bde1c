//! The picture panels: the frame, the depth map with its colour bar, and the depth matrix.
//! The depth map is the PNG `agrivln depth render` writes, byte for byte, embedded at one
//! user unit per pixel, so at a figure's natural size the PNG output shows its exact pixels.

use ndarray::Array2;

use super::Style;
use crate::font::Metrics;
use crate::svg::{Anchor, Rgb, Svg};
use agrivln_depth::map::map_range;
use agrivln_depth::{Colormap, DepthMatrix, MatrixSize, Units, encode_png, render_depth_map};

/// The side of the colour bar's strip.
const BAR_W: f32 = 16.0;
/// Space between the map and its colour bar.
const BAR_GAP: f32 = 12.0;

/// A depth array made ready for drawing: the map's PNG bytes, the range its colours span.
#[derive(Debug, Clone)]
pub struct DepthPicture {
    /// The depth map PNG, as `agrivln depth render` writes it.
    pub png: Vec<u8>,
    /// Its size in pixels.
    pub size: (usize, usize),
    /// The values at the ends of the colour table (after the percentile clip), if any.
    pub range: Option<(f32, f32)>,
    /// What the values are.
    pub units: Units,
}

impl DepthPicture {
    /// Renders the map with turbo_r (the runner's and `depth render`'s default).
    pub fn new(depth: &Array2<f32>, units: Units) -> DepthPicture {
        let (h, w) = depth.dim();
        let range = map_range(depth)
            .map(|r| (r.min, r.max))
            .filter(|(lo, hi)| hi > lo);
        DepthPicture {
            png: encode_png(&render_depth_map(depth, Colormap::TURBO_R)),
            size: (w, h),
            range,
            units,
        }
    }
}

/// The colour a value gets in a map spanning `lo..hi`, by the map's own index rule.
pub(crate) fn colour_of(v: f64, range: Option<(f32, f32)>) -> Rgb {
    let table = Colormap::TURBO_R.table();
    let Some((lo, hi)) = range else {
        return Rgb(255, 255, 255);
    };
    if !v.is_finite() {
        return Rgb(255, 255, 255);
    }
    let c = (v as f32).clamp(lo, hi);
    let x = (c - lo) / (hi - lo);
    Rgb::from_bytes(table[((x * 256.0) as usize).min(255)])
}

/// The frame panel at `(x, y)`, `w × h` for the picture.
#[allow(clippy::too_many_arguments)]
pub fn frame(svg: &mut Svg, st: &Style, x: f32, y: f32, w: f32, h: f32, jpeg: &[u8], title: &str) {
    svg.open_group("panel-frame");
    svg.text(
        x,
        y + st.title(),
        st.title(),
        st.palette.text,
        Anchor::Start,
        title,
    );
    let top = y + st.title_band();
    svg.image("frame", x, top, w, h, "image/jpeg", jpeg, false);
    svg.rect(x, top, w, h, "none", Some((st.palette.rule, 1.0)));
    svg.close_group();
}

/// The width a depth panel needs beside its `w`-wide map (the colour bar and its labels).
pub(crate) fn depth_extra(st: &Style, pic: Option<&DepthPicture>) -> f32 {
    let labels = pic
        .and_then(|p| p.range.map(|r| (r, p.units)))
        .map(|(r, u)| {
            ticks(r, u)
                .iter()
                .map(|(_, s)| Metrics::get().width(s, st.font * 0.8))
                .fold(0.0, f32::max)
        })
        .unwrap_or(0.0);
    (BAR_GAP + BAR_W + 6.0 + labels).ceil()
}

/// Tick values and labels of the colour bar: round values (multiples of 1, 2, 2.5 or 5
/// times a power of ten, three to six of them) inside the bar's range, so that a reader
/// reads 10 m, 20 m, 30 m rather than 11.2, 8.6, 5.9 m; one tick at `lo` for a flat range.
fn ticks((lo, hi): (f32, f32), units: Units) -> Vec<(f32, String)> {
    let (lo64, hi64) = (f64::from(lo), f64::from(hi));
    let label = |v: f64, digits: usize| {
        let s = format!("{v:.digits$}");
        if units == Units::Metres {
            format!("{s} m")
        } else {
            s
        }
    };
    let span = hi64 - lo64;
    if !(span.is_finite() && span > 0.0) {
        return vec![(lo, label(lo64, 2))];
    }
    let (step, digits) = round_step(span / 5.0);
    // f32 ends (1.2 is 1.2000000477): a tick on the end itself is kept.
    let first = (lo64 / step - 1e-6).ceil();
    let last = (hi64 / step + 1e-6).floor();
    (first as i64..=last as i64)
        .map(|k| {
            let v = k as f64 * step;
            (v as f32, label(v, digits))
        })
        .collect()
}

/// The smallest round step (1, 2, 2.5 or 5 times a power of ten) of at least `raw`, and the
/// decimals its multiples need.
fn round_step(raw: f64) -> (f64, usize) {
    let e = raw.log10().floor();
    let p = 10f64.powf(e);
    let (m, extra) = [(1.0, 0), (2.0, 0), (2.5, 1), (5.0, 0), (10.0, 0)]
        .into_iter()
        .find(|(m, _)| m * p >= raw * (1.0 - 1e-9))
        .unwrap_or((10.0, 0));
    let power = if m == 10.0 { e + 1.0 } else { e };
    let digits = (-power).max(0.0) as usize + extra;
    (m * p, digits)
}

/// The depth map panel: map `w × h` at `(x, y)` below its title, colour bar to its right.
/// `Err` draws the reason in place of the map.
#[allow(clippy::too_many_arguments)]
pub(crate) fn depth_map(
    svg: &mut Svg,
    st: &Style,
    x: f32,
    y: f32,
    w: f32,
    h: f32,
    pic: Result<&DepthPicture, &str>,
    title: &str,
) {
    svg.open_group("panel-depth");
    svg.text(
        x,
        y + st.title(),
        st.title(),
        st.palette.text,
        Anchor::Start,
        title,
    );
    let top = y + st.title_band();
    match pic {
        Ok(p) => {
            svg.image("depth-map", x, top, w, h, "image/png", &p.png, true);
            colour_bar(svg, st, x + w + BAR_GAP, top, h, p);
        }
        Err(why) => missing(svg, st, x, top, w, h, why),
    }
    svg.rect(x, top, w, h, "none", Some((st.palette.rule, 1.0)));
    svg.close_group();
}

fn colour_bar(svg: &mut Svg, st: &Style, x: f32, y: f32, h: f32, p: &DepthPicture) {
    svg.open_group("colour-bar");
    // The 256 table entries as a 1×256 image, far (the table's end) at the top as matplotlib
    // draws a colour bar.
    let table = Colormap::TURBO_R.table();
    let mut img = image::RgbImage::new(1, 256);
    for (i, c) in table.iter().enumerate() {
        img.put_pixel(0, 255 - i as u32, image::Rgb(*c));
    }
    svg.image(
        "colour-bar-image",
        x,
        y,
        BAR_W,
        h,
        "image/png",
        &encode_png(&img),
        true,
    );
    svg.rect(x, y, BAR_W, h, "none", Some((st.palette.rule, 1.0)));
    let size = st.font * 0.8;
    match p.range {
        Some(r) => {
            for (v, label) in ticks(r, p.units) {
                let ty = y + h - (v - r.0) / (r.1 - r.0) * h;
                svg.line(x + BAR_W, ty, x + BAR_W + 4.0, ty, st.palette.muted, 1.0);
                svg.text(
                    x + BAR_W + 6.0,
                    ty + size * 0.35,
                    size,
                    st.palette.muted,
                    Anchor::Start,
                    &label,
                );
            }
        }
        None => svg.text(
            x + BAR_W + 6.0,
            y + h / 2.0,
            size,
            st.palette.muted,
            Anchor::Start,
            "constant",
        ),
    }
    if p.units == Units::Relative {
        svg.text(
            x,
            y + h + size * 1.3,
            size,
            st.palette.muted,
            Anchor::Start,
            "relative",
        );
    }
    svg.close_group();
}

/// The depth matrix as a grid of cells coloured like the map, each with its value (as the
/// model reads it) where the cell is large enough.
#[allow(clippy::too_many_arguments)]
pub fn matrix(
    svg: &mut Svg,
    st: &Style,
    x: f32,
    y: f32,
    w: f32,
    h: f32,
    depth: Result<(&Array2<f32>, &DepthPicture), &str>,
    size: MatrixSize,
    title: &str,
) {
    svg.open_group("panel-matrix");
    svg.text(
        x,
        y + st.title(),
        st.title(),
        st.palette.text,
        Anchor::Start,
        title,
    );
    let top = y + st.title_band();
    let m = depth.and_then(|(d, p)| {
        DepthMatrix::sample_size(d, size)
            .map(|m| (m, p))
            .map_err(|_| "the depth array does not fit this matrix size")
    });
    match m {
        Ok((m, p)) => {
            let (cols, rows) = (m.cols().max(1), m.rows().max(1));
            let cw = w / cols as f32;
            let ch = h / rows as f32;
            let texts: Vec<Vec<String>> = m
                .values
                .iter()
                .map(|r| r.iter().map(|&v| agrivln_core::pyfloat::repr(v)).collect())
                .collect();
            let widest = texts
                .iter()
                .flatten()
                .map(|s| s.chars().count())
                .max()
                .unwrap_or(1)
                .max(1);
            let fs = (ch * 0.4).min(cw * 0.9 / (widest as f32 * 0.64));
            for (r, row) in m.values.iter().enumerate() {
                for (c, &v) in row.iter().enumerate() {
                    let fill = colour_of(v, p.range);
                    let (cx, cy) = (x + c as f32 * cw, top + r as f32 * ch);
                    svg.rect(
                        cx,
                        cy,
                        cw,
                        ch,
                        &fill.hex(),
                        Some((st.palette.background, 0.5)),
                    );
                    if fs >= 5.0 {
                        svg.text(
                            cx + cw / 2.0,
                            cy + ch / 2.0 + fs * 0.36,
                            fs,
                            st.ink_over(fill),
                            Anchor::Middle,
                            &texts[r][c],
                        );
                    }
                }
            }
        }
        Err(why) => missing(svg, st, x, top, w, h, why),
    }
    svg.rect(x, top, w, h, "none", Some((st.palette.rule, 1.0)));
    svg.close_group();
}

/// A grey box saying why a picture is missing.
fn missing(svg: &mut Svg, st: &Style, x: f32, y: f32, w: f32, h: f32, why: &str) {
    let grey = Rgb(128, 128, 128);
    svg.rect(x, y, w, h, &st.palette.rule.hex(), None);
    let lines = crate::wrap::wrap(why, &[], w - 20.0, st.font * 0.85, 4);
    for (i, l) in lines.iter().enumerate() {
        svg.spans(
            x + w / 2.0,
            y + h / 2.0 + (i as f32 - lines.len() as f32 / 2.0 + 0.8) * st.font * 1.1,
            st.font * 0.85,
            if st.palette.rule.luminance() > 0.5 {
                Rgb(40, 40, 40)
            } else {
                grey
            },
            Anchor::Middle,
            l,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colour_bar_ticks_fall_on_round_values() {
        let values = |r| {
            ticks(r, Units::Metres)
                .into_iter()
                .map(|(_, l)| l)
                .collect::<Vec<_>>()
        };
        assert_eq!(values((0.5, 11.2)), ["2.5 m", "5.0 m", "7.5 m", "10.0 m"]);
        assert_eq!(values((3.1, 35.0)), ["10 m", "20 m", "30 m"]);
        assert_eq!(values((0.5, 80.0)), ["20 m", "40 m", "60 m", "80 m"]);
        assert_eq!(values((1.2, 1.9)), ["1.2 m", "1.4 m", "1.6 m", "1.8 m"]);
        assert_eq!(values((2.0, 2.0)), ["2.00 m"]);
        let rel = ticks((0.0, 1.0), Units::Relative);
        assert_eq!(
            rel.iter().map(|(_, l)| l.as_str()).collect::<Vec<_>>(),
            ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]
        );
        // Every tick lies inside the bar's range.
        for (lo, hi) in [(0.5f32, 11.2f32), (3.1, 35.0), (0.013, 0.091)] {
            for (v, l) in ticks((lo, hi), Units::Metres) {
                assert!(v >= lo - 1e-6 && v <= hi + 1e-6, "{l} outside {lo}–{hi}");
            }
        }
    }
}
