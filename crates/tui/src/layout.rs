//! Where everything goes: [`compute`] turns the sizes the screen depends on
//! ([`LayoutInput`], plain values, no app state) into one [`Geometry`] per frame. The app
//! keeps it; drawing reads its rectangles and `tui::input` hit-tests clicks against the same
//! ones, so what is clicked is what was drawn.

use ratatui::layout::{Constraint, Direction, Layout as RLayout, Rect};
use ratatui_image::FontSize;

/// The episode view's panels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Panel {
    /// The RGB frame.
    Frame,
    /// The coloured depth map with its colour bar.
    DepthMap,
    /// The depth matrix grid.
    Matrix,
    /// The subtask list with states.
    Subtasks,
    /// The focused run's thought (or raw reply).
    Thought,
    /// Label segments against each run's actions.
    Timeline,
    /// The episode's metrics per run.
    Metrics,
    /// Annotation mode: instruction, the steps entered, the note, the STOP question.
    Annotation,
}

impl Panel {
    /// The zoom cycle: `z` steps through these, then back to all panels.
    pub(crate) const ZOOM_ORDER: [Panel; 7] = [
        Panel::Frame,
        Panel::DepthMap,
        Panel::Matrix,
        Panel::Thought,
        Panel::Timeline,
        Panel::Subtasks,
        Panel::Metrics,
    ];
}

/// The rectangles of the episode view.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct EpisodeLayout {
    /// Title line: episode, time, play state (and compact metrics when there is no room
    /// for the metrics panel).
    pub header: Rect,
    /// Key hints.
    pub footer: Rect,
    /// Each visible panel.
    pub panels: Vec<(Panel, Rect)>,
    /// The metrics panel is not shown: the header carries them.
    pub(crate) compact_metrics: bool,
}

impl EpisodeLayout {
    /// The rectangle of a panel, if shown.
    pub fn get(&self, p: Panel) -> Option<Rect> {
        self.panels.iter().find(|(q, _)| *q == p).map(|(_, r)| *r)
    }

    /// The panel under a terminal cell.
    pub fn hit(&self, x: u16, y: u16) -> Option<(Panel, Rect)> {
        self.panels
            .iter()
            .copied()
            .find(|(_, r)| x >= r.x && x < r.right() && y >= r.y && y < r.bottom())
    }
}

/// The widest terminal (columns) at which the thought takes the subtask list's place.
pub(crate) const NARROW: u16 = 100;

/// A title line, the body and a key-hint line.
fn frame_rows(area: Rect) -> (Rect, Rect, Rect) {
    let rows = RLayout::default()
        .direction(Direction::Vertical)
        .constraints([
            Constraint::Length(1),
            Constraint::Min(0),
            Constraint::Length(1),
        ])
        .split(area);
    (rows[0], rows[1], rows[2])
}

/// Computes the episode view's layout for `area` with `runs` run rows on the timeline.
pub fn episode(area: Rect, zoom: Option<Panel>, runs: usize) -> EpisodeLayout {
    let (header, body, footer) = frame_rows(area);
    if let Some(p) = zoom {
        return EpisodeLayout {
            header,
            footer,
            panels: vec![(p, body)],
            compact_metrics: p != Panel::Metrics,
        };
    }
    // Border, ticks, markers, labels and one line per run.
    let timeline_h = (runs.max(1) as u16 + 5).min(body.height / 3).max(4);
    let v = RLayout::default()
        .direction(Direction::Vertical)
        .constraints([Constraint::Min(0), Constraint::Length(timeline_h)])
        .split(body);
    let (main, timeline) = (v[0], v[1]);
    let wide = area.width >= 120 && area.height >= 34;
    let halves = RLayout::default()
        .direction(Direction::Vertical)
        .constraints([Constraint::Percentage(55), Constraint::Percentage(45)])
        .split(main);
    let mut panels = Vec::new();
    if wide {
        let top = RLayout::default()
            .direction(Direction::Horizontal)
            .constraints([
                Constraint::Percentage(40),
                Constraint::Percentage(35),
                Constraint::Percentage(25),
            ])
            .split(halves[0]);
        let side = RLayout::default()
            .direction(Direction::Vertical)
            .constraints([Constraint::Percentage(50), Constraint::Percentage(50)])
            .split(top[2]);
        // The matrix gets room for 16 values of 5 columns where it can.
        let matrix_w = (area.width * 55 / 100).max(MATRIX_FULL.min(area.width.saturating_sub(36)));
        let bottom = RLayout::default()
            .direction(Direction::Horizontal)
            .constraints([Constraint::Length(matrix_w), Constraint::Min(0)])
            .split(halves[1]);
        panels.extend([
            (Panel::Frame, top[0]),
            (Panel::DepthMap, top[1]),
            (Panel::Subtasks, side[0]),
            (Panel::Metrics, side[1]),
            (Panel::Matrix, bottom[0]),
            (Panel::Thought, bottom[1]),
        ]);
    } else {
        let top = RLayout::default()
            .direction(Direction::Horizontal)
            .constraints([Constraint::Percentage(50), Constraint::Percentage(50)])
            .split(halves[0]);
        // At 100 columns or fewer the thought, what the user came to read, comes before
        // the subtask list: it takes the whole side, with the subtasks summed up in its
        // first line (`z` still zooms the list), and the matrix gives up columns to it
        // (the matrix scrolls; a thought cut to a couple of words says nothing).
        let narrow = area.width <= NARROW;
        // The matrix is the widest panel below: values need 5 columns each (`1.54`).
        let matrix_w = if narrow {
            (area.width * 11 / 20).max(area.width.min(30))
        } else {
            (area.width / 2).max(MATRIX_FULL.min(area.width.saturating_sub(28)))
        };
        let bottom = RLayout::default()
            .direction(Direction::Horizontal)
            .constraints([Constraint::Length(matrix_w), Constraint::Min(0)])
            .split(halves[1]);
        panels.extend([
            (Panel::Frame, top[0]),
            (Panel::DepthMap, top[1]),
            (Panel::Matrix, bottom[0]),
        ]);
        if narrow {
            panels.push((Panel::Thought, bottom[1]));
        } else {
            let side = RLayout::default()
                .direction(Direction::Vertical)
                .constraints([Constraint::Percentage(35), Constraint::Percentage(65)])
                .split(bottom[1]);
            panels.extend([(Panel::Subtasks, side[0]), (Panel::Thought, side[1])]);
        }
    }
    panels.push((Panel::Timeline, timeline));
    EpisodeLayout {
        header,
        footer,
        panels,
        compact_metrics: !wide,
    }
}

/// The annotation screen: the frame (and the depth map with `show_depth`) beside the
/// annotation pane; with `reveal` the timeline and metrics too. `zoom` gives the frame the
/// whole body.
pub fn annotate(area: Rect, zoom: bool, show_depth: bool, reveal: bool) -> EpisodeLayout {
    let (header, body, footer) = frame_rows(area);
    if zoom {
        return EpisodeLayout {
            header,
            footer,
            panels: vec![(Panel::Frame, body)],
            compact_metrics: true,
        };
    }
    let mut panels = Vec::new();
    let main = if reveal {
        let v = RLayout::default()
            .direction(Direction::Vertical)
            .constraints([Constraint::Min(0), Constraint::Length(5)])
            .split(body);
        panels.push((Panel::Timeline, v[1]));
        v[0]
    } else {
        body
    };
    let cols = RLayout::default()
        .direction(Direction::Horizontal)
        .constraints([Constraint::Percentage(62), Constraint::Percentage(38)])
        .split(main);
    if show_depth {
        let v = RLayout::default()
            .direction(Direction::Vertical)
            .constraints([Constraint::Percentage(50), Constraint::Percentage(50)])
            .split(cols[0]);
        panels.push((Panel::Frame, v[0]));
        panels.push((Panel::DepthMap, v[1]));
    } else {
        panels.push((Panel::Frame, cols[0]));
    }
    let wide = reveal && area.height >= 30;
    if wide {
        let v = RLayout::default()
            .direction(Direction::Vertical)
            .constraints([Constraint::Min(0), Constraint::Length(8)])
            .split(cols[1]);
        panels.push((Panel::Annotation, v[0]));
        panels.push((Panel::Metrics, v[1]));
    } else {
        panels.push((Panel::Annotation, cols[1]));
    }
    EpisodeLayout {
        header,
        footer,
        panels,
        compact_metrics: reveal && !wide,
    }
}

/// The smallest terminal the episode view is laid out for (a zoomed panel works below).
pub(crate) const MIN_EPISODE: (u16, u16) = (80, 24);
/// Columns of one matrix value: a separator and four characters (`1.54`, `12.3`), so every
/// value keeps at least one decimal; what does not fit scrolls.
pub(crate) const MATRIX_CELL: u16 = 5;
/// Columns of one matrix value when there is room (`12.34`).
pub(crate) const MATRIX_CELL_WIDE: u16 = 6;
/// A matrix panel that shows 16 values of [`MATRIX_CELL`] columns, borders included.
const MATRIX_FULL: u16 = 16 * MATRIX_CELL + 2;

/// The sizes the layout depends on, read from the app state by the app.
#[derive(Debug, Clone)]
pub struct LayoutInput {
    /// The terminal.
    pub area: Rect,
    /// What is drawn.
    pub screen: LayoutScreen,
    /// The font images are encoded for.
    pub font: FontSize,
    /// Pixel size of the frame picture.
    pub(crate) frame_px: (u32, u32),
    /// Pixel size of the depth map picture.
    pub(crate) depth_px: (u32, u32),
    /// The matrix shown: `(cols, rows)`.
    pub matrix: (usize, usize),
    /// The matrix scroll asked for: first `(col, row)`.
    pub(crate) matrix_scroll: (usize, usize),
    /// The cursor cell, kept in view.
    pub cursor: Option<(usize, usize)>,
    /// Seconds the timeline spans.
    pub(crate) span_seconds: f64,
    /// Runs on the timeline.
    pub runs: usize,
}

/// Which screen, with what its layout needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LayoutScreen {
    /// The browser: the selection, the rows after filtering, the notice lines.
    Browser {
        /// The selected row.
        selected: usize,
        /// Rows after filtering.
        rows: usize,
        /// Notice lines under the table.
        notices: usize,
    },
    /// The episode view.
    Episode {
        /// The zoomed panel.
        zoom: Option<Panel>,
    },
    /// The annotation screen.
    Annotate {
        /// Zoomed on the frame.
        zoom: bool,
        /// The depth map beside the frame.
        show_depth: bool,
        /// The ground truth shown.
        reveal: bool,
        /// Every episode is done: the closing screen.
        finished: bool,
    },
}

/// Everything placed on screen in one frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Geometry {
    /// The terminal.
    pub area: Rect,
    /// The browser's table, when the browser is drawn.
    pub browser: Option<BrowserGeometry>,
    /// The episode or annotation screen's panels, when drawn.
    pub episode: Option<EpisodeGeometry>,
    /// The terminal is smaller than the screen needs: `(needed w, needed h)`.
    pub(crate) too_small: Option<(u16, u16)>,
}

/// The browser's table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BrowserGeometry {
    /// The table with its border.
    pub table: Rect,
    /// Where the episode rows are drawn (under the column header).
    pub rows: Rect,
    /// The first row shown (keeps the selection in view).
    pub top: usize,
    /// Rows that fit.
    pub shown: usize,
}

impl BrowserGeometry {
    /// The row index (into the filtered rows) drawn at terminal line `y`.
    pub(crate) fn row_at(&self, x: u16, y: u16) -> Option<usize> {
        let r = self.rows;
        (x >= r.x && x < r.right() && y >= r.y && y < r.bottom())
            .then(|| self.top + (y - r.y) as usize)
    }
}

/// The episode (or annotation) screen.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EpisodeGeometry {
    /// Header, footer and panels.
    pub layout: EpisodeLayout,
    /// Where the frame picture is drawn.
    pub(crate) frame_img: Option<Rect>,
    /// Where the depth map picture is drawn (its colour bar under it).
    pub(crate) depth_img: Option<Rect>,
    /// The matrix grid.
    pub matrix: Option<MatrixGeometry>,
    /// The timeline's time axis.
    pub timeline: Option<TimelineGeometry>,
}

impl EpisodeGeometry {
    /// The picture rectangle of an image panel.
    pub fn image(&self, p: Panel) -> Option<Rect> {
        match p {
            Panel::Frame => self.frame_img,
            Panel::DepthMap => self.depth_img,
            _ => None,
        }
    }
}

/// The matrix grid inside its panel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct MatrixGeometry {
    /// The panel's inside.
    pub body: Rect,
    /// Columns per value.
    pub cell_w: u16,
    /// First matrix column shown.
    pub first_col: usize,
    /// Matrix columns shown.
    pub shown_cols: usize,
    /// First matrix row shown.
    pub first_row: usize,
    /// Matrix rows shown.
    pub shown_rows: usize,
    /// The matrix's columns.
    pub cols: usize,
    /// The matrix's rows.
    pub rows: usize,
}

impl MatrixGeometry {
    /// The matrix cell drawn at terminal cell `(x, y)`.
    pub(crate) fn cell_at(&self, x: u16, y: u16) -> Option<(usize, usize)> {
        let b = self.body;
        if x < b.x || y < b.y || x >= b.right() || y >= b.bottom() || self.cell_w == 0 {
            return None;
        }
        let c = self.first_col + ((x - b.x) / self.cell_w) as usize;
        let r = self.first_row + (y - b.y) as usize;
        (c < self.first_col + self.shown_cols && r < self.first_row + self.shown_rows)
            .then_some((c, r))
    }

    /// True when part of the matrix is scrolled out of view.
    pub fn clipped(&self) -> bool {
        self.shown_cols < self.cols || self.shown_rows < self.rows
    }
}

/// The timeline's time axis inside its panel.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TimelineGeometry {
    /// The panel's inside.
    pub body: Rect,
    /// Columns of the row names.
    pub name_w: u16,
    /// Seconds the axis spans.
    pub span: f64,
}

impl TimelineGeometry {
    /// Columns of the time axis.
    pub(crate) fn axis_w(&self) -> u16 {
        self.body.width.saturating_sub(self.name_w)
    }

    /// The axis column of time `s`.
    pub fn col_of(&self, s: f64) -> usize {
        let w = self.axis_w().max(1) as usize;
        (((s / self.span) * w as f64).floor().max(0.0) as usize).min(w - 1)
    }

    /// The middle time of axis column `c`.
    pub fn time_of(&self, c: usize) -> f64 {
        (c as f64 + 0.5) / self.axis_w().max(1) as f64 * self.span
    }

    /// The time at terminal column `x`, if it is on the axis.
    pub(crate) fn time_at(&self, x: u16, y: u16) -> Option<f64> {
        let b = self.body;
        let x0 = b.x + self.name_w;
        if self.axis_w() == 0 || x < x0 || x >= b.right() || y < b.y || y >= b.bottom() {
            return None;
        }
        Some((x - x0) as f64 / self.axis_w() as f64 * self.span)
    }
}

/// Lays out one frame.
pub fn compute(i: &LayoutInput) -> Geometry {
    let area = i.area;
    let mut g = Geometry {
        area,
        ..Default::default()
    };
    let (layout, zoomed) = match i.screen {
        LayoutScreen::Browser {
            selected,
            rows: _,
            notices,
        } => {
            let n = (notices as u16).min(area.height.saturating_sub(6) / 2);
            let table = Rect::new(
                area.x,
                area.y + 1,
                area.width,
                area.height.saturating_sub(2 + n),
            );
            let body = inner(table);
            // Under the column header.
            let rows = Rect {
                y: body.y.saturating_add(1),
                height: body.height.saturating_sub(1),
                ..body
            };
            let shown = (rows.height as usize).max(1);
            g.browser = Some(BrowserGeometry {
                table,
                rows,
                top: selected.saturating_sub(shown - 1),
                shown,
            });
            return g;
        }
        LayoutScreen::Episode { zoom } => (episode(area, zoom, i.runs), zoom.is_some()),
        LayoutScreen::Annotate {
            zoom,
            show_depth,
            reveal,
            finished,
        } => {
            if finished {
                return g;
            }
            (annotate(area, zoom, show_depth, reveal), zoom)
        }
    };
    if !zoomed && (area.width < MIN_EPISODE.0 || area.height < MIN_EPISODE.1) {
        g.too_small = Some(MIN_EPISODE);
        g.episode = Some(EpisodeGeometry {
            layout: EpisodeLayout {
                header: layout.header,
                footer: layout.footer,
                ..Default::default()
            },
            ..Default::default()
        });
        return g;
    }
    let mut e = EpisodeGeometry {
        frame_img: layout
            .get(Panel::Frame)
            .map(|r| image_rect(inner(r), i.font, i.frame_px.0, i.frame_px.1)),
        depth_img: layout.get(Panel::DepthMap).map(|r| {
            let mut b = inner(r);
            // The colour bar takes the last line.
            b.height = b.height.saturating_sub(1);
            image_rect(b, i.font, i.depth_px.0, i.depth_px.1)
        }),
        ..Default::default()
    };
    if let Some(r) = layout.get(Panel::Matrix) {
        e.matrix = Some(matrix(inner(r), i.matrix, i.matrix_scroll, i.cursor));
    }
    if let Some(r) = layout.get(Panel::Timeline) {
        let body = inner(r);
        e.timeline = Some(TimelineGeometry {
            body,
            name_w: (body.width / 5).clamp(6, 14),
            span: i.span_seconds.max(0.2),
        });
    }
    e.layout = layout;
    g.episode = Some(e);
    g
}

/// The matrix grid: cells as wide as fit between 5 and 6 columns, the rest scrolled, with
/// the cursor always in view.
fn matrix(
    body: Rect,
    (cols, rows): (usize, usize),
    scroll: (usize, usize),
    cursor: Option<(usize, usize)>,
) -> MatrixGeometry {
    let cell_w = (body.width / cols.max(1) as u16).clamp(MATRIX_CELL, MATRIX_CELL_WIDE);
    let shown_cols = cols.min((body.width / cell_w) as usize);
    let shown_rows = rows.min(body.height as usize);
    let first = |want: usize, n: usize, shown: usize, cur: Option<usize>| {
        let mut f = want.min(n.saturating_sub(shown));
        if let Some(c) = cur {
            if c < f {
                f = c;
            } else if shown > 0 && c >= f + shown {
                f = c + 1 - shown;
            }
        }
        f
    };
    MatrixGeometry {
        body,
        cell_w,
        first_col: first(scroll.0, cols, shown_cols, cursor.map(|c| c.0)),
        shown_cols,
        first_row: first(scroll.1, rows, shown_rows, cursor.map(|c| c.1)),
        shown_rows,
        cols,
        rows,
    }
}

/// Inside a bordered panel.
pub fn inner(r: Rect) -> Rect {
    Rect {
        x: r.x.saturating_add(1),
        y: r.y.saturating_add(1),
        width: r.width.saturating_sub(2),
        height: r.height.saturating_sub(2),
    }
}

/// The cells an image of `img_w × img_h` pixels takes inside `area` at `font`, as large as
/// fits with its aspect ratio kept, centred horizontally.
pub(crate) fn image_rect(area: Rect, font: FontSize, img_w: u32, img_h: u32) -> Rect {
    if area.width == 0 || area.height == 0 || img_w == 0 || img_h == 0 {
        return Rect::new(area.x, area.y, 0, 0);
    }
    let (fw, fh) = (font.width.max(1) as f64, font.height.max(1) as f64);
    let aspect = img_w as f64 / img_h as f64;
    // Width in cells that the full height would need.
    let w_for_h = (area.height as f64 * fh * aspect / fw).floor();
    let (w, h) = if w_for_h <= area.width as f64 {
        (w_for_h.max(1.0) as u16, area.height)
    } else {
        let h = (area.width as f64 * fw / aspect / fh).floor().max(1.0) as u16;
        (area.width, h.min(area.height))
    };
    Rect::new(area.x + (area.width - w) / 2, area.y, w, h)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_size_from_80x24_up_fits() {
        for (w, h) in [(80, 24), (100, 30), (120, 34), (200, 60)] {
            let area = Rect::new(0, 0, w, h);
            let l = episode(area, None, 2);
            for (p, r) in &l.panels {
                assert!(r.right() <= w && r.bottom() <= h, "{p:?} {r:?} in {w}x{h}");
                assert!(
                    r.width >= 10 && r.height >= 3,
                    "{p:?} too small: {r:?} in {w}x{h}"
                );
            }
            assert_eq!(l.get(Panel::Metrics).is_some(), w >= 120);
        }
        for (zoom, depth, reveal) in [
            (false, false, false),
            (false, true, true),
            (true, true, false),
        ] {
            let l = annotate(Rect::new(0, 0, 80, 24), zoom, depth, reveal);
            for (p, r) in &l.panels {
                assert!(r.right() <= 80 && r.bottom() <= 24 && r.width >= 10 && r.height >= 3);
                assert!(*p != Panel::Matrix && *p != Panel::Thought, "{p:?}");
            }
            assert_eq!(l.get(Panel::DepthMap).is_some(), depth && !zoom);
            assert_eq!(l.get(Panel::Timeline).is_some(), reveal && !zoom);
        }
        let z = episode(Rect::new(0, 0, 80, 24), Some(Panel::Frame), 1);
        assert_eq!(z.panels, vec![(Panel::Frame, Rect::new(0, 1, 80, 22))]);
    }

    #[test]
    fn images_keep_their_aspect() {
        let r = image_rect(Rect::new(0, 0, 100, 10), FontSize::new(10, 20), 1280, 720);
        assert_eq!((r.width, r.height), (35, 10));
        let r = image_rect(Rect::new(0, 0, 20, 30), FontSize::new(10, 20), 1280, 720);
        assert_eq!((r.width, r.height), (20, 5));
    }
}
