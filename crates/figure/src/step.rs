//! The step figure: one step of one episode as a publication figure — the frame, the depth
//! map with its colour bar, the depth matrix, the actions against the labels with the
//! judge, and the thoughts. Panels sit in a two-column grid in user units where a picture
//! panel is 640×360 (the depth map's own pixels).

use std::str::FromStr;

use super::output::Figure;
use super::panels::images::{self, DepthPicture};
use super::panels::{Style, actions, thought};
use super::source::{EpisodeData, StepInputs};
use super::svg::{Anchor, Svg};
use super::theme::Look;
use super::wrap::{Mark, wrap};
use agrivln_core::episode::TimeKey;
use agrivln_depth::{MatrixSize, Units};

/// Margin around the page.
pub(crate) const MARGIN: f32 = 24.0;
/// Space between panels.
pub(crate) const GAP: f32 = 28.0;
/// A picture panel's natural width (the depth map's width in pixels).
pub(crate) const PICTURE_W: f32 = 640.0;

/// The panels a step figure can hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Panels {
    /// The camera frame.
    pub frame: bool,
    /// The depth map and its colour bar.
    pub depth: bool,
    /// The depth matrix grid.
    pub matrix: bool,
    /// The action against the label, the timeline and the verdicts.
    pub actions: bool,
    pub thought: bool,
}

impl Default for Panels {
    fn default() -> Self {
        Panels {
            frame: true,
            depth: true,
            matrix: true,
            actions: true,
            thought: true,
        }
    }
}

impl FromStr for Panels {
    type Err = String;
    /// A comma list of `frame`, `depth`, `matrix`, `actions`, `thought`, or `all`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let mut p = Panels {
            frame: false,
            depth: false,
            matrix: false,
            actions: false,
            thought: false,
        };
        for part in s.split(',').map(str::trim).filter(|x| !x.is_empty()) {
            match part.to_ascii_lowercase().as_str() {
                "all" => p = Panels::default(),
                "frame" => p.frame = true,
                "depth" => p.depth = true,
                "matrix" => p.matrix = true,
                "actions" => p.actions = true,
                "thought" | "thoughts" => p.thought = true,
                other => {
                    return Err(format!(
                        "unknown panel {other:?}: choose from frame, depth, matrix, actions, thought (comma-separated) or all"
                    ));
                }
            }
        }
        if p == (Panels {
            frame: false,
            depth: false,
            matrix: false,
            actions: false,
            thought: false,
        }) {
            return Err(
                "no panel named: choose from frame, depth, matrix, actions, thought or all".into(),
            );
        }
        Ok(p)
    }
}

/// How a step figure looks.
#[derive(Debug, Clone, PartialEq)]
pub struct StepOptions {
    /// Which panels.
    pub panels: Panels,
    /// Light or dark.
    pub look: Look,
    /// Body font size in user units.
    pub font_size: f32,
    /// The depth matrix size.
    pub matrix: MatrixSize,
    /// Claim spans to mark in each run's thought (`claims[i]` for run `i`), e.g. from a
    /// misalignment finder; empty marks nothing.
    pub claims: Vec<Vec<Mark>>,
}

impl Default for StepOptions {
    fn default() -> Self {
        StepOptions {
            panels: Panels::default(),
            look: Look::Light,
            font_size: 18.0,
            matrix: MatrixSize { cols: 16, rows: 9 },
            claims: Vec::new(),
        }
    }
}

/// Which cell of the grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Cell {
    Frame,
    Depth,
    Matrix,
    Text,
}

/// Draws step `key` of `data`: reads the frame and the depth, lays out the panels.
pub fn step_figure(data: &EpisodeData, key: TimeKey, opts: &StepOptions) -> anyhow::Result<Figure> {
    let inputs = data.inputs(key)?;
    Ok(draw(data, &inputs, opts))
}

/// Draws a step from inputs already read.
pub fn draw(data: &EpisodeData, inp: &StepInputs, opts: &StepOptions) -> Figure {
    let st = Style {
        palette: opts.look.palette(),
        font: opts.font_size.clamp(6.0, 60.0),
    };
    let units = data.depth.units();
    let pic = inp.depth.as_ref().map(|d| DepthPicture::new(d, units));
    let p = opts.panels;
    let mut cells = Vec::new();
    if p.frame {
        cells.push(Cell::Frame);
    }
    if p.depth {
        cells.push(Cell::Depth);
    }
    if p.matrix {
        cells.push(Cell::Matrix);
    }
    if p.actions || p.thought {
        cells.push(Cell::Text);
    }
    let ncols = cells.len().min(2);
    let pic_h = (PICTURE_W * 9.0 / 16.0).round();
    let depth_extra = images::depth_extra(&st, pic.as_ref().ok());
    let natural_w = |c: Cell| match c {
        Cell::Depth => PICTURE_W + depth_extra,
        _ => PICTURE_W,
    };
    let mut col_w = [0.0f32; 2];
    for (i, c) in cells.iter().enumerate() {
        col_w[i % ncols] = col_w[i % ncols].max(natural_w(*c));
    }
    let page_w = MARGIN * 2.0 + col_w[..ncols].iter().sum::<f32>() + GAP * (ncols as f32 - 1.0);
    let mut svg = Svg::new(page_w, 100.0);
    let bg = st.palette.background.hex();
    svg.rect(0.0, 0.0, page_w, 1.0e5, &bg, None);
    // The header: what, when, and the instruction.
    svg.open_group("header");
    let ep = &data.episode;
    let title = format!(
        "{} · step {} ({:.1} s) · {} complexity · label stop {:.2} s",
        ep.id,
        inp.key,
        inp.key.seconds(),
        ep.complexity().as_str(),
        ep.stop_time()
    );
    let mut y = MARGIN + st.font * 1.2;
    svg.text(
        MARGIN,
        y,
        st.font * 1.2,
        st.palette.text,
        Anchor::Start,
        &title,
    );
    let lines = wrap(
        ep.instruction(),
        &[],
        page_w - 2.0 * MARGIN,
        st.font * 0.85,
        4,
    );
    for l in &lines {
        y += st.font * 1.15;
        svg.spans(
            MARGIN,
            y,
            st.font * 0.85,
            st.palette.muted,
            Anchor::Start,
            l,
        );
    }
    svg.close_group();
    // Whole units from here on: at the natural size the depth map lands on whole pixels.
    y = (y + GAP * 0.8).round();
    let units_word = match units {
        Units::Metres => "m",
        Units::Relative => "relative",
    };
    let pic_box = st.title_band() + pic_h;
    for row in cells.chunks(ncols) {
        let mut x = MARGIN;
        let mut row_h = 0.0f32;
        for (i, c) in row.iter().enumerate() {
            let h = match c {
                Cell::Frame => {
                    images::frame(
                        &mut svg,
                        &st,
                        x,
                        y,
                        PICTURE_W,
                        pic_h,
                        &inp.frame_jpeg,
                        &format!(
                            "Frame {} ({}×{})",
                            inp.key, inp.frame_size.0, inp.frame_size.1
                        ),
                    );
                    pic_box
                }
                Cell::Depth => {
                    let t = format!("Depth map (turbo_r, {units_word})");
                    images::depth_map(
                        &mut svg,
                        &st,
                        x,
                        y,
                        PICTURE_W,
                        pic_h,
                        pic.as_ref().map_err(|e| e.as_str()),
                        &t,
                    );
                    pic_box + st.font
                }
                Cell::Matrix => {
                    let t = format!(
                        "Depth matrix {}×{} ({units_word})",
                        opts.matrix.cols, opts.matrix.rows
                    );
                    let d = match (&inp.depth, &pic) {
                        (Ok(d), Ok(p)) => Ok((d, p)),
                        (Err(e), _) => Err(e.as_str()),
                        (_, Err(e)) => Err(e.as_str()),
                    };
                    images::matrix(&mut svg, &st, x, y, PICTURE_W, pic_h, d, opts.matrix, &t);
                    pic_box
                }
                Cell::Text => {
                    let w = col_w[i];
                    let mut h = 0.0;
                    if p.actions {
                        h += actions::draw(&mut svg, &st, x, y, w, data, inp.key);
                    }
                    if p.thought {
                        if p.actions {
                            h += st.font * 0.8;
                        }
                        h += thought::draw(&mut svg, &st, x, y + h, w, data, inp.key, &opts.claims);
                    }
                    h
                }
            };
            row_h = row_h.max(h);
            x += col_w[i] + GAP;
        }
        y = (y + row_h + GAP).round();
    }
    let page_h = (y - GAP + MARGIN).round();
    svg.set_height(page_h);
    Figure::new(svg)
}
