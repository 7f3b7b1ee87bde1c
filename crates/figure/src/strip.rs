//! The strip: frames over time in a row, each step's label and every run's action (with the
//! judge) under it, the depth maps in a second row when asked — the layout of a paper's
//! qualitative figure.

use anyhow::bail;

use super::output::Figure;
use super::panels::Style;
use super::panels::actions::{clip, short, tick};
use super::panels::images::DepthPicture;
use super::source::EpisodeData;
use super::step::{GAP, MARGIN};
use super::svg::{Anchor, Svg};
use super::theme::Look;
use super::wrap::wrap;
use agrivln_core::episode::TimeKey;

/// A strip picture's width in user units (half a depth map).
pub(crate) const THUMB_W: f32 = 320.0;
/// Steps in one strip at most (wider is no longer a figure).
pub(crate) const MAX_STEPS: usize = 24;

/// How a strip looks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StripOptions {
    /// Light or dark.
    pub look: Look,
    /// Body font size in user units.
    pub font_size: f32,
    /// A second row with the depth maps.
    pub depth_row: bool,
}

impl Default for StripOptions {
    fn default() -> Self {
        StripOptions {
            look: Look::Light,
            font_size: 18.0,
            depth_row: false,
        }
    }
}

/// Draws the strip of `keys` (in the order given).
pub fn strip_figure(
    data: &EpisodeData,
    keys: &[TimeKey],
    opts: &StripOptions,
) -> anyhow::Result<Figure> {
    if keys.is_empty() {
        bail!("a strip needs at least one step: --times 0'0,2'4,… or --every N");
    }
    if keys.len() > MAX_STEPS {
        bail!(
            "a strip holds at most {MAX_STEPS} steps ({} asked): choose fewer --times or a larger --every",
            keys.len()
        );
    }
    let mut inputs = Vec::with_capacity(keys.len());
    for &k in keys {
        inputs.push(data.inputs(k)?);
    }
    let st = Style {
        palette: opts.look.palette(),
        font: opts.font_size.clamp(6.0, 60.0),
    };
    let th = (THUMB_W * 9.0 / 16.0).round();
    let gap = (GAP * 0.5).round();
    let n = keys.len() as f32;
    let page_w = 2.0 * MARGIN + n * THUMB_W + (n - 1.0) * gap;
    let mut svg = Svg::new(page_w, 100.0);
    svg.rect(0.0, 0.0, page_w, 1.0e5, &st.palette.background.hex(), None);
    svg.open_group("header");
    let ep = &data.episode;
    let mut y = MARGIN + st.font * 1.2;
    let runs: Vec<&str> = data.runs.iter().map(|r| r.name.as_str()).collect();
    let title = if runs.is_empty() {
        format!("{} · label stop {:.2} s", ep.id, ep.stop_time())
    } else {
        format!(
            "{} · label stop {:.2} s · runs: {}",
            ep.id,
            ep.stop_time(),
            runs.join(", ")
        )
    };
    svg.text(
        MARGIN,
        y,
        st.font * 1.2,
        st.palette.text,
        Anchor::Start,
        &title,
    );
    for l in wrap(
        ep.instruction(),
        &[],
        page_w - 2.0 * MARGIN,
        st.font * 0.85,
        3,
    ) {
        y += st.font * 1.15;
        svg.spans(
            MARGIN,
            y,
            st.font * 0.85,
            st.palette.muted,
            Anchor::Start,
            &l,
        );
    }
    svg.close_group();
    y += gap;
    let f = st.font * 0.85;
    let units = data.depth.units();
    for (i, inp) in inputs.iter().enumerate() {
        let x = MARGIN + i as f32 * (THUMB_W + gap);
        let mut cy = y;
        svg.open_group(&format!("step-{}", inp.key));
        svg.text(
            x,
            cy + f,
            f,
            st.palette.text,
            Anchor::Start,
            &format!("{} ({:.1} s)", inp.key, inp.key.seconds()),
        );
        cy += (f * 1.5).round();
        svg.image(
            &format!("frame-{}", inp.key),
            x,
            cy,
            THUMB_W,
            th,
            "image/jpeg",
            &inp.frame_jpeg,
            false,
        );
        svg.rect(x, cy, THUMB_W, th, "none", Some((st.palette.rule, 1.0)));
        cy += th;
        if opts.depth_row {
            cy += 6.0;
            match &inp.depth {
                Ok(d) => {
                    let pic = DepthPicture::new(d, units);
                    svg.image(
                        &format!("depth-{}", inp.key),
                        x,
                        cy,
                        THUMB_W,
                        th,
                        "image/png",
                        &pic.png,
                        false,
                    );
                }
                Err(why) => {
                    svg.rect(x, cy, THUMB_W, th, &st.palette.rule.hex(), None);
                    svg.text(
                        x + THUMB_W / 2.0,
                        cy + th / 2.0,
                        f * 0.8,
                        st.palette.text,
                        Anchor::Middle,
                        &clip(why, THUMB_W - 8.0, f * 0.8),
                    );
                }
            }
            svg.rect(x, cy, THUMB_W, th, "none", Some((st.palette.rule, 1.0)));
            cy += th;
        }
        let label = ep
            .labels
            .action_at(inp.key.seconds())
            .map_or("(none)", |a| short(a.as_str()));
        cy += f * 1.4;
        svg.text(
            x,
            cy,
            f,
            st.palette.muted,
            Anchor::Start,
            &clip(&format!("label {label}"), THUMB_W, f),
        );
        for r in &data.runs {
            cy += f * 1.3;
            let (text, ok) = match r.at(inp.key) {
                Some((p, ok)) => (
                    p.action.as_deref().map_or("(no action)", short).to_string(),
                    Some(ok),
                ),
                None => ("(no prediction)".to_string(), None),
            };
            let mark = ok.map_or(String::new(), |ok| format!(" {}", tick(ok)));
            let colour = match ok {
                Some(true) => st.palette.right,
                Some(false) => st.palette.wrong,
                None => st.palette.text,
            };
            let line = if runs.len() > 1 {
                format!("{}: {text}{mark}", r.name)
            } else {
                format!("{text}{mark}")
            };
            svg.text(x, cy, f, colour, Anchor::Start, &clip(&line, THUMB_W, f));
        }
        svg.close_group();
        if i + 1 == inputs.len() {
            y = cy;
        }
    }
    if opts.depth_row {
        y += f * 1.4;
        let u = match units {
            agrivln_depth::Units::Metres => "near red, far blue (turbo_r, metres)",
            agrivln_depth::Units::Relative => "near red, far blue (turbo_r, relative)",
        };
        svg.text(
            MARGIN,
            y,
            f * 0.85,
            st.palette.muted,
            Anchor::Start,
            &format!("Depth maps: {u}; ✓/✗ the evaluator's judge"),
        );
    }
    svg.set_height((y + MARGIN).round());
    Ok(Figure::new(svg))
}
