//! The evaluation's rules as the viewer shows them, asked of `eval` and never re-derived:
//! the timeline's markers (which the marker jumps follow too) and the deviation window.

use agrivln_core::episode::Episode;
use agrivln_core::run::{EpisodeRun, StopType};
use agrivln_eval::{EpisodeScore, Params};

/// What a marker on the timeline stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MarkerKind {
    /// The label stop (▼).
    LabelStop,
    /// The verdict's stop of a valid stop (◆).
    PredictedStop,
    /// The start of the deviation window (═).
    DeviationWindow,
    /// The verdict's stop of a deviation (◆).
    DeviationStop,
    /// A predicted `[STOP]`.
    Stop,
}

impl MarkerKind {
    /// The words for it.
    pub fn label(self) -> &'static str {
        match self {
            MarkerKind::LabelStop => "label stop",
            MarkerKind::PredictedStop => "predicted stop",
            MarkerKind::DeviationWindow => "deviation window",
            MarkerKind::DeviationStop => "deviation stop",
            MarkerKind::Stop => "[STOP]",
        }
    }
}

/// A marker: its time in seconds and what it is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Marker {
    /// Seconds.
    pub t: f64,
    /// What it stands for.
    pub kind: MarkerKind,
}

/// The deviation window of a deviation verdict, `[start, end]` in seconds: the accuracy
/// window the scan stood on when it judged (`eval::scan::deviation_window`).
pub fn deviation_window(s: &EpisodeScore) -> (f64, f64) {
    agrivln_eval::scan::deviation_window(s.stop_t, &Params::default())
}

/// The markers of an episode against one run (or none), in time order: the label stop,
/// the verdict's stop, the deviation window's start, and every predicted `[STOP]`.
pub fn markers(ep: &Episode, run: Option<(&EpisodeRun, &EpisodeScore)>) -> Vec<Marker> {
    let mut m = vec![Marker {
        t: ep.stop_time(),
        kind: MarkerKind::LabelStop,
    }];
    if let Some((run, score)) = run {
        match score.kind {
            StopType::ValidStop => m.push(Marker {
                t: score.stop_t,
                kind: MarkerKind::PredictedStop,
            }),
            StopType::Deviation => {
                m.push(Marker {
                    t: deviation_window(score).0,
                    kind: MarkerKind::DeviationWindow,
                });
                m.push(Marker {
                    t: score.stop_t,
                    kind: MarkerKind::DeviationStop,
                });
            }
            StopType::NoStop => {}
        }
        for p in run.predictions().iter().filter(|p| p.is_stop()) {
            if let Some(t) = p.seconds() {
                m.push(Marker {
                    t,
                    kind: MarkerKind::Stop,
                });
            }
        }
    }
    m.sort_by(|a, b| a.t.total_cmp(&b.t));
    m
}

/// The matrix cell whose sample point is nearest to `(px, py)` (depth-array pixels).
pub(crate) fn nearest_cell(
    points: &crate::depth_adapter::SamplePoints,
    px: f64,
    py: f64,
) -> Option<(usize, usize)> {
    let mut best: Option<((usize, usize), f64)> = None;
    for (r, row) in points.iter().enumerate() {
        for (c, &(x, y)) in row.iter().enumerate() {
            let d = (x as f64 - px).powi(2) + (y as f64 - py).powi(2);
            if best.is_none_or(|(_, b)| d < b) {
                best = Some(((c, r), d));
            }
        }
    }
    best.map(|(c, _)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_points_pick_the_nearest_cell() {
        let pts = crate::depth_adapter::sample_points(640, 360, 16, 9);
        assert_eq!(nearest_cell(&pts, 0.0, 0.0), Some((0, 0)));
        assert_eq!(nearest_cell(&pts, 639.0, 359.0), Some((15, 8)));
        assert_eq!(nearest_cell(&pts, 61.0, 99.0), Some((1, 2)));
    }

    #[test]
    fn the_deviation_window_is_the_scans_own() {
        // The scan judged at t = stop_t + window / 2 over [t − window, t].
        let p = Params {
            window: 6.0,
            ..Params::default()
        };
        assert_eq!(agrivln_eval::scan::deviation_window(3.0, &p), (0.0, 6.0));
        assert_eq!(agrivln_eval::scan::deviation_window(5.0, &p), (2.0, 8.0));
        let d = Params::default();
        assert_eq!(agrivln_eval::scan::deviation_window(1.4, &d), (0.0, 3.4));
    }
}
