//! Misalignment overlays: the claims of each run's thoughts, found and resolved by the
//! claims module (`claims::finder::find_episode`, never re-derived here) on a worker thread
//! ([`worker`]) once per run and episode, and kept here for the panels to read: the
//! verdict of each cited cell, the claim spans of a thought ([`highlight`]), each
//! episode's mismatch count for the browser, and the steps the mismatch jumps visit. On
//! synthetic episodes the worker also reads the label map of the step on screen, so the
//! cursor can name the object under it. Nothing here knows the app: its side lives in
//! `app/claims.rs` and the drawing in `panels/claims.rs`, as docs/inspector.md ("Which
//! module may import which") lays the layers out.

pub(crate) mod highlight;
pub mod worker;

use std::collections::{BTreeMap, HashMap, HashSet};
use std::sync::Arc;

use ratatui::style::Color;

use crate::theme::Theme;
use agrivln_claims::finder::{EpisodeFindings, StepFindings};
use agrivln_claims::{FrameTruth, Verdict};
use agrivln_core::episode::{EpisodeId, TimeKey};
use agrivln_depth::MatrixSize;

pub use worker::{ClaimsEvent, Request};

/// What the worker found for one run.
#[derive(Debug, Clone, Default)]
pub(crate) struct RunClaims {
    /// The matrix size its prompts printed (claims cite cells of that grid), once known.
    pub size: Option<MatrixSize>,
    /// Why its claims cannot be checked at all (no depth source for its matrices).
    pub error: Option<String>,
    /// Every episode has been analysed.
    pub done: bool,
    /// Episodes analysed so far (with claims or without).
    pub analysed: usize,
    /// Which, so that one analysed again is not counted twice.
    seen: std::collections::HashSet<EpisodeId>,
    /// Per episode: its claimed steps, or why they could not be analysed.
    pub episodes: HashMap<EpisodeId, Result<EpisodeClaims, String>>,
}

/// One episode's claimed steps, by time key.
#[derive(Debug, Clone, Default)]
pub(crate) struct EpisodeClaims {
    /// Steps with at least one claim.
    pub steps: BTreeMap<TimeKey, StepFindings>,
    /// Steps with a mismatch of either kind.
    pub mismatches: usize,
}

impl From<EpisodeFindings> for EpisodeClaims {
    fn from(f: EpisodeFindings) -> EpisodeClaims {
        let mut out = EpisodeClaims::default();
        for s in f.claimed {
            let Ok(key) = s.time.parse::<TimeKey>() else {
                continue;
            };
            if s.has_mismatch() {
                out.mismatches += 1;
            }
            out.steps.insert(key, s);
        }
        out
    }
}

/// The label map of one step, reduced to the matrix grid (or why it could not be read).
pub type Truth = Result<Arc<FrameTruth>, String>;

/// The overlays' state: what the worker sent, and where to ask for more.
#[derive(Default)]
pub(crate) struct ClaimsState {
    /// Per run, in the order of `App::runs`.
    pub runs: Vec<RunClaims>,
    /// Label maps of steps asked for; only the open episode's are kept.
    truth: HashMap<(EpisodeId, TimeKey), Truth>,
    pending: HashSet<(EpisodeId, TimeKey)>,
    hurried: HashSet<EpisodeId>,
    client: Option<worker::Client>,
}

impl std::fmt::Debug for ClaimsState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ClaimsState")
            .field("runs", &self.runs.len())
            .finish_non_exhaustive()
    }
}

impl ClaimsState {
    /// A state fed by `client` for `runs` runs.
    pub fn new(runs: usize, client: worker::Client) -> ClaimsState {
        ClaimsState {
            runs: vec![RunClaims::default(); runs],
            client: Some(client),
            ..ClaimsState::default()
        }
    }

    /// Whether the runs' claims are being (or were) analysed: without that, the browser
    /// has no mismatch column and the footers do not offer the mismatch keys.
    pub fn started(&self) -> bool {
        self.client.is_some()
    }

    /// Keeps one answer of the worker.
    pub(crate) fn receive(&mut self, ev: ClaimsEvent) {
        match ev {
            ClaimsEvent::Source { run, size } => {
                if let Some(r) = self.runs.get_mut(run) {
                    r.size = Some(size);
                }
            }
            ClaimsEvent::RunFailed { run, error } => {
                if let Some(r) = self.runs.get_mut(run) {
                    r.error = Some(error);
                    r.done = true;
                }
            }
            ClaimsEvent::Episode { run, id, result } => {
                if let Some(r) = self.runs.get_mut(run) {
                    if r.seen.insert(id) {
                        r.analysed += 1;
                    }
                    // An episode read: whatever kept the run from being read (a live run's
                    // run.json not written yet) is gone.
                    r.error = None;
                    match result {
                        Ok(Some(f)) => {
                            r.episodes.insert(id, Ok(f.into()));
                        }
                        Ok(None) => {
                            r.episodes.remove(&id);
                        }
                        Err(e) => {
                            r.episodes.insert(id, Err(e));
                        }
                    }
                }
            }
            ClaimsEvent::RunDone { run } => {
                if let Some(r) = self.runs.get_mut(run) {
                    r.done = true;
                }
            }
            ClaimsEvent::Truth { id, key, result } => {
                self.pending.remove(&(id, key));
                // One episode's label maps at a time: they are only shown for the open one.
                self.truth.retain(|(e, _), _| *e == id);
                self.truth.insert((id, key), result);
            }
        }
    }

    /// Asks for the label map of `(id, key)` on a `cols × rows` grid unless it is known
    /// or asked for already.
    pub(crate) fn want_truth(&mut self, req: Request) {
        let Request::Truth { id, key, .. } = &req else {
            return;
        };
        let k = (*id, *key);
        if self.truth.contains_key(&k) || self.pending.contains(&k) {
            return;
        }
        if let Some(c) = &mut self.client {
            self.pending.insert(k);
            if let Some(answer) = c.ask(req) {
                self.receive(answer);
            }
        }
    }

    /// Asks for episode `id` of run `run` to be analysed again: a live run wrote a step of
    /// it, and its overlays must follow.
    pub(crate) fn again(&mut self, run: usize, id: EpisodeId) {
        if run >= self.runs.len() {
            return;
        }
        if let Some(c) = &mut self.client
            && let Some(answer) = c.ask(Request::Again { run, id })
        {
            self.receive(answer);
        }
    }

    /// Asks for episode `id` to be analysed next, once per episode, unless every run has
    /// it (or is done).
    pub(crate) fn hurry(&mut self, id: EpisodeId) {
        let known = self
            .runs
            .iter()
            .all(|r| r.done || r.episodes.contains_key(&id));
        if known || !self.hurried.insert(id) {
            return;
        }
        if let Some(c) = &mut self.client {
            let _ = c.ask(Request::Episode { id });
        }
    }

    /// How far the analysis is, while it runs: episodes analysed and to analyse, over the
    /// runs still at it (`episodes` per run). `None` once every run is done.
    pub fn progress(&self, episodes: usize) -> Option<(usize, usize)> {
        let going: Vec<&RunClaims> = self.runs.iter().filter(|r| !r.done).collect();
        if going.is_empty() || !self.started() {
            return None;
        }
        let done = going.iter().map(|r| r.analysed.min(episodes)).sum();
        Some((done, going.len() * episodes))
    }

    /// The label map of a step, once read.
    pub fn truth(&self, id: EpisodeId, key: TimeKey) -> Option<&Truth> {
        self.truth.get(&(id, key))
    }

    /// Run `run`'s claims about episode `id`: `None` while not analysed yet (or when the
    /// run has no predictions for it).
    pub fn episode(&self, run: usize, id: EpisodeId) -> Option<&Result<EpisodeClaims, String>> {
        self.runs.get(run)?.episodes.get(&id)
    }

    /// The claimed step of run `run` at `(id, key)`, if it has claims.
    pub fn step(&self, run: usize, id: EpisodeId, key: TimeKey) -> Option<&StepFindings> {
        self.episode(run, id)?.as_ref().ok()?.steps.get(&key)
    }

    /// Steps of episode `id` with a mismatch in run `run`: `None` while unknown.
    pub fn mismatches(&self, run: usize, id: EpisodeId) -> Option<usize> {
        match self.episode(run, id) {
            Some(Ok(e)) => Some(e.mismatches),
            Some(Err(_)) => None,
            // Analysed to the end without claims (or predictions) for it: none.
            None => self.runs.get(run).filter(|r| r.done).map(|_| 0),
        }
    }

    /// Times (seconds) of run `run`'s steps of episode `id` that hold a mismatch.
    pub(crate) fn mismatch_times(&self, run: usize, id: EpisodeId) -> Vec<f64> {
        match self.episode(run, id) {
            Some(Ok(e)) => e
                .steps
                .iter()
                .filter(|(_, s)| s.has_mismatch())
                .map(|(k, _)| k.seconds())
                .collect(),
            _ => Vec::new(),
        }
    }
}

/// The verdict shown on each cell a step's claims cite, `(col, row) → verdict`; where
/// claims disagree about a cell, the most severe verdict (mismatches first) wins.
pub(crate) fn cell_verdicts(step: &StepFindings) -> HashMap<(usize, usize), Verdict> {
    let mut out: HashMap<(usize, usize), Verdict> = HashMap::new();
    for f in &step.findings {
        for c in &f.cells {
            out.entry((c.col, c.row))
                .and_modify(|v| *v = (*v).min(f.verdict))
                .or_insert(f.verdict);
        }
    }
    out
}

/// The colour a verdict is drawn in: mismatches in the failure colours, ambiguity as a
/// warning, consistent claims as success, unresolved ones dimmed.
pub(crate) fn verdict_colour(t: &Theme, v: Verdict) -> Color {
    use agrivln_claims::Severity;
    match v.severity() {
        Severity::Worst => t.error,
        Severity::Wrong => t.bad,
        Severity::Doubtful => t.warn,
        Severity::Unchecked => t.dim,
        Severity::Fine => t.ok,
    }
}

/// `crop row · 0.44 m`: the object at a matrix cell by the label map, and the cell's value.
pub(crate) fn name_at(
    truth: &FrameTruth,
    col: usize,
    row: usize,
    value: Option<f32>,
    unit: &str,
) -> Option<String> {
    let i = truth.at(row, col)?;
    let o = truth.objects.get(i as usize)?;
    Some(match value {
        Some(v) if v.is_finite() => format!("{} · {v:.2} {unit}", o.name),
        _ => o.name.clone(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use agrivln_claims::TrueObject;

    #[test]
    fn the_analysis_says_how_far_it_is_until_every_run_is_done() {
        assert_eq!(ClaimsState::default().progress(6), None, "not started");
        let mut c = ClaimsState::new(2, worker::Client::Inline(Box::default()));
        assert_eq!(c.progress(6), Some((0, 12)));
        let id: EpisodeId = "farm_1".parse().unwrap();
        for run in [0, 1] {
            c.receive(ClaimsEvent::Episode {
                run,
                id,
                result: Ok(None),
            });
        }
        assert_eq!(c.progress(6), Some((2, 12)));
        // A run done (or failed) leaves the count.
        c.receive(ClaimsEvent::RunDone { run: 0 });
        assert_eq!(c.progress(6), Some((1, 6)));
        c.receive(ClaimsEvent::RunFailed {
            run: 1,
            error: "no depth".into(),
        });
        assert_eq!(c.progress(6), None);
    }

    #[test]
    fn the_most_severe_verdict_wins_a_shared_cell() {
        let thought = "The post ahead in the centre is 1.2 m away.";
        let m = vec![
            vec![5.0, 1.2, 5.0],
            vec![5.0, 5.0, 5.0],
            vec![1.2, 5.0, 5.0],
        ];
        let findings = agrivln_claims::analyse(thought, &m, None);
        assert!(!findings.is_empty());
        let step = StepFindings {
            time: "0'0".into(),
            action: None,
            label: None,
            right: true,
            stop: None,
            ended: false,
            after_end: false,
            text: thought.into(),
            findings,
        };
        let v = cell_verdicts(&step);
        assert!(!v.is_empty());
        assert!(v.keys().all(|&(c, r)| m[r][c] == 1.2), "{v:?}");
    }

    #[test]
    fn the_cursor_names_the_object_and_its_value() {
        let t = FrameTruth {
            cells: vec![vec![0, 1]],
            objects: vec![
                TrueObject {
                    class: "sky".into(),
                    name: "sky".into(),
                    target: false,
                    nearest: Some(80.0),
                    marked_by: None,
                },
                TrueObject {
                    class: "crop row".into(),
                    name: "crop row".into(),
                    target: false,
                    nearest: Some(0.4),
                    marked_by: None,
                },
            ],
        };
        assert_eq!(
            name_at(&t, 1, 0, Some(0.44), "m").as_deref(),
            Some("crop row · 0.44 m")
        );
        assert_eq!(name_at(&t, 0, 0, None, "m").as_deref(), Some("sky"));
        assert_eq!(name_at(&t, 5, 0, Some(1.0), "m"), None);
    }
}
