//! Where the dashboard's charts and bars lie on the screen, worked out once for the drawing
//! (panels/dashboard.rs) and for a click (input.rs hands the position to the app), so that
//! the bar a click lands on is the bar drawn there.

use ratatui::layout::{Constraint, Layout, Rect};

use crate::dashboard::{Chart, Dashboard, OUTCOMES};

/// The dashboard's header, four chart frames and footer for `area`.
pub(crate) fn areas(area: Rect) -> (Rect, [Rect; 4], Rect) {
    let [header, body, footer] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Min(0),
        Constraint::Length(2),
    ])
    .areas(area);
    let [top, bottom] =
        Layout::vertical([Constraint::Percentage(50), Constraint::Percentage(50)]).areas(body);
    let [a, b] =
        Layout::horizontal([Constraint::Percentage(50), Constraint::Percentage(50)]).areas(top);
    let [c, d] =
        Layout::horizontal([Constraint::Percentage(50), Constraint::Percentage(50)]).areas(bottom);
    (header, [a, b, c, d], footer)
}

/// Bar width for `groups` groups of `bars` bars in `w` columns, with one column between
/// groups and `gap` between the bars of a group.
pub(crate) fn bar_width(w: u16, groups: usize, bars: usize, gap: u16) -> u16 {
    let gaps = groups.saturating_sub(1) as u16 + (groups * bars.saturating_sub(1)) as u16 * gap;
    (w.saturating_sub(gaps) / (groups * bars).max(1) as u16).clamp(1, 6)
}

/// One chart on the screen.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ChartPlace {
    /// The chart with its border.
    pub frame: Rect,
    /// The scale, left of the bars.
    pub axis: Rect,
    /// The bars and their labels.
    pub plot: Rect,
    /// The scale's top value, as written.
    pub top: String,
    /// Columns of one bar.
    pub bar_w: u16,
    /// Columns from one selectable bar (a scene's group of bars, or a bar) to the next.
    pub slot: u16,
    /// Selectable bars.
    pub bars: usize,
}

/// The value at the top of a chart's scale, for the focused run `run`.
pub(crate) fn scale_top(d: &Dashboard, run: usize, chart: Chart) -> String {
    match chart {
        Chart::SceneSr => "100".to_string(),
        Chart::SceneNe => format!("{:.1}", scene_ne_max(d)),
        Chart::NeHistogram => d
            .runs
            .get(run)
            .map_or(0, |r| r.histogram().into_iter().max().unwrap_or(0))
            .to_string(),
        Chart::Outcomes => {
            let all = d.runs.get(run).and_then(|r| r.splits.all.clone());
            OUTCOMES
                .iter()
                .map(|o| all.as_ref().map_or(0, |a| o.count(a)))
                .max()
                .unwrap_or(0)
                .to_string()
        }
    }
}

/// The largest per-scene NE of every run (the NE chart's scale).
pub(crate) fn scene_ne_max(d: &Dashboard) -> f64 {
    d.runs
        .iter()
        .flat_map(|r| r.splits.scenes.iter().map(|(_, a)| a.ne))
        .fold(0.0f64, f64::max)
}

/// Where `chart` lies in `frame`.
pub(crate) fn place(d: &Dashboard, run: usize, chart: Chart, frame: Rect) -> ChartPlace {
    let inner = Rect::new(
        frame.x.saturating_add(1),
        frame.y.saturating_add(1),
        frame.width.saturating_sub(2),
        frame.height.saturating_sub(2),
    );
    let top = scale_top(d, run, chart);
    let axis_w = (top.chars().count() as u16 + 1).min(inner.width / 4);
    let [axis, plot] =
        Layout::horizontal([Constraint::Length(axis_w), Constraint::Min(0)]).areas(inner);
    let bars = d.bars(chart);
    let (bar_w, slot) = match chart {
        Chart::SceneSr | Chart::SceneNe => {
            let k = d.runs.len().max(1);
            let bw = bar_width(plot.width, d.scenes.len(), k, 0);
            (bw, bw * k as u16 + 1)
        }
        Chart::NeHistogram | Chart::Outcomes => {
            let bw = bar_width(plot.width, 1, bars, 1);
            (bw, bw + 1)
        }
    };
    ChartPlace {
        frame,
        axis,
        plot,
        top,
        bar_w,
        slot,
        bars,
    }
}

/// The chart and bar drawn at `(x, y)` on a dashboard filling `area`, if any.
pub(crate) fn bar_at(
    d: &Dashboard,
    run: usize,
    area: Rect,
    x: u16,
    y: u16,
) -> Option<(usize, usize)> {
    let (_, frames, _) = areas(area);
    frames
        .iter()
        .zip(Chart::ALL)
        .enumerate()
        .find_map(|(i, (frame, chart))| {
            let p = place(d, run, chart, *frame);
            let r = p.plot;
            if x < r.x || x >= r.right() || y < r.y || y >= r.bottom() {
                return None;
            }
            let bar = ((x - r.x) / p.slot.max(1)) as usize;
            // The gap after the last bar is no bar.
            (bar < p.bars && (x - r.x) % p.slot.max(1) < p.slot.saturating_sub(1).max(1))
                .then_some((i, bar))
        })
}
