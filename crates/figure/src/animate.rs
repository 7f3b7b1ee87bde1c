//! The episode as a GIF for slides: each step drawn as a small figure (frame | depth map |
//! matrix, with the label and each run's action as its caption), rendered through the same
//! SVG path as every figure and quantised to one fixed palette, so the same inputs give the
//! same bytes and no frame needs a palette search.

use std::path::Path;

use anyhow::bail;

use super::output::{Figure, write_bytes};
use super::panels::Style;
use super::panels::actions::{short, tick};
use super::panels::images::{self, DepthPicture};
use super::source::{EpisodeData, StepInputs};
use super::step::MARGIN;
use super::svg::{Anchor, Span, Svg};
use super::theme::Look;
use agrivln_depth::MatrixSize;
use agrivln_eval::Params;

/// Steps in one animation at most (a long episode is cut there, and said).
pub(crate) const MAX_FRAMES: usize = 3000;
/// The animation's picture panels' width in user units.
pub(crate) const PANEL_W: f32 = 320.0;

/// How an animation looks and plays.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnimateOptions {
    /// Light or dark.
    pub look: Look,
    /// Body font size (user units); the animation uses 70 % of it.
    pub font_size: f32,
    /// The depth matrix size.
    pub matrix: MatrixSize,
    /// Playback speed: 1 = real time (one step per 0.2 s).
    pub speed: f32,
    /// Width in pixels (default: the natural width).
    pub width: Option<u32>,
    /// Draw every n-th step (1: all); each frame then lasts n steps, so time runs true.
    pub every: usize,
}

impl Default for AnimateOptions {
    fn default() -> Self {
        AnimateOptions {
            look: Look::Light,
            font_size: 18.0,
            matrix: MatrixSize { cols: 16, rows: 9 },
            speed: 1.0,
            width: None,
            every: 1,
        }
    }
}

/// The fixed palette: 6 levels of red × 7 of green × 6 of blue (green, to which the eye is
/// most sensitive, gets the extra level).
pub fn palette() -> Vec<u8> {
    let mut p = Vec::with_capacity(252 * 3);
    for r in 0..6u32 {
        for g in 0..7u32 {
            for b in 0..6u32 {
                p.extend_from_slice(&[
                    (r * 255 / 5) as u8,
                    (g * 255 / 6) as u8,
                    (b * 255 / 5) as u8,
                ]);
            }
        }
    }
    p
}

/// The palette index nearest to a colour (per channel, which on a cube is the nearest).
pub(crate) fn index_of(r: u8, g: u8, b: u8) -> u8 {
    let q = |v: u8, levels: u32| (v as u32 * (levels - 1) + 127) / 255;
    (q(r, 6) * 42 + q(g, 7) * 6 + q(b, 6)) as u8
}

/// Draws one step of the animation.
pub fn frame_figure(data: &EpisodeData, inp: &StepInputs, opts: &AnimateOptions) -> Figure {
    let st = Style {
        palette: opts.look.palette(),
        font: (opts.font_size * 0.7).clamp(6.0, 42.0),
    };
    let units = data.depth.units();
    let pic = inp.depth.as_ref().map(|d| DepthPicture::new(d, units));
    let ph = (PANEL_W * 9.0 / 16.0).round();
    let gap = 16.0;
    let extra = images::depth_extra(&st, pic.as_ref().ok());
    let w = 2.0 * MARGIN + 3.0 * PANEL_W + extra + 2.0 * gap;
    let mut svg = Svg::new(w, 100.0);
    svg.rect(0.0, 0.0, w, 1.0e5, &st.palette.background.hex(), None);
    let y = MARGIN * 0.6;
    images::frame(
        &mut svg,
        &st,
        MARGIN,
        y,
        PANEL_W,
        ph,
        &inp.frame_jpeg,
        &format!("{} · {}", data.episode.id, inp.key),
    );
    let x2 = MARGIN + PANEL_W + gap;
    images::depth_map(
        &mut svg,
        &st,
        x2,
        y,
        PANEL_W,
        ph,
        pic.as_ref().map_err(|e| e.as_str()),
        "Depth map",
    );
    let x3 = x2 + PANEL_W + extra + gap;
    let d = match (&inp.depth, &pic) {
        (Ok(d), Ok(p)) => Ok((d, p)),
        (Err(e), _) => Err(e.as_str()),
        (_, Err(e)) => Err(e.as_str()),
    };
    images::matrix(
        &mut svg,
        &st,
        x3,
        y,
        PANEL_W,
        ph,
        d,
        opts.matrix,
        &format!("Matrix {}×{}", opts.matrix.cols, opts.matrix.rows),
    );
    // The caption: the label, then each run's action with its judge.
    let mut cy = y + st.title_band() + ph + st.font * 1.6;
    let label = data
        .episode
        .labels
        .action_at(inp.key.seconds())
        .map_or("(none)", |a| short(a.as_str()));
    let mut spans = vec![Span {
        text: format!("label {label}"),
        mark: None,
    }];
    for r in &data.runs {
        let (text, ok) = match r.at(inp.key) {
            Some((p, ok)) => (
                p.action.as_deref().map_or("(no action)", short).to_string(),
                Some(ok),
            ),
            None => ("(no prediction)".into(), None),
        };
        spans.push(Span {
            text: format!("   {}: ", r.name),
            mark: None,
        });
        spans.push(Span {
            text: format!(
                "{text}{}",
                ok.map_or(String::new(), |ok| format!(" {}", tick(ok)))
            ),
            mark: ok.map(|ok| {
                if ok {
                    st.palette.right
                } else {
                    st.palette.wrong
                }
            }),
        });
    }
    svg.spans(MARGIN, cy, st.font, st.palette.text, Anchor::Start, &spans);
    cy += st.font * 0.8;
    svg.set_height((cy + MARGIN * 0.6).round());
    Figure::new(svg)
}

/// Encodes every step of the episode as a looping GIF; `progress(done, total)` is called as
/// frames are drawn. Returns the GIF bytes and the number of frames.
pub(crate) fn gif_bytes(
    data: &EpisodeData,
    opts: &AnimateOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> anyhow::Result<(Vec<u8>, usize)> {
    let every = opts.every.max(1);
    let mut keys: Vec<_> = data
        .episode
        .step_keys()
        .into_iter()
        .step_by(every)
        .collect();
    if keys.len() > MAX_FRAMES {
        agrivln_core::say!(
            "note: the animation stops after {MAX_FRAMES} of {} steps",
            keys.len()
        );
        keys.truncate(MAX_FRAMES);
    }
    if keys.is_empty() {
        bail!("{} has no steps to animate", data.episode.id);
    }
    // One step lasts `interval` seconds; GIF delays are in hundredths.
    let step_s = Params::default().interval as f32;
    let delay = ((step_s * every as f32 * 100.0 / opts.speed)
        .round()
        .min(60_000.0) as u16)
        .max(2);
    let pal = palette();
    let mut size = None;
    let mut enc: Option<gif::Encoder<Vec<u8>>> = None;
    {
        for (i, &k) in keys.iter().enumerate() {
            let inp = data.inputs(k)?;
            let pm = frame_figure(data, &inp, opts).pixmap(opts.width)?;
            let (w, h) = (pm.width(), pm.height());
            let (w16, h16) = (u16::try_from(w)?, u16::try_from(h)?);
            if enc.is_none() {
                size = Some((w16, h16));
                let mut e = gif::Encoder::new(Vec::new(), w16, h16, &pal)?;
                e.set_repeat(gif::Repeat::Infinite)?;
                enc = Some(e);
            }
            // Every step has the same layout; a step whose caption wraps differently is
            // drawn into the first step's size.
            let (fw, fh) = size.expect("set above");
            let mut idx = vec![index_of(255, 255, 255); fw as usize * fh as usize];
            for (y, row) in pm.pixels().chunks(w as usize).enumerate().take(fh as usize) {
                for (x, p) in row.iter().enumerate().take(fw as usize) {
                    let c = p.demultiply();
                    idx[y * fw as usize + x] = index_of(c.red(), c.green(), c.blue());
                }
            }
            let mut frame = gif::Frame {
                width: fw,
                height: fh,
                buffer: std::borrow::Cow::Owned(idx),
                delay,
                ..Default::default()
            };
            frame.dispose = gif::DisposalMethod::Keep;
            enc.as_mut().expect("set above").write_frame(&frame)?;
            progress(i + 1, keys.len());
        }
    }
    let out = enc.expect("at least one frame").into_inner()?;
    Ok((out, keys.len()))
}

/// Writes the animation atomically to `path`; returns the number of frames.
pub fn write_gif(
    data: &EpisodeData,
    opts: &AnimateOptions,
    path: &Path,
    progress: &mut dyn FnMut(usize, usize),
) -> anyhow::Result<usize> {
    let (bytes, n) = gif_bytes(data, opts, progress)?;
    write_bytes(path, &bytes)?;
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_palette_maps_colours_to_their_nearest_entry() {
        let p = palette();
        assert_eq!(p.len(), 252 * 3);
        for (r, g, b) in [(0, 0, 0), (255, 255, 255), (255, 0, 0), (120, 190, 240)] {
            let i = index_of(r, g, b) as usize * 3;
            let e = &p[i..i + 3];
            assert!((e[0] as i32 - r as i32).abs() <= 26, "{e:?}");
            assert!((e[1] as i32 - g as i32).abs() <= 22, "{e:?}");
            assert!((e[2] as i32 - b as i32).abs() <= 26, "{e:?}");
        }
        assert_eq!(index_of(255, 255, 255), 251);
    }
}
