//! A whole run from disk: every step's thought analysed against the matrix its model was
//! sent, with the step's action, label and stop, in parallel over episodes.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use rayon::prelude::*;

use super::frames::EpisodeFrames;
use super::source::{MatrixSource, Override};
use super::{Finding, analyse};
use agrivln_core::episode::{Action, Episode, EpisodeId, Place, TimeKey};
use agrivln_core::run::{Prediction, PredictionCore, RunDir, StopType};
use agrivln_eval::score_actions;

/// How a step's action relates to the episode's end.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopWhen {
    /// A `[STOP]` before the label stop: the robot stopped short.
    Premature,
    /// A `[STOP]` at or after the label stop.
    OnTime,
}

/// One step with claims.
#[derive(Debug, Clone)]
pub struct StepFindings {
    /// The time key as written.
    pub time: String,
    /// The predicted action as written.
    pub action: Option<String>,
    /// The label's action at that time.
    pub label: Option<Action>,
    /// The evaluator's judge of the action.
    pub right: bool,
    /// A `[STOP]` step: before the label stop or not.
    pub stop: Option<StopWhen>,
    /// The stop scan saw this step's `[STOP]` and ended the episode there.
    pub ended: bool,
    /// The step comes after the step that decided the episode (a repeat STOP, say).
    pub after_end: bool,
    /// The text the claims were read from (their spans index it).
    pub text: String,
    /// The claims of the step's thought.
    pub findings: Vec<Finding>,
}

impl StepFindings {
    /// The step holds a mismatch of either kind.
    pub fn has_mismatch(&self) -> bool {
        self.findings.iter().any(|f| f.verdict.is_mismatch())
    }
}

/// One episode of a run.
#[derive(Debug, Clone)]
pub struct EpisodeFindings {
    /// The episode.
    pub id: EpisodeId,
    /// Steps with predictions.
    pub steps: usize,
    /// Steps with at least one claim.
    pub claimed: Vec<StepFindings>,
    /// The episode has ground truth (synthetic): object verdicts and distance errors apply.
    pub synthetic: bool,
    /// Steps whose object truth came from marks (episodes without label maps).
    pub marked_steps: usize,
    /// The evaluator's success (1) or failure (0).
    pub sr: u8,
    /// The evaluator's navigation error, metres.
    pub ne: f64,
}

/// A whole run.
#[derive(Debug, Clone)]
pub struct RunFindings {
    /// The run's name (its folder's).
    pub name: String,
    /// The run folder.
    pub root: PathBuf,
    /// What the matrices were rebuilt from.
    pub source: String,
    /// Episodes analysed, in dataset order.
    pub episodes: Vec<EpisodeFindings>,
    /// Dataset episodes the run has no predictions for.
    pub missing: Vec<EpisodeId>,
    /// Episodes that could not be analysed, each one sentence naming the file.
    pub errors: Vec<String>,
}

impl RunFindings {
    /// The scenes present, in their order.
    pub fn places(&self) -> Vec<Place> {
        let mut p: Vec<Place> = self.episodes.iter().map(|e| e.id.place).collect();
        p.sort();
        p.dedup();
        p
    }
}

/// Options of a finder pass.
#[derive(Debug, Clone, Default)]
pub struct FindOptions {
    /// Instead of run.json's depth source.
    pub over: Override,
    /// Progress lines on stderr.
    pub progress: bool,
    /// The folder of object marks (`marks`), read for episodes without label maps.
    pub marks: Option<PathBuf>,
    /// A grounding model's answers (`grounding::cache_folder`), for the objects no mark
    /// names.
    pub grounded: Option<PathBuf>,
}

/// Analyses the run at `root` over `episodes`.
pub fn find_run(
    episodes: &[Episode],
    root: &Path,
    opts: &FindOptions,
) -> anyhow::Result<RunFindings> {
    let run = RunDir::open(root)?;
    let synthetic = episodes.first().is_some_and(|e| e.is_synthetic());
    let source = MatrixSource::for_run(root, &opts.over, synthetic)?;
    let done = AtomicUsize::new(0);
    let start = Instant::now();
    let last = std::sync::Mutex::new(Instant::now());
    let results: Vec<Result<Option<EpisodeFindings>, String>> = episodes
        .par_iter()
        .map(|ep| {
            let marks = [opts.marks.as_deref(), opts.grounded.as_deref()];
            let r = find_episode_marked(ep, &run.episode_dir(ep.id), &source, &marks);
            let n = done.fetch_add(1, Ordering::Relaxed) + 1;
            if opts.progress {
                let mut l = last.lock().unwrap_or_else(|p| p.into_inner());
                if l.elapsed() >= Duration::from_secs(2) {
                    *l = Instant::now();
                    agrivln_core::say!(
                        "misalign: {}: {n}/{} episodes, {:.0} s",
                        run.name,
                        episodes.len(),
                        start.elapsed().as_secs_f64()
                    );
                }
            }
            r
        })
        .collect();
    let mut out = RunFindings {
        name: run.name.clone(),
        root: root.to_path_buf(),
        source: source.describe.clone(),
        episodes: Vec::new(),
        missing: Vec::new(),
        errors: Vec::new(),
    };
    for (ep, r) in episodes.iter().zip(results) {
        match r {
            Ok(Some(f)) => out.episodes.push(f),
            Ok(None) => out.missing.push(ep.id),
            Err(e) => out.errors.push(e),
        }
    }
    Ok(out)
}

/// The text a step's claims are read from: the thought, else the raw reply (which holds
/// the thought too, so one of them is enough).
fn step_text(p: &Prediction) -> Option<&str> {
    p.thought
        .as_deref()
        .filter(|t| !t.trim().is_empty())
        .or_else(|| p.extra.get("raw_reply").and_then(|v| v.as_str()))
}

/// One episode; `Ok(None)` when the run has no predictions for it. The marks in the
/// dataset's own marks folder (`marks::default_folder`) are its object truth where it has
/// no label maps: the viewer and the figures see what `agrivln misalign` sees.
pub fn find_episode(
    ep: &Episode,
    dir: &Path,
    source: &MatrixSource,
) -> Result<Option<EpisodeFindings>, String> {
    let marks = super::marks::default_folder(&ep.dir);
    find_steps(ep, dir, source, &[Some(&marks)], None)
}

/// [`find_episode`] for the steps at `keys` only (a figure of one step): the other steps'
/// frames are not read. The episode's score is still the evaluator's over every step.
pub fn find_episode_at(
    ep: &Episode,
    dir: &Path,
    source: &MatrixSource,
    keys: &[TimeKey],
) -> Result<Option<EpisodeFindings>, String> {
    let marks = super::marks::default_folder(&ep.dir);
    find_steps(ep, dir, source, &[Some(&marks)], Some(keys))
}

/// [`find_episode`] with object marks as the truth of the frames that have no label map:
/// `marks` are folders, a person's first, then a grounding model's (a mark in an earlier
/// folder wins over one of the same object and frame in a later one).
pub fn find_episode_marked(
    ep: &Episode,
    dir: &Path,
    source: &MatrixSource,
    marks: &[Option<&Path>],
) -> Result<Option<EpisodeFindings>, String> {
    find_steps(ep, dir, source, marks, None)
}

/// The finder over one episode, every step or those at `only`.
fn find_steps(
    ep: &Episode,
    dir: &Path,
    source: &MatrixSource,
    marks: &[Option<&Path>],
    only: Option<&[TimeKey]>,
) -> Result<Option<EpisodeFindings>, String> {
    let path = dir.join(agrivln_core::run::names::PREDICT);
    let preds: Option<Vec<Prediction>> =
        agrivln_core::run::dir::read_optional(&path).map_err(|e| e.to_string())?;
    let Some(preds) = preds.filter(|p| !p.is_empty()) else {
        return Ok(None);
    };
    let cores: Vec<PredictionCore> = preds
        .iter()
        .map(|p| PredictionCore {
            time: p.time.clone(),
            action: p.action.clone(),
            judge: None,
        })
        .collect();
    let t_stop = ep.stop_time();
    // The evaluator's own score, so that a case is ranked by what decided the episode.
    let score = score_actions(ep, cores);
    let judges = &score.judges;
    let decided = (score.kind != StopType::NoStop).then_some(score.stop_t);
    let mut claimed = Vec::new();
    let mut frames = EpisodeFrames::open(ep, source, marks)?;
    let mut marked_steps = 0;
    for (i, p) in preds.iter().enumerate() {
        let Some(text) = step_text(p) else { continue };
        let Some(key) = p.key() else { continue };
        // Cheap first: most thoughts of a run without depth words cost no depth read.
        if only.is_some_and(|k| !k.contains(&key)) || !super::may_claim(text) {
            continue;
        }
        let (matrix, t) = frames.frame(key)?;
        marked_steps += usize::from(!frames.labelled() && t.is_some());
        let findings = analyse(text, &matrix.values, t.as_ref());
        if findings.is_empty() {
            continue;
        }
        let secs = p.seconds();
        let is_stop = p.is_stop();
        claimed.push(StepFindings {
            time: p.time.clone(),
            action: p.action.clone(),
            label: secs.and_then(|s| ep.labels.action_at(s)),
            right: judges.get(i).copied().unwrap_or(false),
            stop: is_stop.then(|| {
                if secs.is_some_and(|s| s < t_stop) {
                    StopWhen::Premature
                } else {
                    StopWhen::OnTime
                }
            }),
            ended: is_stop && score.kind == StopType::ValidStop && secs == Some(score.stop_t),
            after_end: decided.is_some_and(|d| secs.is_some_and(|s| s > d)),
            text: text.to_string(),
            findings,
        });
    }
    Ok(Some(EpisodeFindings {
        id: ep.id,
        steps: preds.len(),
        claimed,
        synthetic: frames.labelled(),
        marked_steps,
        sr: score.sr,
        ne: score.ne,
    }))
}
