//! `eval --plot`: the evaluation as a figure — SR and NE per scene and per complexity split,
//! one bar per run with the evaluator's confidence intervals as whiskers (crates/eval/src/
//! uncertainty.rs computes them; nothing is recomputed here), the per-episode NE of each
//! run and the stop-time error (predicted stop − label stop) as box plots. Drawn with the
//! same SVG builder and font as every figure; runs differ by lightness and by pattern, so
//! the figure reads in greyscale.

use super::output::Figure;
use super::panels::Style;
use super::panels::actions::{clip, protocol_name};
use super::svg::{Anchor, Rgb, Svg, num};
use super::theme::Look;
use agrivln_core::episode::Place;
use agrivln_core::run::StopType;
use agrivln_eval::stats::Interval;
use agrivln_eval::uncertainty::{Split, Uncertainty};
use agrivln_eval::{Aggregate, Protocol, RunEvaluation};

/// Run fills: far apart in lightness (dark, light, mid, …) as well as in hue.
const FILLS: [Rgb; 6] = [
    Rgb(31, 58, 110),
    Rgb(150, 200, 240),
    Rgb(214, 120, 40),
    Rgb(235, 220, 120),
    Rgb(110, 40, 100),
    Rgb(120, 170, 110),
];

/// What the plot is of (for its title).
#[derive(Debug, Clone)]
pub(crate) struct PlotContext {
    /// The dataset as given.
    pub dataset: String,
    pub protocol: Protocol,
}

/// One bar: value and interval.
#[derive(Debug, Clone, Copy)]
struct Bar {
    value: f64,
    ci: Option<Interval>,
    /// An NE that counts no-stop episodes as 0 m (marked ‡, as `agrivln eval` marks it).
    no_stop_zeros: bool,
}

/// The fill reference of run `i` (a pattern from the defs).
fn fill(i: usize) -> String {
    format!("url(#run{i})")
}

/// Pattern definitions: run 0 solid, then hatches, dots and crosses over the run's colour.
fn patterns(svg: &mut Svg, n: usize) {
    for i in 0..n {
        let c = FILLS[i % FILLS.len()];
        let ink = if c.luminance() > 0.5 {
            "#000000"
        } else {
            "#ffffff"
        };
        let overlay = match i % 4 {
            0 => String::new(),
            1 => format!("<path d=\"M0,8 L8,0\" stroke=\"{ink}\" stroke-width=\"1.2\"/>"),
            2 => format!("<circle cx=\"4\" cy=\"4\" r=\"1.4\" fill=\"{ink}\"/>"),
            _ => format!("<path d=\"M0,0 L8,8 M0,8 L8,0\" stroke=\"{ink}\" stroke-width=\"1\"/>"),
        };
        svg.def(&format!(
            "<pattern id=\"run{i}\" width=\"8\" height=\"8\" patternUnits=\"userSpaceOnUse\"><rect width=\"8\" height=\"8\" fill=\"{}\"/>{overlay}</pattern>",
            c.hex()
        ));
    }
}

/// A "nice" upper end for an axis starting at 0.
fn nice_max(v: f64) -> f64 {
    if !(v.is_finite()) || v <= 0.0 {
        return 1.0;
    }
    let p = 10f64.powf(v.log10().floor());
    for m in [1.0, 2.0, 4.0, 5.0, 8.0, 10.0] {
        if m * p >= v {
            return m * p;
        }
    }
    10.0 * p
}

/// Axes of a panel: the box, horizontal grid lines with labels from `lo` to `hi`.
#[allow(clippy::too_many_arguments)]
fn axes(svg: &mut Svg, st: &Style, x: f32, y: f32, w: f32, h: f32, lo: f64, hi: f64) {
    let f = st.font * 0.75;
    for i in 0..=4 {
        let v = lo + (hi - lo) * i as f64 / 4.0;
        let ty = y + h - (i as f32 / 4.0) * h;
        svg.line(
            x,
            ty,
            x + w,
            ty,
            st.palette.rule,
            if i == 0 { 1.2 } else { 0.6 },
        );
        svg.text(
            x - 6.0,
            ty + f * 0.35,
            f,
            st.palette.muted,
            Anchor::End,
            &num(v as f32),
        );
    }
    svg.line(x, y, x, y + h, st.palette.rule, 1.0);
}

/// Opens a chart's group with its title, and returns the plot area inside it (room on the
/// left for the axis labels, below for the category labels).
fn open_panel(
    svg: &mut Svg,
    st: &Style,
    id: &str,
    title: &str,
    (x, y, w, h): (f32, f32, f32, f32),
) -> (f32, f32, f32, f32) {
    svg.open_group(id);
    svg.text(
        x,
        y + st.title(),
        st.title(),
        st.palette.text,
        Anchor::Start,
        title,
    );
    let left = 52.0;
    (
        x + left,
        y + st.title_band() + 8.0,
        w - left,
        h - st.title_band() - 8.0 - st.font * 1.6,
    )
}

/// A grouped bar chart: `groups` (label, one bar per run) in the box `(x, y, w, h)`.
#[allow(clippy::too_many_arguments)]
fn bars(
    svg: &mut Svg,
    st: &Style,
    id: &str,
    title: &str,
    x: f32,
    y: f32,
    w: f32,
    h: f32,
    groups: &[(String, Vec<Option<Bar>>)],
    fixed_max: Option<f64>,
) {
    let (px, py, pw, ph) = open_panel(svg, st, id, title, (x, y, w, h));
    let top = fixed_max.unwrap_or_else(|| {
        nice_max(
            groups
                .iter()
                .flat_map(|(_, b)| b.iter().flatten())
                .map(|b| b.ci.map_or(b.value, |c| c.hi.max(b.value)))
                .fold(0.0, f64::max),
        )
    });
    axes(svg, st, px, py, pw, ph, 0.0, top);
    let ng = groups.len().max(1) as f32;
    let gw = pw / ng;
    let nr = groups.first().map_or(1, |g| g.1.len()).max(1) as f32;
    let bw = (gw * 0.78 / nr).min(60.0);
    let ypos = |v: f64| py + ph - ((v / top).clamp(0.0, 1.0) as f32) * ph;
    for (gi, (label, bs)) in groups.iter().enumerate() {
        let gx = px + gi as f32 * gw + (gw - bw * nr) / 2.0;
        for (ri, b) in bs.iter().enumerate() {
            let Some(b) = b else { continue };
            let bx = gx + ri as f32 * bw;
            let by = ypos(b.value);
            svg.rect(
                bx + 1.0,
                by,
                bw - 2.0,
                py + ph - by,
                &fill(ri),
                Some((st.palette.text, 0.8)),
            );
            if let Some(ci) = b.ci {
                let (lo, hi) = (ypos(ci.lo), ypos(ci.hi));
                let cx = bx + bw / 2.0;
                svg.line(cx, lo, cx, hi, st.palette.text, 1.4);
                svg.line(cx - bw * 0.2, lo, cx + bw * 0.2, lo, st.palette.text, 1.4);
                svg.line(cx - bw * 0.2, hi, cx + bw * 0.2, hi, st.palette.text, 1.4);
            }
            if bw >= 26.0 {
                let vy = b.ci.map_or(by, |c| ypos(c.hi).min(by)) - 4.0;
                svg.text(
                    bx + bw / 2.0,
                    vy,
                    st.font * 0.6,
                    st.palette.muted,
                    Anchor::Middle,
                    &format!("{:.2}{}", b.value, if b.no_stop_zeros { "‡" } else { "" }),
                );
            }
        }
        svg.text(
            px + gi as f32 * gw + gw / 2.0,
            py + ph + st.font * 1.1,
            st.font * 0.8,
            st.palette.text,
            Anchor::Middle,
            label,
        );
    }
    svg.close_group();
}

/// Quartiles by numpy's default (linear) rule, for drawing a box only.
fn quartiles(v: &[f64]) -> Option<[f64; 5]> {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if s.is_empty() {
        return None;
    }
    s.sort_by(f64::total_cmp);
    let q = |p: f64| {
        let r = p * (s.len() - 1) as f64;
        let (i, frac) = (r.floor() as usize, r - r.floor());
        let j = (i + 1).min(s.len() - 1);
        s[i] + (s[j] - s[i]) * frac
    };
    Some([s[0], q(0.25), q(0.5), q(0.75), s[s.len() - 1]])
}

/// Box plots of one value per episode for each run, with the points beside each box.
#[allow(clippy::too_many_arguments)]
fn boxes(
    svg: &mut Svg,
    st: &Style,
    id: &str,
    title: &str,
    x: f32,
    y: f32,
    w: f32,
    h: f32,
    series: &[(String, Vec<f64>)],
) {
    let (px, py, pw, ph) = open_panel(svg, st, id, title, (x, y, w, h));
    let all: Vec<f64> = series
        .iter()
        .flat_map(|(_, v)| v.iter().copied())
        .filter(|v| v.is_finite())
        .collect();
    let (mut lo, mut hi) = all
        .iter()
        .fold((0.0f64, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
    if hi - lo < 1e-9 {
        hi = lo + 1.0;
    }
    // Ends a quarter of which is a round number, so the grid lines fall on round values.
    // Both signs: symmetric about 0, so 0 is a grid line.
    if lo < 0.0 && hi > 0.0 {
        hi = nice_max(hi.max(-lo));
        lo = -hi;
    } else {
        hi = if hi > 0.0 { nice_max(hi) } else { 0.0 };
        lo = if lo < 0.0 { -nice_max(-lo) } else { 0.0 };
    }
    if hi - lo < 1e-9 {
        hi = lo + 1.0;
    }
    axes(svg, st, px, py, pw, ph, lo, hi);
    let ypos = |v: f64| py + ph - (((v - lo) / (hi - lo)).clamp(0.0, 1.0) as f32) * ph;
    if lo < 0.0 {
        let zy = ypos(0.0);
        svg.line(px, zy, px + pw, zy, st.palette.text, 1.0);
    }
    let n = series.len().max(1) as f32;
    let gw = pw / n;
    let bw = (gw * 0.4).min(70.0);
    for (i, (name, v)) in series.iter().enumerate() {
        let cx = px + i as f32 * gw + gw / 2.0;
        match quartiles(v) {
            Some([mn, q1, md, q3, mx]) => {
                let bx = cx - bw / 2.0;
                svg.line(cx, ypos(mn), cx, ypos(q1), st.palette.text, 1.2);
                svg.line(cx, ypos(q3), cx, ypos(mx), st.palette.text, 1.2);
                svg.line(
                    cx - bw * 0.25,
                    ypos(mn),
                    cx + bw * 0.25,
                    ypos(mn),
                    st.palette.text,
                    1.2,
                );
                svg.line(
                    cx - bw * 0.25,
                    ypos(mx),
                    cx + bw * 0.25,
                    ypos(mx),
                    st.palette.text,
                    1.2,
                );
                svg.rect(
                    bx,
                    ypos(q3),
                    bw,
                    (ypos(q1) - ypos(q3)).max(1.0),
                    &fill(i),
                    Some((st.palette.text, 1.0)),
                );
                svg.line(bx, ypos(md), bx + bw, ypos(md), st.palette.text, 2.4);
                // The episodes themselves, spread in a fixed pattern to the right of the box.
                for (k, &val) in v.iter().filter(|x| x.is_finite()).enumerate() {
                    let dx = bw / 2.0 + 8.0 + (k % 5) as f32 * 5.0;
                    svg.rect(
                        cx + dx - 2.0,
                        ypos(val) - 2.0,
                        4.0,
                        4.0,
                        &st.palette.muted.hex(),
                        None,
                    );
                }
            }
            None => svg.text(
                cx,
                py + ph / 2.0,
                st.font * 0.75,
                st.palette.muted,
                Anchor::Middle,
                "no episodes",
            ),
        }
        let label = format!("{} (n={})", name, v.len());
        svg.text(
            cx,
            py + ph + st.font * 1.1,
            st.font * 0.75,
            st.palette.text,
            Anchor::Middle,
            &clip(&label, gw - 4.0, st.font * 0.75),
        );
    }
    svg.close_group();
}

/// The bar of one run's aggregate, with its interval when computed.
fn bar_of(
    agg: Option<&Aggregate>,
    ci: Option<Interval>,
    pick: fn(&Aggregate) -> f64,
    marked: &dyn Fn(&Aggregate) -> bool,
) -> Option<Bar> {
    agg.map(|a| Bar {
        value: pick(a),
        ci,
        no_stop_zeros: marked(a),
    })
}

/// Draws the evaluation of `runs` (with the evaluator's intervals when `uncertainty` holds
/// them and shows them).
pub(crate) fn plot_figure(
    runs: &[RunEvaluation],
    uncertainty: Option<&Uncertainty>,
    ctx: &PlotContext,
    look: Look,
) -> Figure {
    let st = Style {
        palette: look.palette(),
        font: 18.0,
    };
    let (pw, ph) = (660.0f32, 330.0f32);
    let margin = 28.0;
    let gap = 36.0;
    let page_w = 2.0 * margin + 2.0 * pw + gap;
    let mut svg = Svg::new(page_w, 100.0);
    patterns(&mut svg, runs.len());
    svg.rect(0.0, 0.0, page_w, 1.0e5, &st.palette.background.hex(), None);
    let shown = uncertainty.filter(|u| u.show_intervals);
    // Header: runs, protocol and what the whiskers are.
    svg.open_group("header");
    let names: Vec<&str> = runs.iter().map(|r| r.name.as_str()).collect();
    let mut y = margin + st.font * 1.2;
    svg.text(
        margin,
        y,
        st.font * 1.2,
        st.palette.text,
        Anchor::Start,
        &clip(
            &format!(
                "Evaluation on {} — protocol {}",
                ctx.dataset,
                protocol_name(ctx.protocol)
            ),
            page_w - 2.0 * margin,
            st.font * 1.2,
        ),
    );
    y += st.font * 1.3;
    let whiskers = match shown {
        Some(u) => format!(
            "Whiskers: {}% percentile-bootstrap intervals ({} resamples, seed {}), as `agrivln eval` prints them",
            num((u.options.level * 100.0) as f32),
            u.options.resamples,
            u.options.seed
        ),
        None => "No intervals (--ci none): bars are the point estimates".to_string(),
    };
    svg.text(
        margin,
        y,
        st.font * 0.8,
        st.palette.muted,
        Anchor::Start,
        &whiskers,
    );
    // The table's ‡ note, where a run's NE counts episodes it never stopped in as 0 m.
    let zeros: Vec<String> = runs
        .iter()
        .filter_map(|r| {
            let a = r.splits.all.as_ref()?;
            agrivln_eval::report::ne_has_no_stop_zeros(a, ctx.protocol)
                .then(|| format!("{} ({} of {})", r.name, a.no_stop, a.episodes))
        })
        .collect();
    if !zeros.is_empty() {
        y += st.font * 1.1;
        svg.text(
            margin,
            y,
            st.font * 0.8,
            st.palette.muted,
            Anchor::Start,
            &clip(
                &format!(
                    "‡ NE counts episodes with no stop seen as 0 m (reference protocol; --protocol strict scores them): {}",
                    zeros.join(", ")
                ),
                page_w - 2.0 * margin,
                st.font * 0.8,
            ),
        );
    }
    // The legend.
    y += st.font * 1.5;
    let mut lx = margin;
    for (i, n) in names.iter().enumerate() {
        svg.rect(
            lx,
            y - st.font * 0.8,
            st.font * 1.4,
            st.font * 0.9,
            &fill(i),
            Some((st.palette.text, 0.8)),
        );
        let label = clip(n, 360.0, st.font * 0.85);
        svg.text(
            lx + st.font * 1.8,
            y,
            st.font * 0.85,
            st.palette.text,
            Anchor::Start,
            &label,
        );
        lx += st.font * 3.0 + super::font::Metrics::get().width(&label, st.font * 0.85);
        if lx > page_w - 200.0 {
            lx = margin;
            y += st.font * 1.4;
        }
    }
    svg.close_group();
    y += st.font;
    let ci = |r: usize, s: Split| shown.and_then(|u| u.interval(r, s)).copied();
    // Scenes present in any run, in table order, then all episodes.
    let scenes: Vec<Place> = Place::ALL
        .into_iter()
        .filter(|p| runs.iter().any(|r| r.splits.scene(*p).is_some()))
        .collect();
    // The evaluator's rule for the ‡ on NE, under this protocol; SR bars carry none.
    let ne_zeros = |a: &Aggregate| agrivln_eval::report::ne_has_no_stop_zeros(a, ctx.protocol);
    let none = |_: &Aggregate| false;
    let scene_groups = |pick: fn(&Aggregate) -> f64,
                        which: fn(&agrivln_eval::uncertainty::SplitIntervals) -> Interval,
                        marked: &dyn Fn(&Aggregate) -> bool| {
        let mut g: Vec<(String, Vec<Option<Bar>>)> = scenes
            .iter()
            .map(|p| {
                (
                    p.to_string(),
                    (0..runs.len())
                        .map(|r| {
                            bar_of(
                                runs[r].splits.scene(*p),
                                ci(r, Split::Scene(*p)).map(|i| which(&i)),
                                pick,
                                marked,
                            )
                        })
                        .collect(),
                )
            })
            .collect();
        g.push((
            "all".into(),
            (0..runs.len())
                .map(|r| {
                    bar_of(
                        runs[r].splits.all.as_ref(),
                        ci(r, Split::All).map(|i| which(&i)),
                        pick,
                        marked,
                    )
                })
                .collect(),
        ));
        g
    };
    let split_groups = |pick: fn(&Aggregate) -> f64,
                        which: fn(&agrivln_eval::uncertainty::SplitIntervals) -> Interval,
                        marked: &dyn Fn(&Aggregate) -> bool| {
        [("low", Split::Low), ("high", Split::High)]
            .into_iter()
            .map(|(name, s)| {
                (
                    format!("{name} complexity"),
                    (0..runs.len())
                        .map(|r| {
                            let agg = match s {
                                Split::Low => runs[r].splits.low.as_ref(),
                                _ => runs[r].splits.high.as_ref(),
                            };
                            bar_of(agg, ci(r, s).map(|i| which(&i)), pick, marked)
                        })
                        .collect(),
                )
            })
            .collect::<Vec<_>>()
    };
    let x2 = margin + pw + gap;
    bars(
        &mut svg,
        &st,
        "sr-by-scene",
        "Success rate (SR) by scene",
        margin,
        y,
        pw,
        ph,
        &scene_groups(|a| a.sr, |i| i.sr, &none),
        Some(1.0),
    );
    bars(
        &mut svg,
        &st,
        "ne-by-scene",
        "Navigation error (NE, m) by scene",
        x2,
        y,
        pw,
        ph,
        &scene_groups(|a| a.ne, |i| i.ne, &ne_zeros),
        None,
    );
    y += ph + gap;
    bars(
        &mut svg,
        &st,
        "sr-by-complexity",
        "SR by complexity",
        margin,
        y,
        pw,
        ph,
        &split_groups(|a| a.sr, |i| i.sr, &none),
        Some(1.0),
    );
    bars(
        &mut svg,
        &st,
        "ne-by-complexity",
        "NE (m) by complexity",
        x2,
        y,
        pw,
        ph,
        &split_groups(|a| a.ne, |i| i.ne, &ne_zeros),
        None,
    );
    y += ph + gap;
    let ne: Vec<(String, Vec<f64>)> = runs
        .iter()
        .map(|r| (r.name.clone(), r.scores.iter().map(|s| s.ne).collect()))
        .collect();
    boxes(
        &mut svg,
        &st,
        "ne-distribution",
        "NE per episode (m)",
        margin,
        y,
        pw,
        ph,
        &ne,
    );
    // Episodes that never stop have no predicted stop: they are left out of this panel.
    let stop: Vec<(String, Vec<f64>)> = runs
        .iter()
        .map(|r| {
            (
                r.name.clone(),
                r.scores
                    .iter()
                    .filter(|s| !s.missing && s.kind != StopType::NoStop)
                    .map(|s| s.stop_t - s.label_stop_time)
                    .collect(),
            )
        })
        .collect();
    boxes(
        &mut svg,
        &st,
        "stop-error",
        "Stop-time error: predicted − label stop (s), stopping episodes",
        x2,
        y,
        pw,
        ph,
        &stop,
    );
    y += ph + margin * 0.5;
    svg.set_height(y.round());
    Figure::new(svg)
}

/// Draws and writes the plot atomically (PNG or SVG by the extension).
pub fn write_plot(
    path: &std::path::Path,
    runs: &[RunEvaluation],
    uncertainty: Option<&Uncertainty>,
    dataset: &str,
    protocol: Protocol,
) -> anyhow::Result<()> {
    let format = super::Format::of(path, "--plot")?;
    let ctx = PlotContext {
        dataset: dataset.to_string(),
        protocol,
    };
    let fig = plot_figure(runs, uncertainty, &ctx, Look::Light);
    super::output::write_bytes(path, &fig.bytes(format, None)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_ends_and_quartiles() {
        assert_eq!(nice_max(0.0), 1.0);
        assert_eq!(nice_max(3.2), 4.0);
        assert_eq!(nice_max(7.03), 8.0);
        assert_eq!(nice_max(9.5), 10.0);
        assert_eq!(nice_max(0.18), 0.2);
        assert_eq!(
            quartiles(&[1.0, 2.0, 3.0, 4.0, 5.0]),
            Some([1.0, 2.0, 3.0, 4.0, 5.0])
        );
        assert_eq!(quartiles(&[0.0, 10.0]).unwrap()[1], 2.5);
        assert_eq!(quartiles(&[]), None);
    }
}
