//! Where each panel goes, from 80×24 upward, with one panel zoomed to the whole body.
//! Shared by drawing and by mouse hit-testing so both agree on every rectangle.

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
    pub const ZOOM_ORDER: [Panel; 7] = [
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
    pub compact_metrics: bool,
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
    let timeline_h = (runs.max(1) as u16 + 4).min(body.height / 3).max(4);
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
        let bottom = RLayout::default()
            .direction(Direction::Horizontal)
            .constraints([Constraint::Percentage(55), Constraint::Percentage(45)])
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
        // The matrix needs 3 columns a value to show whole metres: 16 × 3 + borders.
        let matrix_w = (area.width / 2).max(50.min(area.width.saturating_sub(28)));
        let bottom = RLayout::default()
            .direction(Direction::Horizontal)
            .constraints([Constraint::Length(matrix_w), Constraint::Min(0)])
            .split(halves[1]);
        let side = RLayout::default()
            .direction(Direction::Vertical)
            .constraints([Constraint::Percentage(40), Constraint::Percentage(60)])
            .split(bottom[1]);
        panels.extend([
            (Panel::Frame, top[0]),
            (Panel::DepthMap, top[1]),
            (Panel::Matrix, bottom[0]),
            (Panel::Subtasks, side[0]),
            (Panel::Thought, side[1]),
        ]);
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
pub fn image_rect(area: Rect, font: FontSize, img_w: u32, img_h: u32) -> Rect {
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
