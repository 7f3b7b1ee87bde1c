//! `agrivln eval`.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::bail;

use agrivln_core::episode::{Dataset, Episode, EpisodeId};
use agrivln_core::problem::Severity;
use agrivln_core::run::RunDir;
use agrivln_core::run::shards::Shards;
use agrivln_core::run::written_on::written_on;
use agrivln_eval::report::{Format, ReportContext, render};
use agrivln_eval::uncertainty::{self, UncertaintyOptions};
use agrivln_eval::{EvalOptions, Params, Protocol, evaluate_shards};

/// Arguments of `agrivln eval`.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Protocols:
  a2a     exactly the reference evaluator: the stop scan runs from 2.0 s to the label stop, so a
          [STOP] before 2.0 s or after the label stop is never seen, and an episode that never
          stops (no_stop) scores NE 0.
  strict  the same judge and window, but a [STOP] counts at any step, a stop past the label
          stop adds the FORWARD steps taken after it to NE, and no_stop is scored with the
          forward path still ahead of the robot as NE (never a success).

Dataset episodes without a folder in a run count as failures and are named on stderr, and so
are episode folders without predictions (predict.json missing or `[]`). The Outcomes table's
\"ref. fails\" column counts the episodes the reference evaluator raises an exception on
(no folder, no predict.json, log.json or STL.json, ...), which agrivln scores all the same.
An episode whose info.json or label.json cannot be used (a length over 10,000 m, labels
without [STOP]) is named on stderr and left out; the others are scored and the exit status
is 1. A dataset passed as --run is refused.

With --write-evaluate every file is staged under a temporary name and renamed into place at the
end; Ctrl-C before then leaves the run exactly as it was. Per episode, predict.json's judges
land before evaluate.json, and neither when either cannot be written (a full disk): an error
names what of each episode was written, and evaluating again finishes it. Temporary files left
in the run by a killed agrivln are removed. Exit status: 0 (warnings included), 1 when a file
could not be read or written, an episode was left out, or the dataset holds errors `agrivln
check` reports (the other episodes are still scored and the table printed), 3 when episodes
that have not ended were scored as they stand (each is named: its lock is there, a run still
going, killed or suspended, or its run_status.json says running, stopped or failed), 130
after Ctrl-C.

Shards of one run written into folders of their own (`agrivln run --shard K/N --out DIR`
each) are one row with --merge: every --run folder is read as a shard of one run. Their
run.json files must agree on what makes results differ (as `agrivln run` compares them
before continuing a folder), or all be absent; an episode found in several folders is read
from the copy that ended (identical ended copies are fine, ended copies whose predict.json
differ are refused; when none ended, the one with the most steps, named as not ended).
With --write-evaluate each episode's evaluate.json and judges go into the folder its copy
was read from, its `exp` that folder's name; the other copies are left as they are.

Examples:
  agrivln eval -d A2A -r runs/fixed runs/mde-matrix
  agrivln eval -d A2A -r runs/mde-matrix-1 runs/mde-matrix-2 runs/mde-matrix-3 --merge
  agrivln eval -d A2A -r runs/mde-matrix-* --merge -f csv --write-evaluate

The first gives one row per run; the others one row for all the folders, named by what their
names share (\"mde-matrix (3 folders)\").")]
pub struct EvalArgs {
    /// The dataset the runs were made on.
    #[arg(
        long,
        short,
        value_name = "DATASET",
        required_unless_present = "agreement"
    )]
    pub dataset: Option<PathBuf>,
    /// A run folder (one {place}_{id} folder per episode); repeat or list several.
    #[arg(long = "run", short, value_name = "RUN", required_unless_present = "agreement", num_args = 1..)]
    pub runs: Vec<PathBuf>,
    /// Compare two runs step by step instead (two annotators, or an annotator and a model):
    /// per-step agreement, Cohen's kappa and the confusion table. Needs no dataset.
    #[arg(long, num_args = 2, value_names = ["RUN_A", "RUN_B"], conflicts_with_all = ["runs", "write_evaluate"])]
    pub agreement: Option<Vec<PathBuf>>,
    /// Read the --run folders as shards of one run (each written by `agrivln run --shard
    /// K/N` into its own --out) and score them as one row; their run.json files must agree.
    #[arg(long, requires = "runs", conflicts_with_all = ["agreement", "baseline"])]
    pub merge: bool,
    /// Output format.
    #[arg(long, short, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    /// The table with every split of a run on one line, however wide (by default its
    /// splits are stacked in blocks and its notes wrapped to fit 120 columns).
    #[arg(long)]
    pub wide: bool,
    /// Write evaluate.json into each episode's run folder and fill `judge` in predict.json,
    /// as the reference does.
    #[arg(long)]
    pub write_evaluate: bool,
    /// Evaluation rules.
    #[arg(long, value_enum, default_value_t = Protocol::A2a)]
    pub protocol: Protocol,
    /// Confidence level of the intervals shown beside SR and NE (ISR too in CSV and JSON):
    /// a number between 0 and 1 such as 0.9, or `none` for the bare point estimates.
    #[arg(long, value_name = "LEVEL|none", default_value = "0.95", value_parser = parse_ci)]
    pub ci: CiLevel,
    /// Bootstrap resamples per split (more: steadier interval ends, slower).
    #[arg(long, value_name = "N", default_value_t = 10_000, value_parser = clap::value_parser!(u32).range(100..=1_000_000))]
    pub resamples: u32,
    /// Seed of the resampling: the same seed gives the same intervals and p-values.
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Compare every other run with this one on the episodes both have: Δ with its interval
    /// and p-value per split (SR: exact McNemar test; NE, ISR: paired bootstrap), † in the
    /// tables where p < 1 − level. RUN is one of the --run folders (its path or its name).
    #[arg(long, value_name = "RUN")]
    pub baseline: Option<PathBuf>,
    /// Also draw the evaluation as a figure, FILE.svg or FILE.png: SR and NE per scene and
    /// per complexity with the --ci intervals, NE and stop-time error per episode.
    #[arg(long, value_name = "FILE", conflicts_with = "agreement")]
    pub plot: Option<PathBuf>,
}

/// `--ci`: a level in (0, 1), or none.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CiLevel(pub Option<f64>);

fn parse_ci(s: &str) -> Result<CiLevel, String> {
    if s.eq_ignore_ascii_case("none") {
        return Ok(CiLevel(None));
    }
    match s.parse::<f64>() {
        Ok(v) if v > 0.0 && v < 1.0 => Ok(CiLevel(Some(v))),
        _ => Err(format!(
            "{s:?} is not a confidence level: give a number between 0 and 1 (exclusive), such as 0.95, or `none`"
        )),
    }
}

/// A path as the file system resolves it (as given when it cannot be resolved).
fn canon(p: &std::path::Path) -> PathBuf {
    std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf())
}

/// The index of `--baseline` among the runs: the same path, or a run folder of that name.
fn baseline_index(baseline: &std::path::Path, runs: &[PathBuf]) -> anyhow::Result<usize> {
    let want = canon(baseline);
    if let Some(i) = runs.iter().position(|r| canon(r) == want) {
        return Ok(i);
    }
    let named: Vec<usize> = (0..runs.len())
        .filter(|&i| runs[i].file_name() == Some(baseline.as_os_str()))
        .collect();
    match named.as_slice() {
        [i] => Ok(*i),
        [] => bail!(
            "--baseline {}: not one of the --run folders; pass one of them ({})",
            baseline.display(),
            runs.iter()
                .map(|r| r.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
        _ => bail!(
            "--baseline {}: several --run folders have that name; pass the baseline's path",
            baseline.display()
        ),
    }
}

/// Calls `f` on the first Ctrl-C (from a watcher thread); a second Ctrl-C quits at once.
/// Without it the process would die between writing temporary files and renaming them.
/// The handler is registered before this returns, so no Ctrl-C after it is missed.
fn on_ctrl_c(f: fn()) {
    let Ok(rt) = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
    else {
        return;
    };
    #[cfg(unix)]
    let signal = {
        let _guard = rt.enter();
        tokio::signal::unix::signal(tokio::signal::unix::SignalKind::interrupt())
    };
    std::thread::spawn(move || {
        rt.block_on(async {
            #[cfg(unix)]
            {
                let Ok(mut signal) = signal else { return };
                if signal.recv().await.is_some() {
                    f();
                    if signal.recv().await.is_some() {
                        std::process::exit(130);
                    }
                }
            }
            #[cfg(not(unix))]
            if tokio::signal::ctrl_c().await.is_ok() {
                f();
                if tokio::signal::ctrl_c().await.is_ok() {
                    std::process::exit(130);
                }
            }
        });
    });
}

/// What `agrivln eval` scores, resolved once from the arguments: the dataset loaded, the
/// runs checked, the baseline found.
struct EvalPlan {
    /// The dataset folder, as given.
    dataset_root: PathBuf,
    /// Its episodes, loaded.
    episodes: Vec<Episode>,
    /// Errors `agrivln check` reports in files the episodes were still scored from (a gap
    /// between label segments, an empty instruction): said as they were found, and the
    /// exit status is then 1.
    dataset_errors: usize,
    /// Episodes whose info.json or label.json cannot be used (said as they were found):
    /// left out, the others scored, and the exit status is then 1.
    skipped: Vec<EpisodeId>,
    /// The index of `--baseline` among the runs.
    baseline: Option<usize>,
    /// How each run is scored.
    opts: EvalOptions,
}

impl EvalPlan {
    fn resolve(a: &EvalArgs) -> anyhow::Result<EvalPlan> {
        // A bad picture name is refused before the runs are read.
        if let Some(p) = &a.plot {
            agrivln_figure::Format::of(p, "--plot")?;
            agrivln_figure::output::check_target(p)?;
        }
        let dataset_root = a.dataset.clone().unwrap_or_default();
        let (episodes, dataset_errors, skipped) = load_episodes(&dataset_root)?;
        // The same folder twice would be scored and compared with itself as if it were two runs.
        for (i, r) in a.runs.iter().enumerate() {
            if let Some(j) = (0..i).find(|&j| canon(&a.runs[j]) == canon(r)) {
                bail!(
                    "--run {} is given twice (as {} and {}): pass each run once",
                    r.display(),
                    a.runs[j].display(),
                    r.display()
                );
            }
        }
        let baseline = match &a.baseline {
            Some(b) => Some(baseline_index(b, &a.runs)?),
            None => None,
        };
        if baseline.is_some() && a.runs.len() < 2 {
            bail!("--baseline needs at least one other --run to compare with it");
        }
        Ok(EvalPlan {
            dataset_root,
            episodes,
            dataset_errors,
            skipped,
            baseline,
            opts: EvalOptions {
                protocol: a.protocol,
                write_evaluate: a.write_evaluate,
                params: Params::default(),
            },
        })
    }
}

/// The dataset's usable episodes, the number of errors found in files that could still be
/// scored, and the episodes left out because their info.json or label.json cannot be used
/// (each named on stderr). One bad episode does not stop the others: the reference scores
/// every episode it can, and so does agrivln. Only a dataset with no usable episode is an
/// error.
fn load_episodes(
    dataset_root: &std::path::Path,
) -> anyhow::Result<(Vec<Episode>, usize, Vec<EpisodeId>)> {
    let (dataset, notes) = Dataset::discover(dataset_root)?;
    for n in notes {
        agrivln_core::say!("{n}");
    }
    let mut episodes: Vec<Episode> = Vec::with_capacity(dataset.episodes.len());
    let mut skipped = Vec::new();
    let mut errors = 0;
    for (dir, r) in dataset.episodes.iter().zip(dataset.load_all()) {
        match r {
            Ok((ep, problems)) => {
                // What the reference tolerates but is likely a mistake (a [STOP] before the
                // last segment, a negative length) is scored as the reference scores it, and
                // said.
                for p in &problems {
                    agrivln_core::say!("{p}");
                    errors += usize::from(p.severity == Severity::Error);
                }
                episodes.push(ep)
            }
            Err(e) => {
                agrivln_core::say!("error: {e}; {} is left out of the scores", dir.id);
                skipped.push(dir.id);
            }
        }
    }
    if episodes.is_empty() {
        bail!(
            "none of the {} episode{} of {} can be evaluated; fix the files above (`agrivln check {}` lists every problem)",
            skipped.len(),
            if skipped.len() == 1 { "" } else { "s" },
            dataset_root.display(),
            dataset_root.display()
        );
    }
    Ok((episodes, errors, skipped))
}

/// Runs the command.
pub fn run(a: EvalArgs) -> anyhow::Result<ExitCode> {
    if let Some(pair) = &a.agreement {
        return agreement(&pair[0], &pair[1], a.format);
    }
    let plan = EvalPlan::resolve(&a)?;
    if a.write_evaluate {
        on_ctrl_c(agrivln_eval::interrupt);
    }
    // Refused before anything is scored: folders that are not one run's shards.
    let merged = if a.merge {
        Some(Shards::merge(&a.runs)?)
    } else {
        None
    };
    let mut evaluations = Vec::new();
    let mut sources = Vec::new();
    let mut failed = false;
    let mut unfinished = false;
    for i in 0..if merged.is_some() { 1 } else { a.runs.len() } {
        // Each folder is opened in its turn, so the runs before a missing one are said.
        let src = match &merged {
            Some(m) => m.clone(),
            None => Shards::one(RunDir::open(&a.runs[i])?),
        };
        let Some(mut ev) = score_run(&plan, &src)? else {
            return Ok(ExitCode::from(130));
        };
        // Their folders are the dataset's, not strays: said once, as skipped.
        ev.unknown.retain(|id| !plan.skipped.contains(id));
        say_duplicates(&src);
        failed |= say_problems(&src, &ev, plan.episodes.len());
        unfinished |= say_unfinished(&src, &plan);
        evaluations.push(ev);
        sources.push(src);
    }
    // Two folders of one name (runs/fixed, other/fixed) are told apart by their paths.
    let names: Vec<String> = evaluations.iter().map(|e| e.name.clone()).collect();
    for (e, src) in evaluations.iter_mut().zip(&sources) {
        if names.iter().filter(|n| **n == e.name).count() > 1 {
            e.name = src.label();
        }
    }
    report(&a, &plan, &sources, &evaluations)?;
    // Every closing line is said, then the status is decided once: 1 for any error, 3 for
    // scores that are not final, else 0.
    if a.write_evaluate && !failed {
        let n: usize = evaluations
            .iter()
            .map(|e| e.scores.len() - e.missing.len())
            .sum();
        agrivln_core::say!(
            "wrote evaluate.json and judges for {n} episode folder{}",
            if n == 1 { "" } else { "s" }
        );
    }
    let skipped = say_skipped(&plan);
    if plan.dataset_errors > 0 {
        agrivln_core::say!(
            "error: {}: {} error{} in the dataset (listed above), scored as the reference scores them; fix the files (`agrivln check {}` lists every problem)",
            plan.dataset_root.display(),
            plan.dataset_errors,
            if plan.dataset_errors == 1 { "" } else { "s" },
            plan.dataset_root.display()
        );
    }
    Ok(if failed || skipped || plan.dataset_errors > 0 {
        ExitCode::from(1)
    } else if unfinished {
        ExitCode::from(EXIT_UNFINISHED)
    } else {
        ExitCode::SUCCESS
    })
}

/// Says which dataset episodes were left out of the scores; true when there were any (the
/// exit status is then 1).
fn say_skipped(plan: &EvalPlan) -> bool {
    if plan.skipped.is_empty() {
        return false;
    }
    let n = plan.skipped.len();
    agrivln_core::say!(
        "error: {}: {n} of {} episodes left out of the scores because {} files cannot be used (listed above): {}; fix them (`agrivln check {}` lists every problem) and evaluate again",
        plan.dataset_root.display(),
        n + plan.episodes.len(),
        if n == 1 { "its" } else { "their" },
        list(&plan.skipped),
        plan.dataset_root.display()
    );
    true
}

/// The exit status when the table holds episodes that had not ended (a run still going,
/// killed or suspended): their scores are in it, as the reference scores what is there,
/// but they are not final.
const EXIT_UNFINISHED: u8 = 3;

/// Names each episode of merged shard folders found in more than one of them, with the
/// copy read and why.
fn say_duplicates(src: &Shards) {
    const SHOWN: usize = 12;
    let d = &src.duplicates;
    if d.is_empty() {
        return;
    }
    agrivln_core::say!(
        "note: {}: {} episode{} in more than one folder, each read from one copy:",
        src.label(),
        d.len(),
        if d.len() == 1 { " is" } else { "s are" },
    );
    for (id, why) in d.iter().take(SHOWN) {
        agrivln_core::say!("  {id}: {why}");
    }
    if d.len() > SHOWN {
        agrivln_core::say!("  … and {} more", d.len() - SHOWN);
    }
}

/// Names each scored episode of a run that has not ended (its lock is there, or its
/// run_status.json says `running`, `stopped` or `failed`); true when there were any.
fn say_unfinished(src: &Shards, plan: &EvalPlan) -> bool {
    const SHOWN: usize = 12;
    let ids: Vec<_> = plan.episodes.iter().map(|e| e.id).collect();
    let found = src.unfinished(&ids);
    if found.is_empty() {
        return false;
    }
    agrivln_core::say!(
        "warning: {}: {} episode{} not ended and {} scored as {} stand{} (the scores are not final; exit status 3):",
        src.label(),
        found.len(),
        if found.len() == 1 { " has" } else { "s have" },
        if found.len() == 1 { "is" } else { "are" },
        if found.len() == 1 { "it" } else { "they" },
        if found.len() == 1 { "s" } else { "" },
    );
    for f in found.iter().take(SHOWN) {
        agrivln_core::say!("  {f}");
    }
    if found.len() > SHOWN {
        agrivln_core::say!(
            "  … and {} more (`agrivln check --run` lists every one)",
            found.len() - SHOWN
        );
    }
    true
}

/// Scores one run (a folder, or merged shard folders); `None` when Ctrl-C stopped it (the
/// run is left as it was).
fn score_run(plan: &EvalPlan, src: &Shards) -> anyhow::Result<Option<agrivln_eval::RunEvaluation>> {
    for run in &src.folders {
        if let Some(why) = agrivln_eval::run::dataset_passed_as_run(run, &plan.dataset_root) {
            bail!(
                "{} {why}, not a run folder: pass the folder `agrivln run --out` wrote (one {{place}}_{{id}} folder of predict.json, STL.json, log.json per episode) as --run",
                run.root.display()
            );
        }
    }
    let ev = evaluate_shards(&plan.episodes, src, &plan.opts);
    if ev.interrupted {
        agrivln_core::say!(
            "interrupted: {} was left as it was (no evaluate.json or judge written)",
            src.label()
        );
        return Ok(None);
    }
    Ok(Some(ev))
}

/// Says on stderr what of a run could not be scored as it stands; true when a file could
/// not be read or written (the exit status is then 1).
fn say_problems(src: &Shards, ev: &agrivln_eval::RunEvaluation, dataset_episodes: usize) -> bool {
    let root = src.label();
    for w in &ev.warnings {
        agrivln_core::say!("{w}");
    }
    if !ev.missing.is_empty() {
        let ours = src.folders.iter().any(|f| {
            agrivln_core::run::RunManifest::load(&f.root)
                .ok()
                .flatten()
                .is_some()
        });
        agrivln_core::say!(
            "warning: {}: no folder for {} of {} dataset episodes, scored as failures: {}{}",
            root,
            ev.missing.len(),
            dataset_episodes,
            list(&ev.missing),
            if ours {
                format!("; {}", agrivln_core::run::unfinished::NOT_STARTED)
            } else {
                String::new()
            }
        );
    }
    if !ev.unknown.is_empty() {
        agrivln_core::say!(
            "warning: {}: {} episode folder{} not in the dataset, not scored: {}",
            root,
            ev.unknown.len(),
            if ev.unknown.len() == 1 {
                " is"
            } else {
                "s are"
            },
            list(&ev.unknown)
        );
    }
    if !ev.no_predictions.is_empty() {
        agrivln_core::say!(
            "warning: {}: {} episode folder{} no predictions (predict.json missing or empty), scored as never stopping: {}",
            root,
            ev.no_predictions.len(),
            if ev.no_predictions.len() == 1 {
                " holds"
            } else {
                "s hold"
            },
            list(&ev.no_predictions)
        );
    }
    if !ev.swept.is_empty() {
        agrivln_core::say!(
            "{}: removed {} left by interrupted agrivln processes",
            root,
            ev.swept.describe()
        );
    }
    say_errors(&root, ev)
}

/// The run's read and write errors, and a line for each kind; true when there were any.
fn say_errors(root: &str, ev: &agrivln_eval::RunEvaluation) -> bool {
    let mut failed = false;
    for e in &ev.errors {
        agrivln_core::say!("error: {e}");
    }
    let unread = ev.errors.len() - ev.write_failures;
    if unread > 0 {
        failed = true;
        agrivln_core::say!(
            "error: {}: {unread} run file{} could not be read (listed above); {} episode{} scored as failures",
            root,
            if unread == 1 { "" } else { "s" },
            if unread == 1 { "its" } else { "their" },
            if unread == 1 { " was" } else { "s were" },
        );
    }
    if ev.write_failures > 0 {
        failed = true;
        let folders = ev.scores.len() - ev.missing.len() - unread;
        agrivln_core::say!(
            "error: {}: evaluate.json and judges written for {} of {folders} episode folders; {} {} not (listed above, each with what of it was written)",
            root,
            folders - ev.write_failures,
            ev.write_failures,
            if ev.write_failures == 1 {
                "was"
            } else {
                "were"
            },
        );
    }
    failed
}

/// The tables (with intervals and the baseline's comparisons) on stdout, and `--plot`.
fn report(
    a: &EvalArgs,
    plan: &EvalPlan,
    sources: &[Shards],
    evaluations: &[agrivln_eval::RunEvaluation],
) -> anyhow::Result<()> {
    let uncertainty = (a.ci.0.is_some() || plan.baseline.is_some()).then(|| {
        let opts = UncertaintyOptions {
            level: a.ci.0.unwrap_or(0.95),
            resamples: a.resamples as usize,
            seed: a.seed,
        };
        let mut u = uncertainty::compute(evaluations, plan.baseline, &opts);
        u.show_intervals = a.ci.0.is_some();
        u
    });
    // Merged folders agree on run.json (Shards::merge checked it): the first one says it.
    let manifests = sources
        .iter()
        .map(|src| {
            agrivln_core::run::RunManifest::load(&src.folders[0].root).unwrap_or_else(|e| {
                agrivln_core::say!("warning: {e}; the table says nothing of what made this run");
                None
            })
        })
        .collect();
    let written = sources
        .iter()
        .map(|src| {
            let dirs: Vec<PathBuf> = plan
                .episodes
                .iter()
                .filter_map(|e| src.episode_dir(e.id))
                .collect();
            written_on(&dirs)
        })
        .collect();
    let ctx = ReportContext {
        dataset: plan.dataset_root.display().to_string(),
        protocol: a.protocol,
        uncertainty,
        manifests,
        written,
        width: (!a.wide).then_some(agrivln_eval::report::TABLE_WIDTH),
    };
    agrivln_core::out!("{}", render(a.format, evaluations, &ctx));
    if let Some(p) = &a.plot {
        agrivln_figure::plot::write_plot(
            p,
            evaluations,
            ctx.uncertainty.as_ref(),
            &ctx.dataset,
            a.protocol,
        )?;
        agrivln_core::say!("wrote {}", p.display());
    }
    Ok(())
}

fn list(ids: &[agrivln_core::episode::EpisodeId]) -> String {
    const SHOWN: usize = 12;
    let mut s: Vec<String> = ids.iter().take(SHOWN).map(ToString::to_string).collect();
    if ids.len() > SHOWN {
        s.push(format!("… and {} more", ids.len() - SHOWN));
    }
    s.join(", ")
}

fn agreement(a: &std::path::Path, b: &std::path::Path, format: Format) -> anyhow::Result<ExitCode> {
    use agrivln_core::run::EvalRun;
    use agrivln_eval::agreement::{agreement, render};
    let (ra, rb) = (RunDir::open(a)?, RunDir::open(b)?);
    let (ids_a, _) = ra.episodes();
    let (ids_b, _) = rb.episodes();
    let common: Vec<_> = ids_a
        .iter()
        .copied()
        .filter(|id| ids_b.binary_search(id).is_ok())
        .collect();
    if common.is_empty() {
        bail!(
            "{} and {} have no episode in common: agreement compares the same episodes",
            a.display(),
            b.display()
        );
    }
    let mut loaded = Vec::with_capacity(common.len());
    for &id in &common {
        let pa = EvalRun::load(&ra.episode_dir(id))?;
        let pb = EvalRun::load(&rb.episode_dir(id))?;
        loaded.push((id, pa.predictions, pb.predictions));
    }
    let pairs: Vec<_> = loaded
        .iter()
        .map(|(id, x, y)| (*id, x.as_slice(), y.as_slice()))
        .collect();
    let result = agreement(&pairs);
    if format == Format::Json {
        let doc = serde_json::json!({"run_a": ra.name, "run_b": rb.name, "agreement": result});
        agrivln_core::out!(
            "{}",
            String::from_utf8_lossy(&agrivln_core::fsio::to_json_bytes(&doc, 2))
        );
    } else {
        agrivln_core::out!(
            "{}",
            agrivln_core::text::visible_lines(&render(&result, &ra.name, &rb.name))
        );
    }
    Ok(ExitCode::SUCCESS)
}
