//! `agrivln run`: run a method over a dataset and write a run folder.

mod depth;
mod plan;

pub use plan::RunPlan;

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Duration;

use anyhow::{Context, bail};

use crate::cli::numbers;
use agrivln_agent::Cancel;
use agrivln_agent::batch::{Shard, run_batch};
use agrivln_agent::prompt::Representation;
use agrivln_agent::vlm::Api;
use agrivln_core::episode::Episode;
use agrivln_core::run::RunDir;
use agrivln_eval::report::{Format, ReportContext, render};
use agrivln_eval::{EvalOptions, evaluate_run};

/// Which method to run (the rows of the paper's table, plus offline baselines).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Method {
    /// AgriVLN: the VLM sees the frame only.
    Agrivln,
    /// MDE-AgriVLN with the depth matrix in the prompt.
    MdeMatrix,
    /// MDE-AgriVLN with the depth map as a second image.
    MdeMap,
    /// MDE-AgriVLN with both.
    MdeHybrid,
    /// A uniformly random move each step (seeded).
    Random,
    /// Always [FORWARD].
    Fixed,
    /// A heuristic on the depth matrix (no model).
    DepthRule,
    /// Replays the predictions of an earlier run (--replay RUN).
    Replay,
}

impl Method {
    fn representation(self) -> Option<Representation> {
        match self {
            Method::Agrivln => Some(Representation::None),
            Method::MdeMatrix => Some(Representation::Matrix),
            Method::MdeMap => Some(Representation::Map),
            Method::MdeHybrid => Some(Representation::Hybrid),
            _ => None,
        }
    }
    fn needs_depth(self) -> bool {
        matches!(
            self,
            Method::MdeMatrix | Method::MdeMap | Method::MdeHybrid | Method::DepthRule
        )
    }
    fn name(self) -> &'static str {
        match self {
            Method::Agrivln => "agrivln",
            Method::MdeMatrix => "mde-matrix",
            Method::MdeMap => "mde-map",
            Method::MdeHybrid => "mde-hybrid",
            Method::Random => "random",
            Method::Fixed => "fixed",
            Method::DepthRule => "depth-rule",
            Method::Replay => "replay",
        }
    }
}

/// Arguments of `agrivln run`.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Examples:
  agrivln run episodes --method random --seed 1 --out runs/random --headless
  agrivln run A2A --method mde-matrix --estimator depth-anything-v2 --vlm ollama://gpu1:11434/qwen2.5vl:32b --out runs/mde-matrix
  agrivln run A2A --method agrivln --vlm openai://127.0.0.1:8000/v1/Qwen/Qwen2.5-VL-32B-Instruct --vlm openai://127.0.0.1:8001/v1/Qwen/Qwen2.5-VL-32B-Instruct --concurrency 4 --out runs/agrivln

The API key (hosted servers) is read from AGRIVLN_API_KEY or OPENAI_API_KEY and only ever sent
in the Authorization header. Finished episodes are skipped; --resume continues partial ones.
Whether an episode is finished is read from its files: one whose predict.json, log.json or
token.json is missing, empty or out of step is run again from its last good step (--resume).
RUN/run.json records the method, models, prompts and depth; a folder whose run.json differs
is refused. Each running episode holds RUN/EPISODE/.agrivln.lock, so several processes (or
--shard jobs on machines sharing RUN) can write one run folder without running an episode twice.
Every write checks the lock is still this process's: one suspended past --stale-after, whose
episode another process took over, writes nothing more of it. Ctrl-C, SIGTERM (scancel, time
limits, preemption) and SIGHUP abandon the step in flight, release the locks and mark the
episodes stopped; --resume continues them.
Exit status: 0 when every episode ended; 1 when some failed or the dataset holds errors
`agrivln check` reports (the episodes are still run; every error is listed, and the last line
says so); 3 when nothing failed but episodes were left to other processes holding their locks
(listed at the end, and left out of the table; --wait-for-locks waits for them instead); 2 for a value out of range; 130 after Ctrl-C,
143 after SIGTERM, 129 after SIGHUP.")]
pub struct RunArgs {
    /// The dataset: a folder of {place}_{id} episodes, or one episode folder.
    pub dataset: PathBuf,
    /// The method (default: depth-rule when depth is available; see the error otherwise).
    #[arg(long, value_enum)]
    pub method: Option<Method>,
    /// Where depth comes from: ground-truth (synthetic episodes; the default for them),
    /// cache (npz from `agrivln depth run`, with --depth-dir), or an ONNX preset with
    /// --model (depth-anything-v2, depth-pro, pixel-perfect-depth, custom, …): estimated
    /// ahead for the chosen episodes and cached, then read like cache.
    #[arg(long, value_name = "NAME")]
    pub estimator: Option<String>,
    /// The npz folder for --estimator cache (or ground truth written by `synth --depth`).
    /// With an ONNX model, where its depth is estimated ahead (default: a folder named
    /// after the model in the agrivln cache, ~/.cache/agrivln or $AGRIVLN_CACHE).
    #[arg(long, visible_alias = "depth", value_name = "DIR")]
    pub depth_dir: Option<PathBuf>,
    /// --estimator cache: what the npz values are, metres or relative, for a folder without a
    /// meta.json (the reference layout has none); a meta.json that says otherwise wins.
    #[arg(long, value_name = "UNITS", value_parser = crate::cli::depth::parse_units)]
    pub units: Option<agrivln_depth::Units>,
    /// The ONNX model for --estimator PRESET (see `agrivln depth run --help`).
    #[arg(long, value_name = "PATH")]
    pub model: Option<PathBuf>,
    /// The ONNX backend of --estimator PRESET.
    #[command(flatten)]
    pub onnx: crate::cli::args::OnnxBackendArgs,
    /// ONNX Runtime execution provider (repeatable): cuda or tensorrt; an error if missing.
    #[arg(long = "ep", value_name = "PROVIDER")]
    pub providers: Vec<agrivln_depth::onnx::Provider>,
    /// --estimator custom: the preset as a TOML file.
    #[arg(long, value_name = "FILE")]
    pub preset_file: Option<PathBuf>,
    /// The run folder to write.
    #[arg(long, value_name = "RUN")]
    pub out: PathBuf,
    /// No viewer: progress on stderr, the eval table at the end. Without it (in a
    /// terminal) the run is shown live in the viewer: R runs the open episode, p pauses,
    /// x stops.
    #[arg(long)]
    pub headless: bool,
    /// A VLM endpoint (repeat to spread episodes over several servers).
    #[arg(long = "vlm", value_name = "URL")]
    pub vlm: Vec<String>,
    /// The protocol for http(s):// addresses.
    #[arg(long, value_enum)]
    pub api: Option<Api>,
    /// The LLM for subtask lists (default: the first VLM endpoint).
    #[arg(long, value_name = "URL")]
    pub llm: Option<String>,
    /// Reuse the subtask lists (STL.json) of an earlier run instead of asking the LLM.
    #[arg(long, value_name = "RUN")]
    pub stl_from: Option<PathBuf>,
    /// The run whose predictions --method replay repeats.
    #[arg(long, value_name = "RUN")]
    pub replay: Option<PathBuf>,
    /// Episodes in flight per endpoint (1 to 256).
    #[arg(long, default_value_t = 1, value_name = "N", value_parser = numbers::concurrency)]
    pub concurrency: usize,
    /// Run only part K of N of the dataset (K from 1), e.g. 2/4.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<Shard>,
    /// Only episodes whose {place}_{id} matches (repeatable), e.g. 'farm_*'.
    #[arg(long = "episodes", value_name = "GLOB")]
    pub episodes: Vec<String>,
    /// Continue partial episode folders from their last step (the last step that
    /// predict.json, log.json and token.json agree on).
    #[arg(long)]
    pub resume: bool,
    /// Continue a run folder that holds episodes but no run.json (made by the reference
    /// tools or an earlier agrivln): this run's settings are recorded as its run.json.
    #[arg(long)]
    pub adopt: bool,
    /// Take over every episode lock, even one that looks alive (a job on another host
    /// that died without removing its locks). Never while that job may still run.
    #[arg(long, conflicts_with = "wait_for_locks")]
    pub steal_locks: bool,
    /// Wait for episodes whose lock another process holds, trying each again (every tenth
    /// of --stale-after, 1 to 30 s) until its holder releases the lock (the episode is then
    /// found finished, or continued) or it goes stale and is taken over, instead of leaving
    /// them to that process (exit status 3). For a resubmitted or requeued task whose
    /// earlier self died on another node without removing its locks.
    #[arg(long)]
    pub wait_for_locks: bool,
    /// How long another process's episode lock may go unrefreshed before this run takes it
    /// over (its holder was killed, or suspended: a suspended holder that wakes up finds
    /// it lost the lock and writes nothing more). At least 3 heartbeats (--lock-heartbeat);
    /// a holder with a slower heartbeat is always given 3 of its own. E.g. 90s, 10m, 1h.
    #[arg(long, value_name = "DURATION", default_value = "10m", value_parser = numbers::duration)]
    pub stale_after: Duration,
    /// How often this run refreshes the locks of the episodes it runs (the heartbeat that
    /// tells other processes it is alive), at least 1 s.
    #[arg(long, value_name = "DURATION", default_value = "60s", value_parser = numbers::duration)]
    pub lock_heartbeat: Duration,
    /// End an episode once its A2A verdict is fixed (same SR/NE/ISR, fewer calls).
    #[arg(long)]
    pub early_exit: bool,
    /// Seed for --method random.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// A folder of prompt templates replacing the built-in ones file by file.
    #[arg(long, value_name = "DIR")]
    pub prompts: Option<PathBuf>,
    /// Depth matrix size: 16x9, 32x18 or 64x36 (the live viewer shows the same).
    #[arg(long, value_name = "COLSxROWS", default_value = "16x9", value_parser = crate::cli::view::parse_run_matrix)]
    pub matrix: agrivln_depth::MatrixSize,
    /// Shrink frames so their longer side is at most N pixels before sending (32 to 16384).
    #[arg(long, value_name = "N", value_parser = numbers::image_side)]
    pub max_image_side: Option<u32>,
    /// Sampling temperature of the VLM, 0 to 2, or `none`: no sampling options at all, so
    /// the server uses its own, as the reference code sends its VLM requests (the paper
    /// states 1e-4, the default here). `--temperature` is the same flag.
    #[arg(long = "vlm-temperature", visible_alias = "temperature", default_value = "1e-4", value_name = "T|none", value_parser = numbers::vlm_temperature)]
    pub temperature: numbers::Sampling,
    /// Sampling temperature of the subtask-list LLM (0 to 2). Without it the LLM request
    /// carries no sampling options and the server uses its own, as the reference does.
    #[arg(long, value_name = "T", value_parser = numbers::temperature)]
    pub llm_temperature: Option<f64>,
    /// Ollama context length (options.num_ctx), 1 to 16777216.
    #[arg(long, value_name = "TOKENS", value_parser = numbers::context_tokens)]
    pub num_ctx: Option<u32>,
    /// Ollama keep_alive, e.g. 30m.
    #[arg(long, value_name = "DURATION")]
    pub keep_alive: Option<String>,
    /// Seconds to connect (greater than 0, at most 604800); also bounds the check of each
    /// endpoint before the first episode.
    #[arg(long, default_value_t = 10.0, value_name = "S", value_parser = numbers::seconds)]
    pub timeout_connect: f64,
    /// Seconds to the first byte of a reply (greater than 0, at most 604800).
    #[arg(long, default_value_t = 300.0, value_name = "S", value_parser = numbers::seconds)]
    pub timeout_first_token: f64,
    /// Seconds for a whole reply, retries and their waits included (greater than 0, at most
    /// 604800).
    #[arg(long, default_value_t = 900.0, value_name = "S", value_parser = numbers::seconds)]
    pub timeout_reply: f64,
    /// Retries on connect errors, 429 and 5xx (before the first byte only), 0 to 100.
    #[arg(long, default_value_t = 4, value_name = "N", value_parser = numbers::retries)]
    pub retries: u32,
    /// No progress output.
    #[arg(long, short)]
    pub quiet: bool,
    /// The live viewer's look (without --headless).
    #[command(flatten)]
    pub display: crate::cli::view::DisplayArgs,
}

/// Runs the command.
pub fn run(a: RunArgs) -> anyhow::Result<ExitCode> {
    // A pair of flags out of range is refused as one out of range is (exit status 2),
    // before any work.
    if let Err(e) = agrivln_core::run::lock::LockTiming::new(a.lock_heartbeat, a.stale_after) {
        agrivln_core::say!("error: {e}");
        return Ok(ExitCode::from(2));
    }
    let watch = crate::cli::signals::Watch::start()?;
    let plan = match RunPlan::resolve_watched(&a, Some(&watch)) {
        Ok(p) => p,
        Err(e) => {
            // A signal during the work done ahead (the ONNX estimate) ends the command
            // with that signal's status, not as an error.
            if let Some(s) = e.downcast_ref::<Stopped>() {
                agrivln_core::say!("{}", s.why);
                return Ok(ExitCode::from(s.code));
            }
            return Err(e);
        }
    };
    // Temporary files a killed run left in the folder this one resumes (docs/limits.md, "Temporary files").
    let swept = agrivln_core::fsio::sweep_stale_temps_below(&plan.out);
    if !swept.is_empty() && !plan.quiet {
        agrivln_core::say!(
            "{}: removed {} left by interrupted agrivln processes",
            plan.out.display(),
            swept.describe()
        );
    }
    if !plan.headless {
        use std::io::IsTerminal;
        if std::io::stdout().is_terminal() && std::io::stdin().is_terminal() {
            return live(&plan, &watch);
        }
        if !plan.quiet {
            agrivln_core::say!("note: not a terminal, so running headless (--headless says so)");
        }
    }
    headless(&plan, &watch)
}

fn headless(plan: &RunPlan, watch: &crate::cli::signals::Watch) -> anyhow::Result<ExitCode> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .context("cannot start the async runtime")?;
    let shared: Vec<Arc<Episode>> = plan.episodes.iter().cloned().map(Arc::new).collect();
    let cfg = plan.batch.clone();
    // The exit status of the signal that stopped the run (0: none did).
    let stopped_by = Arc::new(std::sync::atomic::AtomicU8::new(0));
    let summary = rt.block_on(async {
        let (tx, cancel) = Cancel::new();
        let stopped_by = stopped_by.clone();
        watch.on_stop(|what, _| {
            agrivln_core::say!(
                "\n{what}: stopping: the step in flight is abandoned, the locks are released (a second signal quits at once)"
            )
        });
        // A signal that came before (while the plan was made) stops the batch at once.
        let signal = watch.stopped();
        tokio::spawn(async move {
            let code = signal.await;
            stopped_by.store(code, std::sync::atomic::Ordering::SeqCst);
            let _ = tx.send(true);
        });
        run_batch(shared, cfg, cancel, None).await
    })?;
    rt.shutdown_timeout(Duration::from_secs(1));
    for (_, why) in &summary.repaired {
        agrivln_core::say!("note: {why}");
    }
    for (id, why) in &summary.failed {
        agrivln_core::say!("error: {id}: {why}");
    }
    if let Some(f) = &summary.fatal {
        bail!("stopped: {f}");
    }
    let t = &summary.totals;
    agrivln_core::say!(
        "{} episode{} run{}, {} skipped (already finished){}, {} failed; {} steps, tokens {}/{}, {} retries{} in {:.1} s",
        summary.finished,
        if summary.finished == 1 { "" } else { "s" },
        if summary.repaired.is_empty() {
            String::new()
        } else {
            format!(" ({} from their last good step)", summary.repaired.len())
        },
        summary.skipped,
        match summary.busy.len() + summary.lost.len() {
            0 => String::new(),
            n => format!(", {n} left to other processes"),
        },
        summary.failed.len(),
        t.steps,
        t.prompt_tokens,
        t.completion_tokens,
        t.retries,
        if plan.early_exit {
            format!(", early exit saved up to {} model calls", t.calls_saved)
        } else {
            String::new()
        },
        summary.elapsed.as_secs_f64()
    );
    if summary.interrupted {
        say_unfinished(&summary);
        agrivln_core::say!("interrupted: run again with --resume to continue");
        let code = stopped_by.load(std::sync::atomic::Ordering::SeqCst);
        return Ok(ExitCode::from(if code == 0 { 130 } else { code }));
    }
    if !plan.quiet {
        let left_out: Vec<_> = summary
            .failed
            .iter()
            .chain(&summary.busy)
            .chain(&summary.lost)
            .map(|(id, _)| *id)
            .collect();
        print_table(plan, &left_out);
    }
    let unfinished = say_unfinished(&summary);
    if !summary.failed.is_empty() {
        let n = summary.failed.len();
        // --resume finishes an episode that stopped part-way, not one whose folder holds
        // something in the way: that needs moving first, as its line says.
        let resumable = n - summary.blocked.len();
        let hint = match (resumable, n) {
            (0, _) => String::new(),
            (1, 1) => " (run again with --resume to finish it)".to_string(),
            (r, n) if r == n => " (run again with --resume to finish them)".to_string(),
            (r, _) => format!(
                " (run again with --resume to finish the {r} that stopped part-way; the others need what is named below moved first)"
            ),
        };
        agrivln_core::say!(
            "{n} episode{} failed and {} left out of the table{hint}:",
            if n == 1 { "" } else { "s" },
            if n == 1 { "is" } else { "are" },
        );
        for (count, why) in summary.failure_causes() {
            agrivln_core::say!("  {count} × {why}");
        }
    }
    let dataset_bad = say_dataset_errors(plan);
    Ok(if !summary.failed.is_empty() || dataset_bad {
        ExitCode::from(1)
    } else if unfinished {
        ExitCode::from(EXIT_UNFINISHED)
    } else {
        ExitCode::SUCCESS
    })
}

/// A signal stopped the work done before the episodes (the depth estimated ahead).
#[derive(Debug)]
pub(crate) struct Stopped {
    /// The signal's exit status.
    pub(crate) code: u8,
    /// What was stopped and how to go on.
    pub(crate) why: String,
}

impl std::fmt::Display for Stopped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.why)
    }
}

impl std::error::Error for Stopped {}

/// The exit status of a run that failed nothing but left episodes to other processes
/// (their locks were held by live processes, or were taken over while this one was
/// suspended): the work is not done, though nothing went wrong here.
pub const EXIT_UNFINISHED: u8 = 3;

/// Lists the episodes this process left to others, a line each; true when there were any.
fn say_unfinished(summary: &agrivln_agent::batch::BatchSummary) -> bool {
    let n = summary.busy.len() + summary.lost.len();
    if n == 0 {
        return false;
    }
    agrivln_core::say!(
        "{n} episode{} not finished by this process (left to other processes, and out of the table); running the command again once they are done finds them finished:",
        if n == 1 { " is" } else { "s are" }
    );
    let mut all: Vec<&(agrivln_core::episode::EpisodeId, String)> =
        summary.busy.iter().chain(&summary.lost).collect();
    all.sort();
    for (_, why) in all {
        agrivln_core::say!("  {why}");
    }
    true
}

/// The closing line for errors found in the dataset (printed as it was read), as `eval`
/// ends; true when there were any. An `error:` line never ends in exit status 0.
fn say_dataset_errors(plan: &RunPlan) -> bool {
    let n = plan.dataset_errors;
    if n > 0 {
        agrivln_core::say!(
            "error: {}: {n} error{} in the dataset (listed above); its episodes were run all the same, but fix the files (`agrivln check {}` lists every problem)",
            plan.dataset.display(),
            if n == 1 { "" } else { "s" },
            plan.dataset.display()
        );
    }
    n > 0
}

/// The eval table of the episodes that ended: a failed episode stopped because of its
/// server, not its navigation, and one still running elsewhere (or stopped) has not been
/// decided yet; scoring their partial predictions would count them as deviations.
/// Returns how many were left out.
fn print_table(plan: &RunPlan, left_out: &[agrivln_core::episode::EpisodeId]) -> usize {
    let episodes = &plan.episodes;
    let run = RunDir::new(&plan.out);
    // Failed or left to another process in this batch (including those refused before
    // running, such as a finished episode whose files are gone), or marked on disk as not
    // ended by an earlier one.
    let scored: Vec<Episode> = episodes
        .iter()
        .filter(|e| {
            !left_out.contains(&e.id)
                && agrivln_core::run::RunStatus::load(&run.episode_dir(e.id))
                    .ok()
                    .flatten()
                    .is_none_or(|s| s.is_done())
        })
        .cloned()
        .collect();
    let ev = evaluate_run(&scored, &run, &EvalOptions::default());
    let ctx = ReportContext {
        dataset: plan.dataset.display().to_string(),
        protocol: Default::default(),
        uncertainty: None,
        manifests: Vec::new(),
        written: Vec::new(),
        width: Some(agrivln_eval::report::TABLE_WIDTH),
    };
    agrivln_core::out!("{}", render(Format::Table, &[ev], &ctx));
    episodes.len() - scored.len()
}

/// Without `--headless`: the run in the viewer. One episode opens at once and is followed
/// step by step; several start as a batch shown in the browser (R reruns the selected one,
/// p pauses, x stops). The eval table follows when the viewer is closed.
fn live(plan: &RunPlan, watch: &crate::cli::signals::Watch) -> anyhow::Result<ExitCode> {
    use crate::cli::view::{build_with_status, interactive};
    use agrivln_tui::live::LiveRunner;
    // A signal while the plan was made: the job is being ended before the viewer opens.
    if let Some(code) = watch.stopped_by() {
        agrivln_core::say!("interrupted before the viewer opened: run again to start");
        return Ok(ExitCode::from(code));
    }
    let view = plan.view()?;
    let shared: Vec<Arc<Episode>> = plan.episodes.iter().cloned().map(Arc::new).collect();
    let code = interactive(
        "agrivln run",
        plan.protocol(),
        watch,
        |protocol, status, images, events| {
            let mut app = build_with_status(&view, protocol, status, images)?;
            // The overlays follow the run: each step written is analysed again.
            app.start_claims(events.clone());
            let mut runner = LiveRunner::new(plan.batch.clone(), events)?;
            runner
                .start(shared.clone())
                .map_err(|e| anyhow::anyhow!(e))?;
            app.attach_runner(runner);
            if let [one] = shared.as_slice()
                && let Some(i) = app.episodes().loaded.iter().position(|e| e.id == one.id)
            {
                app.open(i);
                app.follow_live();
            }
            Ok(app)
        },
    )?;
    // Stopped by a signal: the job is being ended, and the table would be of a part.
    if code != ExitCode::SUCCESS && code != ExitCode::from(1) {
        return Ok(code);
    }
    if !plan.quiet {
        let failed = print_table(plan, &[]);
        if failed > 0 {
            agrivln_core::say!(
                "{failed} episode{} that did not end (failed, stopped, or run by another process) {} left out of the table (their run_status.json says why; --resume finishes them)",
                if failed == 1 { "" } else { "s" },
                if failed == 1 { "is" } else { "are" }
            );
        }
    }
    if say_dataset_errors(plan) && code == ExitCode::SUCCESS {
        return Ok(ExitCode::from(1));
    }
    Ok(code)
}
