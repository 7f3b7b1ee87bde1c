//! Evaluating one run folder against a dataset, optionally writing evaluate.json and the
//! judges back, as the reference does.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

use rayon::prelude::*;
use serde_json::Value;

use super::aggregate::Splits;
use super::episode::{EpisodeScore, evaluate_file, score_episode};
use super::judge::judge_str;
use super::params::{Params, Protocol};
use crate::episode::{Episode, EpisodeId};
use crate::fsio::{self, FileError, Staged};
use crate::problem::Problem;
use crate::run::{EvalRun, RunDir, dir as rundir};

/// How to evaluate.
#[derive(Debug, Clone, Copy, Default)]
pub struct EvalOptions {
    /// The protocol.
    pub protocol: Protocol,
    /// Write evaluate.json and fill `judge` in predict.json.
    pub write_evaluate: bool,
    /// The constants.
    pub params: Params,
}

/// The evaluation of one run.
#[derive(Debug, Clone)]
pub struct RunEvaluation {
    /// The experiment name (the run folder's name).
    pub name: String,
    /// The run folder.
    pub root: PathBuf,
    /// One score per dataset episode, in dataset order.
    pub scores: Vec<EpisodeScore>,
    /// Dataset episodes the run has no folder for (scored as failures).
    pub missing: Vec<EpisodeId>,
    /// Run folders for episodes the dataset lacks (not scored).
    pub unknown: Vec<EpisodeId>,
    /// Files that could not be read or written; their episodes are scored as if the run had
    /// no predictions for them.
    pub errors: Vec<FileError>,
    /// Skipped folders and similar notes.
    pub warnings: Vec<Problem>,
    /// Aggregates.
    pub splits: Splits,
    /// [`interrupt`] came before anything was written: the run folder is as it was.
    pub interrupted: bool,
}

/// Set by [`interrupt`]; once set, evaluations stage nothing more and commit nothing.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Asks every evaluation in progress to stop writing (a Ctrl-C handler calls this): files
/// staged so far are removed instead of renamed into place, so an interrupted
/// `--write-evaluate` leaves the run as it was (no half-judged run, no temporary files).
/// Renames already under way finish; each is atomic. For the process's lifetime: a later
/// evaluation in the same process writes nothing either.
pub fn interrupt() {
    INTERRUPTED.store(true, Ordering::SeqCst);
}

/// True once [`interrupt`] was called.
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::SeqCst)
}

/// Evaluates `run` over `episodes`.
pub fn evaluate_run(episodes: &[Episode], run: &RunDir, opts: &EvalOptions) -> RunEvaluation {
    let (run_ids, warnings) = run.episodes();
    let results: Vec<(EpisodeScore, Vec<FileError>, Vec<Staged>)> = episodes
        .par_iter()
        .map(|ep| evaluate_one(ep, run, &run_ids, opts))
        .collect();
    let mut scores = Vec::with_capacity(results.len());
    let mut errors = Vec::new();
    let mut staged = Vec::new();
    for (s, e, w) in results {
        scores.push(s);
        errors.extend(e);
        staged.extend(w);
    }
    // Every file was written under a temporary name first; now they replace the old ones
    // (see `fsio::Staged` for why in two phases).
    // Checked once, here: renames that have begun all finish (a run is then fully
    // evaluated), and before them nothing is written at all.
    let stopped = interrupted();
    if stopped {
        // Dropping them removes the temporary files.
        drop(staged);
    } else {
        errors.extend(fsio::commit_all(staged));
    }
    let missing = scores.iter().filter(|s| s.missing).map(|s| s.id).collect();
    let unknown = run_ids
        .iter()
        .copied()
        .filter(|id| episodes.binary_search_by_key(id, |e| e.id).is_err())
        .collect();
    let splits = Splits::of(&scores);
    RunEvaluation {
        name: run.name.clone(),
        root: run.root.clone(),
        scores,
        missing,
        unknown,
        errors,
        warnings,
        splits,
        interrupted: stopped,
    }
}

fn evaluate_one(
    ep: &Episode,
    run: &RunDir,
    run_ids: &[EpisodeId],
    opts: &EvalOptions,
) -> (EpisodeScore, Vec<FileError>, Vec<Staged>) {
    // No folder (or interrupted: nothing will be written or shown, so skip the work).
    if interrupted() || run_ids.binary_search(&ep.id).is_err() {
        return (
            score_episode(ep, None, &opts.params, opts.protocol),
            Vec::new(),
            Vec::new(),
        );
    }
    let dir = run.episode_dir(ep.id);
    // With --write-evaluate predict.json is parsed once, into raw entries the judges are
    // written back into and the cores scored here.
    let predict = dir.join(crate::run::names::PREDICT);
    // Taken before reading: a runner still writing this run must not lose a step to us.
    let stamp = opts
        .write_evaluate
        .then(|| fsio::file_stamp(&predict))
        .flatten();
    let text = opts
        .write_evaluate
        .then(|| fsio::read_bytes(&predict, fsio::FileKind::Json).ok())
        .flatten();
    // Only worth it when judges will change (a run never evaluated): the typed loader is
    // quicker when they are current.
    let unjudged = |t: &&[u8]| {
        memchr::memmem::find(t, b"\"judge\": \"null\"").is_some()
            || memchr::memmem::find(t, b"\"judge\"").is_none()
    };
    let raw = text.as_deref().filter(unjudged).and_then(rundir::parse_raw);
    let (entries, loaded) = match raw {
        Some((entries, cores)) => (Some(entries), EvalRun::load_with(&dir, Some(cores))),
        None => (None, EvalRun::load(&dir)),
    };
    let loaded = match loaded {
        Ok(r) => r,
        Err(e) => {
            let mut s = score_episode(ep, Some(&EvalRun::default()), &opts.params, opts.protocol);
            s.missing = false;
            return (s, vec![e], Vec::new());
        }
    };
    let score = score_episode(ep, Some(&loaded), &opts.params, opts.protocol);
    let mut errors = Vec::new();
    let mut staged = Vec::new();
    if opts.write_evaluate && !interrupted() {
        let file = evaluate_file(&score, &run.name, ep, opts.protocol);
        match rundir::stage_evaluate(&dir, &file) {
            Ok(w) => staged.extend(w),
            Err(e) => errors.push(e),
        }
        // Rewrite predict.json only when a judge changes: a second evaluation leaves the
        // file (and its modification time) alone. Every other field is copied from the
        // text read above, byte for byte.
        let stale = loaded
            .predictions
            .iter()
            .zip(&score.judges)
            .any(|(p, &ok)| p.judge.as_ref().and_then(Value::as_str) != Some(judge_str(ok)));
        if stale {
            let judged = match (&entries, &text) {
                (Some(entries), Some(text)) => {
                    let bytes = rundir::render_judges(entries, &judges(&score), text.len());
                    fsio::stage(&predict, &bytes)
                }
                (None, Some(text)) => rundir::stage_judges_from(&predict, text, &judges(&score)),
                (_, None) => rundir::stage_judges(&dir, &judges(&score)),
            };
            match judged {
                Ok(w) => staged.push(match stamp {
                    Some(st) => w.if_unchanged_since(st),
                    None => w,
                }),
                Err(e) => errors.push(e),
            }
        }
    }
    (score, errors, staged)
}

fn judges(score: &EpisodeScore) -> Vec<&'static str> {
    score.judges.iter().map(|&ok| judge_str(ok)).collect()
}
