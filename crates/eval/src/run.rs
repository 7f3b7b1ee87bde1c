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
use agrivln_core::episode::{Episode, EpisodeId};
use agrivln_core::fsio::{self, FileError};
use agrivln_core::problem::Problem;
use agrivln_core::run::shards::Shards;
use agrivln_core::run::{EvalRun, RunDir, dir as rundir};

/// How to evaluate.
#[derive(Debug, Clone, Copy, Default)]
pub struct EvalOptions {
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
    /// The run folder (of merged shard folders, the first).
    pub root: PathBuf,
    /// Every folder its episodes were read from: `root` alone, or the merged shard folders.
    pub folders: Vec<PathBuf>,
    /// One score per dataset episode, in dataset order.
    pub scores: Vec<EpisodeScore>,
    /// Dataset episodes the run has no folder for (scored as failures).
    pub missing: Vec<EpisodeId>,
    /// Run folders for episodes the dataset lacks (not scored).
    pub unknown: Vec<EpisodeId>,
    /// Episodes whose folder holds no predictions (predict.json missing or empty): scored
    /// as runs that never stop.
    pub no_predictions: Vec<EpisodeId>,
    /// Files that could not be read (their episodes are scored as if the run had no
    /// predictions for them) or written (each says what of its episode was written).
    pub errors: Vec<FileError>,
    /// How many episodes' files could not all be written (each has its error in `errors`).
    pub write_failures: usize,
    /// Temporary files of dead agrivln processes removed from the run (with
    /// `write_evaluate` only).
    pub swept: fsio::Leftovers,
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

/// What evaluating one episode gave.
struct EpisodeOutcome {
    score: EpisodeScore,
    errors: Vec<FileError>,
    /// Its judges and verdict, to be committed together.
    writes: fsio::StagedGroup,
    /// The folder exists but holds no predictions (predict.json missing or `[]`).
    no_predictions: bool,
    /// Temporary files of dead processes removed from its folder.
    swept: fsio::Leftovers,
    /// Its files could not be staged, so none was written.
    unwritten: bool,
}

/// Evaluates `run` over `episodes`.
pub fn evaluate_run(episodes: &[Episode], run: &RunDir, opts: &EvalOptions) -> RunEvaluation {
    evaluate_shards(episodes, &Shards::one(run.clone()), opts)
}

/// Evaluates a run read from one folder or from merged shard folders
/// (crates/core/src/run/shards.rs) over `episodes`, as one run. With `write_evaluate`
/// each episode's judges and evaluate.json go into the folder its copy was read from,
/// with that folder's name as `exp`, as evaluating that folder alone would write them.
pub fn evaluate_shards(episodes: &[Episode], run: &Shards, opts: &EvalOptions) -> RunEvaluation {
    let mut swept = fsio::Leftovers::default();
    if opts.write_evaluate {
        for f in &run.folders {
            swept.extend(fsio::sweep_stale_temps(&f.root));
        }
    }
    let results: Vec<EpisodeOutcome> = episodes
        .par_iter()
        .map(|ep| evaluate_one(ep, run.folder(ep.id), opts))
        .collect();
    let mut scores = Vec::with_capacity(results.len());
    let mut errors = Vec::new();
    let mut groups = Vec::new();
    let mut no_predictions = Vec::new();
    let mut write_failures = 0;
    for r in results {
        write_failures += r.unwritten as usize;
        if r.no_predictions {
            no_predictions.push(r.score.id);
        }
        scores.push(r.score);
        errors.extend(r.errors);
        groups.push(r.writes);
        swept.extend(r.swept);
    }
    // Every file was written under a temporary name first; now they replace the old ones
    // (see `fsio::Staged` for why in two phases).
    // Checked once, here: renames that have begun all finish (a run is then fully
    // evaluated), and before them nothing is written at all.
    let stopped = interrupted();
    if stopped {
        // Dropping them removes the temporary files.
        drop(groups);
    } else {
        for f in fsio::commit_groups(groups) {
            write_failures += 1;
            errors.push(describe_failure(f));
        }
    }
    let missing = scores.iter().filter(|s| s.missing).map(|s| s.id).collect();
    let unknown = run
        .ids()
        .into_iter()
        .filter(|id| episodes.binary_search_by_key(id, |e| e.id).is_err())
        .collect();
    let splits = Splits::of(&scores);
    RunEvaluation {
        name: run.name.clone(),
        root: run.folders[0].root.clone(),
        folders: run.folders.iter().map(|f| f.root.clone()).collect(),
        scores,
        missing,
        unknown,
        no_predictions,
        errors,
        write_failures,
        warnings: run.warnings.clone(),
        splits,
        interrupted: stopped,
        swept,
    }
}

/// One sentence for an episode whose files did not all land, saying what did.
fn describe_failure(f: fsio::GroupFailure) -> FileError {
    let name = |p: &PathBuf| {
        p.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    let mut what = f.error.what;
    if !f.committed.is_empty() {
        let done: Vec<String> = f.committed.iter().map(name).collect();
        what.push_str(&format!(
            "; only {} was written: evaluate again to finish this episode",
            done.join(" and ")
        ));
    } else if !f.dropped.is_empty() {
        let left: Vec<String> = f.dropped.iter().map(name).collect();
        what.push_str(&format!(
            "; {} was not written either, so this episode is as it was",
            left.join(" and ")
        ));
    }
    FileError::new(f.error.path, what)
}

/// Whether `run` is a dataset rather than a run folder: the same folder as the dataset,
/// or episode folders with info.json or label.json and no run file in any of them.
pub fn dataset_passed_as_run(run: &RunDir, dataset_root: &std::path::Path) -> Option<String> {
    use agrivln_core::run::names;
    let same = match (run.root.canonicalize(), dataset_root.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    if same {
        return Some("is the dataset itself".into());
    }
    let (ids, _) = run.episodes();
    let run_files = [
        names::PREDICT,
        names::STL,
        names::LOG,
        names::TOKEN,
        names::EVALUATE,
    ];
    let mut dataset_files = false;
    for id in ids {
        let dir = run.episode_dir(id);
        if run_files.iter().any(|f| dir.join(f).exists()) {
            return None;
        }
        dataset_files |= dir.join("label.json").exists() || dir.join("info.json").exists();
    }
    dataset_files.then(|| {
        "holds episodes (info.json, label.json) and no run file (predict.json, STL.json, log.json, token.json, evaluate.json), so it is a dataset".into()
    })
}

/// Scores `ep` from its folder in `run` (`None`: no folder holds it).
fn evaluate_one(ep: &Episode, run: Option<&RunDir>, opts: &EvalOptions) -> EpisodeOutcome {
    let outcome = |score, errors| EpisodeOutcome {
        score,
        errors,
        writes: fsio::StagedGroup::default(),
        no_predictions: false,
        swept: fsio::Leftovers::default(),
        unwritten: false,
    };
    // No folder (or interrupted: nothing will be written or shown, so skip the work).
    let Some(run) = run.filter(|_| !interrupted()) else {
        return outcome(
            score_episode(ep, None, &opts.params, opts.protocol),
            Vec::new(),
        );
    };
    let dir = run.episode_dir(ep.id);
    // A folder we write into is cleared of what killed writers left there.
    let swept = if opts.write_evaluate {
        fsio::sweep_stale_temps(&dir)
    } else {
        fsio::Leftovers::default()
    };
    // With --write-evaluate predict.json is parsed once, into raw entries the judges are
    // written back into and the cores scored here.
    let predict = dir.join(agrivln_core::run::names::PREDICT);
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
            s.reference_fails = Some("a run file cannot be read");
            return EpisodeOutcome {
                swept,
                ..outcome(s, vec![e])
            };
        }
    };
    let score = score_episode(ep, Some(&loaded), &opts.params, opts.protocol);
    let mut out = EpisodeOutcome {
        no_predictions: loaded.predictions.is_empty(),
        swept,
        ..outcome(score, Vec::new())
    };
    if opts.write_evaluate && !interrupted() {
        let score = &out.score;
        // The judges first, then the verdict: committed in that order, evaluate.json is
        // never newer than the judges it was computed from. If either cannot be staged,
        // neither is written.
        // Rewrite predict.json only when a judge changes: a second evaluation leaves the
        // file (and its modification time) alone. Every other field is copied from the
        // text read above, byte for byte.
        let stale = loaded
            .predictions
            .iter()
            .zip(&score.judges)
            .any(|(p, &ok)| p.judge.as_ref().and_then(Value::as_str) != Some(judge_str(ok)));
        let judged = if stale {
            let staged = match (&entries, &text) {
                (Some(entries), Some(text)) => {
                    let bytes = rundir::render_judges(entries, &judges(score), text.len());
                    fsio::stage(&predict, &bytes)
                }
                (None, Some(text)) => rundir::stage_judges_from(&predict, text, &judges(score)),
                (_, None) => rundir::stage_judges(&dir, &judges(score)),
            };
            staged.map(|w| {
                Some(match stamp {
                    Some(st) => w.if_unchanged_since(st),
                    None => w,
                })
            })
        } else {
            Ok(None)
        };
        let judged = match judged {
            Ok(w) => w,
            Err(mut e) => {
                e.what.push_str(&format!(
                    "; {} was not written either, so this episode is as it was",
                    agrivln_core::run::names::EVALUATE
                ));
                out.errors.push(e);
                out.unwritten = true;
                return out;
            }
        };
        let file = evaluate_file(score, &run.name, ep, opts.protocol);
        match rundir::stage_evaluate(&dir, &file) {
            Ok(verdict) => {
                out.writes = fsio::StagedGroup(judged.into_iter().chain(verdict).collect())
            }
            Err(mut e) => {
                if judged.is_some() {
                    e.what.push_str(&format!(
                        "; the judges in {} were not written either, so this episode is as it was",
                        agrivln_core::run::names::PREDICT
                    ));
                }
                // Dropping `judged` removes its temporary file.
                out.errors.push(e);
                out.unwritten = true;
            }
        }
    }
    out
}

fn judges(score: &EpisodeScore) -> Vec<&'static str> {
    score.judges.iter().map(|&ok| judge_str(ok)).collect()
}
