//! The dashboard of the loaded runs (`D` in the browser): per-scene SR and NE, the focused
//! run's NE histogram, its stop types and its model-error and missing counts. Every number
//! is the evaluator's: each run's scores go through `eval::Splits::of` (the same aggregates
//! `agrivln eval` prints), computed once when the dashboard opens, never while drawing.
//! Selecting a bar filters the browser to the episodes behind it ([`Pick`]).

use crate::data::{RunData, RunEpisode};
use agrivln_core::episode::{Episode, Place};
use agrivln_core::run::StopType;
use agrivln_eval::{Aggregate, EpisodeScore, Params, Protocol, Splits, score_episode};

/// Edges of the NE histogram's bins, metres (the last bin is open).
pub(crate) const NE_BINS: [f64; 7] = [0.0, 0.5, 1.0, 2.0, 3.0, 5.0, f64::INFINITY];

/// The dashboard's charts, in the order the selection moves through them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Chart {
    /// Per-scene SR, a bar per run.
    SceneSr,
    /// Per-scene NE, a bar per run.
    SceneNe,
    /// The focused run's NE histogram.
    NeHistogram,
    /// The focused run's outcomes: stop types, model errors, missing episodes.
    Outcomes,
}

impl Chart {
    /// Every chart, in order.
    pub const ALL: [Chart; 4] = [
        Chart::SceneSr,
        Chart::SceneNe,
        Chart::NeHistogram,
        Chart::Outcomes,
    ];
}

/// The outcome bars of [`Chart::Outcomes`].
pub(crate) const OUTCOMES: [Outcome; 5] = [
    Outcome::Kind(StopType::ValidStop),
    Outcome::Kind(StopType::Deviation),
    Outcome::Kind(StopType::NoStop),
    Outcome::ModelError,
    Outcome::Missing,
];

/// One bar of the outcomes chart.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Episodes the evaluator ended with this stop type.
    Kind(StopType),
    /// Episodes with a failed step (a prediction without an action).
    ModelError,
    /// Episodes the run has no folder for.
    Missing,
}

impl Outcome {
    /// The bar's label.
    pub fn label(self) -> &'static str {
        match self {
            Outcome::Kind(StopType::ValidStop) => "stop",
            Outcome::Kind(StopType::Deviation) => "deviation",
            Outcome::Kind(StopType::NoStop) => "no_stop",
            Outcome::ModelError => "model error",
            Outcome::Missing => "missing",
        }
    }

    /// Its count in an aggregate.
    pub fn count(self, a: &Aggregate) -> usize {
        match self {
            Outcome::Kind(StopType::ValidStop) => a.valid_stop,
            Outcome::Kind(StopType::Deviation) => a.deviation,
            Outcome::Kind(StopType::NoStop) => a.no_stop,
            Outcome::ModelError => a.failed_episodes,
            Outcome::Missing => a.missing,
        }
    }

    fn admits(self, s: &EpisodeScore) -> bool {
        match self {
            Outcome::Kind(k) => s.kind == k,
            Outcome::ModelError => s.failed_steps > 0,
            Outcome::Missing => s.missing,
        }
    }
}

/// What a selected bar filters the browser to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pick {
    /// Episodes of a scene.
    Scene(Place),
    /// Episodes whose NE (focused run) is in `[lo, hi)`.
    Ne(f64, f64),
    /// Episodes with this outcome in the focused run.
    Outcome(Outcome),
}

impl Pick {
    /// For the browser's title.
    pub fn describe(&self, run: &str) -> String {
        match self {
            Pick::Scene(p) => format!("scene {p}"),
            Pick::Ne(lo, hi) => format!("NE {} in {run}", bin_label(*lo, *hi)),
            Pick::Outcome(o) => format!("{} in {run}", o.label()),
        }
    }
}

/// `0.5–1 m`, `5+ m`.
pub(crate) fn bin_label(lo: f64, hi: f64) -> String {
    if hi.is_finite() {
        format!("{lo}–{hi} m")
    } else {
        format!("{lo}+ m")
    }
}

/// One run's numbers, from the evaluator.
#[derive(Debug, Clone)]
pub struct RunNumbers {
    /// The run's name.
    pub name: String,
    /// Its aggregates over every dataset episode (missing ones scored as eval scores them).
    pub splits: Splits,
    /// Its per-episode scores, in dataset order (the histogram bins their NE).
    pub scores: Vec<EpisodeScore>,
    /// Episodes whose run files could not be read (left out of the aggregates).
    pub unreadable: usize,
    /// Episodes the background scorer has not scored yet (left out until it has).
    pub pending: usize,
}

impl RunNumbers {
    /// Episodes per NE bin.
    pub fn histogram(&self) -> Vec<usize> {
        NE_BINS
            .windows(2)
            .map(|w| {
                self.scores
                    .iter()
                    .filter(|s| !s.missing && s.ne >= w[0] && s.ne < w[1])
                    .count()
            })
            .collect()
    }
}

/// The dashboard's state: the numbers (made when it opens) and the selected bar.
#[derive(Debug, Clone, Default)]
pub struct Dashboard {
    /// Per run, in the app's order.
    pub runs: Vec<RunNumbers>,
    /// The scenes present in the dataset, in the standard order.
    pub scenes: Vec<Place>,
    /// The selected chart (index into [`Chart::ALL`]).
    pub chart: usize,
    /// The selected bar of each chart.
    pub bar: [usize; 4],
    /// Scores arrived since the numbers were made.
    pub stale: bool,
}

/// Scores every loaded episode against one run: its score, or the evaluator's score of a
/// missing episode when the run has no folder for it.
fn scores(r: &RunData, episodes: &[Episode]) -> (Vec<EpisodeScore>, usize, usize) {
    let mut out = Vec::new();
    let (mut unreadable, mut pending) = (0, 0);
    for ep in episodes {
        match (r.score(ep.id), r.episodes.get(&ep.id)) {
            (Some(s), _) => out.push(s.clone()),
            (None, Some(RunEpisode::Pending)) => pending += 1,
            (None, Some(_)) => unreadable += 1,
            (None, None) => out.push(missing(ep)),
        }
    }
    (out, unreadable, pending)
}

fn missing(ep: &Episode) -> EpisodeScore {
    score_episode(ep, None, &Params::default(), Protocol::A2a)
}

impl Dashboard {
    /// The numbers of every run over the dataset's loaded episodes.
    pub fn of(runs: &[RunData], episodes: &[Episode]) -> Dashboard {
        let numbers = runs
            .iter()
            .map(|r| {
                let (scores, unreadable, pending) = scores(r, episodes);
                RunNumbers {
                    name: r.name.clone(),
                    splits: Splits::of(&scores),
                    scores,
                    unreadable,
                    pending,
                }
            })
            .collect();
        let scenes = Place::ALL
            .into_iter()
            .filter(|p| episodes.iter().any(|e| e.place() == *p))
            .collect();
        Dashboard {
            runs: numbers,
            scenes,
            ..Dashboard::default()
        }
    }

    pub(crate) fn selected_chart(&self) -> Chart {
        Chart::ALL[self.chart.min(Chart::ALL.len() - 1)]
    }

    /// How many bars (groups, for the scene charts) a chart has.
    pub fn bars(&self, c: Chart) -> usize {
        match c {
            Chart::SceneSr | Chart::SceneNe => self.scenes.len(),
            Chart::NeHistogram => NE_BINS.len() - 1,
            Chart::Outcomes => OUTCOMES.len(),
        }
    }

    /// Moves the selection: `dc` charts and `db` bars.
    pub fn step(&mut self, dc: isize, db: isize) {
        let n = Chart::ALL.len() as isize;
        self.chart = (self.chart as isize + dc).rem_euclid(n) as usize;
        let bars = self.bars(self.selected_chart()).max(1) as isize;
        let b = &mut self.bar[self.chart];
        *b = (*b as isize + db).clamp(0, bars - 1) as usize;
    }

    /// What the selected bar stands for.
    pub fn pick(&self) -> Option<Pick> {
        let b = self.bar[self.chart];
        match self.selected_chart() {
            Chart::SceneSr | Chart::SceneNe => self.scenes.get(b).copied().map(Pick::Scene),
            Chart::NeHistogram => Some(Pick::Ne(NE_BINS[b], NE_BINS[b + 1])),
            Chart::Outcomes => OUTCOMES.get(b).copied().map(Pick::Outcome),
        }
    }
}

/// Whether episode `ep` is one of the picked bar's, for the focused run `runs[run]`.
pub(crate) fn admits(runs: &[RunData], pick: Pick, ep: &Episode, run: usize) -> bool {
    match pick {
        Pick::Scene(p) => ep.place() == p,
        Pick::Ne(lo, hi) => runs
            .get(run)
            .and_then(|r| r.score(ep.id))
            .is_some_and(|s| !s.missing && s.ne >= lo && s.ne < hi),
        Pick::Outcome(o) => {
            let Some(r) = runs.get(run) else {
                return false;
            };
            match r.score(ep.id) {
                Some(s) => o.admits(s),
                None => o == Outcome::Missing && !r.episodes.contains_key(&ep.id),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_selection_wraps_charts_and_clamps_bars() {
        let mut d = Dashboard {
            scenes: vec![Place::Farm, Place::Garden],
            ..Dashboard::default()
        };
        assert_eq!(d.pick(), Some(Pick::Scene(Place::Farm)));
        d.step(0, 5);
        assert_eq!(d.pick(), Some(Pick::Scene(Place::Garden)));
        d.step(-1, 0);
        assert_eq!(d.selected_chart(), Chart::Outcomes);
        d.step(0, 2);
        assert_eq!(
            d.pick(),
            Some(Pick::Outcome(Outcome::Kind(StopType::NoStop)))
        );
        d.step(-1, 99);
        assert_eq!(d.pick(), Some(Pick::Ne(5.0, f64::INFINITY)));
        assert_eq!(bin_label(5.0, f64::INFINITY), "5+ m");
        assert_eq!(bin_label(0.5, 1.0), "0.5–1 m");
    }
}
