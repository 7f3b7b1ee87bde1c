//! `agrivln run`: run a method over a dataset and write a run folder.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Duration;

use anyhow::{Context, bail};

use crate::cli::numbers;
use agrivln_agent::batch::{BatchConfig, Lane, Shard, StlSource, run_batch, shard};
use agrivln_agent::inputs::{DepthInputs, NoDepth};
use agrivln_agent::policy::{Fixed, Random, Replay, Vlm};
use agrivln_agent::prompt::{Representation, TemplateUse, Templates};
use agrivln_agent::vlm::{Api, ChatClient, ChatOptions, Endpoint, RetryPolicy, Timeouts};
use agrivln_agent::{Cancel, LoopOptions, Policy};
use agrivln_core::episode::{Dataset, Episode, EpisodeDir};
use agrivln_core::run::manifest::{ModelRef, public_endpoint};
use agrivln_core::run::{RunDir, RunManifest};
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
Exit status: 0 when every episode ended, 1 when some failed, 130 after Ctrl-C.")]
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
    #[arg(long, value_name = "DIR")]
    pub depth_dir: Option<PathBuf>,
    /// --estimator cache: what the npz values are, metres or relative, for a folder without a
    /// meta.json (the reference layout has none); a meta.json that says otherwise wins.
    #[arg(long, value_name = "UNITS", value_parser = crate::cli::depth::parse_units)]
    pub units: Option<agrivln_depth::Units>,
    /// The ONNX model for --estimator PRESET (see `agrivln depth run --help`).
    #[arg(long, value_name = "PATH")]
    pub model: Option<PathBuf>,
    /// ONNX backend: tract (built in) or onnxruntime (needs --ort-lib or ORT_DYLIB_PATH).
    #[arg(long, default_value = "tract")]
    pub backend: agrivln_depth::onnx::Backend,
    /// Path of libonnxruntime.so (or its folder) for --backend onnxruntime.
    #[arg(long, value_name = "PATH")]
    pub ort_lib: Option<PathBuf>,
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
    #[arg(long)]
    pub steal_locks: bool,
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
    /// Sampling temperature (0 to 2).
    #[arg(long, default_value_t = 1e-4, value_name = "T", value_parser = numbers::temperature)]
    pub temperature: f64,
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

fn secs(s: f64, flag: &str) -> anyhow::Result<Duration> {
    if !(s.is_finite() && s > 0.0) {
        bail!("--{flag} {s} must be a positive number of seconds");
    }
    Ok(Duration::from_secs_f64(s))
}

/// The depth source for `--estimator`: the one place the MDE module is wired in. A name is
/// `ground-truth` (synthetic episodes' exact depth), `cache` (npz files in the reference
/// layout) or an ONNX preset; `Ok(None)` means no depth is available in this build.
fn depth_inputs(
    dataset: &std::path::Path,
    estimator: Option<&str>,
    depth_dir: Option<&std::path::Path>,
    units: Option<agrivln_depth::Units>,
) -> anyhow::Result<Option<Arc<dyn DepthInputs>>> {
    use agrivln_agent::mde::EstimatorInputs;
    use agrivln_depth::{Estimator, NpzEstimator, Units, ground_truth_source};
    use agrivln_synth::SyntheticEstimator;
    let synthetic = || -> Arc<dyn DepthInputs> {
        Arc::new(EstimatorInputs::new(
            SyntheticEstimator::new().preparer(),
            Units::Metres,
        ))
    };
    let Some(name) = estimator else {
        // Synthetic episodes carry exact depth: the offline default needs no flag for them.
        let is_synthetic = agrivln_core::episode::Dataset::discover(dataset)
            .ok()
            .and_then(|(d, _)| d.episodes.first().cloned())
            .is_some_and(|e| agrivln_synth::ground_truth::read_spec(&e.dir).is_ok());
        return Ok(is_synthetic.then(synthetic));
    };
    match (name, depth_dir) {
        ("ground-truth", None) => Ok(Some(synthetic())),
        ("ground-truth", Some(dir)) => {
            let est = ground_truth_source(dir)?;
            Ok(Some(Arc::new(EstimatorInputs::new(
                est.preparer(),
                Units::Metres,
            ))))
        }
        ("cache", Some(dir)) => {
            let est = NpzEstimator::cache(dir, None, units)?;
            let units = est.info().units;
            Ok(Some(Arc::new(EstimatorInputs::new(est.preparer(), units))))
        }
        ("cache", None) => bail!("--estimator cache reads npz files: pass --depth-dir DIR"),
        (other, _)
            if other != "custom" && !agrivln_depth::preset::PRESET_NAMES.contains(&other) =>
        {
            bail!(
                "unknown estimator {other:?}: expected ground-truth, cache, custom or one of {}",
                agrivln_depth::preset::PRESET_NAMES.join(", ")
            )
        }
        (other, _) => bail!(
            "--estimator {other} runs an ONNX model: pass --model PATH/TO/model.onnx (or --estimator cache --depth-dir DIR for depth estimated before)"
        ),
    }
}

/// `--estimator PRESET --model PATH`: the depth of the chosen episodes is estimated ahead
/// (frames already in the folder are skipped, so this resumes) and then read as a cache.
/// Returns the folder.
fn estimate_ahead(a: &RunArgs, name: &str, chosen: &[EpisodeDir]) -> anyhow::Result<PathBuf> {
    let model = a.model.clone().context("no --model")?;
    let dir = match &a.depth_dir {
        Some(d) => d.clone(),
        None => {
            // Named after the model file and its size, so another model never reuses it.
            use std::hash::{Hash, Hasher};
            let len = std::fs::metadata(&model)
                .map_err(|e| anyhow::anyhow!("{}: cannot read the model ({e})", model.display()))?
                .len();
            let stem = model
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            // What changes the output: the model (by size), a custom preset, the backend.
            let mut h = std::hash::DefaultHasher::new();
            len.hash(&mut h);
            format!("{:?}", a.backend).hash(&mut h);
            if let Some(p) = &a.preset_file {
                std::fs::read(p).unwrap_or_default().hash(&mut h);
            }
            agrivln_synth::cache_root()
                .join("depth")
                .join(format!("{name}-{stem}-{:016x}", h.finish()))
        }
    };
    let mut est = crate::cli::depth::onnx_estimator(
        name,
        model,
        a.backend,
        a.ort_lib.clone(),
        a.providers.clone(),
        a.preset_file.clone(),
    )?;
    let subset = Dataset {
        root: a.dataset.clone(),
        episodes: chosen.to_vec(),
    };
    if !a.quiet {
        agrivln_core::say!("estimating depth ahead with {name} into {}", dir.display());
    }
    agrivln_depth::run::run_depth(
        &subset,
        est.as_mut(),
        &agrivln_depth::run::RunOptions {
            out: dir.clone(),
            maps: false,
            colormap: Default::default(),
            progress: !a.quiet,
        },
    )?;
    Ok(dir)
}

/// What a run command resolves to: the batch and its episodes.
pub struct Plan {
    /// The batch configuration (policies, subtask lists, run folder).
    pub cfg: BatchConfig,
    /// The chosen episodes, loaded.
    pub episodes: Vec<Episode>,
    /// The npz folder the steps read depth from, if any (the viewer shows the same).
    pub depth_dir: Option<PathBuf>,
}

/// Runs the command.
pub fn run(a: RunArgs) -> anyhow::Result<ExitCode> {
    let Plan {
        cfg,
        episodes,
        depth_dir,
    } = plan(&a)?;
    // Temporary files a killed run left in the folder this one resumes (docs/limits.md, "Temporary files").
    let swept = agrivln_core::fsio::sweep_stale_temps_below(&a.out);
    if !swept.is_empty() && !a.quiet {
        agrivln_core::say!(
            "{}: removed {} left by interrupted agrivln processes",
            a.out.display(),
            swept.describe()
        );
    }
    if !a.headless {
        use std::io::IsTerminal;
        if std::io::stdout().is_terminal() && std::io::stdin().is_terminal() {
            return live(&a, cfg, episodes, depth_dir);
        }
        if !a.quiet {
            agrivln_core::say!("note: not a terminal, so running headless (--headless says so)");
        }
    }
    headless(&a, cfg, episodes)
}

/// Checks the arguments and builds the batch (no network). With an ONNX estimator the
/// chosen episodes' depth is then estimated ahead into its cache folder, after every other
/// check.
pub fn plan(a: &RunArgs) -> anyhow::Result<Plan> {
    let onnx = a
        .estimator
        .as_deref()
        .filter(|e| !matches!(*e, "ground-truth" | "cache") && a.model.is_some());
    if a.units.is_some() && a.estimator.as_deref() != Some("cache") {
        bail!(
            "--units labels an npz folder that has no meta.json: it goes with --estimator cache --depth-dir DIR (ground truth is metres; an ONNX preset knows its units)"
        );
    }
    let mut depth = match onnx {
        // Estimated once the episodes are chosen, below.
        Some(_) => None,
        None => depth_inputs(
            &a.dataset,
            a.estimator.as_deref(),
            a.depth_dir.as_deref(),
            a.units,
        )?,
    };
    let method = match a.method {
        Some(m) => m,
        None if depth.is_some() || onnx.is_some() => Method::DepthRule,
        None => bail!(
            "no --method given and no depth available for the offline default depth-rule: pass --method random --seed 1 or --method fixed (no server needed), or --method agrivln --vlm URL"
        ),
    };
    if method.needs_depth() && depth.is_none() && onnx.is_none() {
        bail!(
            "--method {} needs depth: pass --estimator ground-truth (synthetic episodes), cache or an ONNX preset",
            method.name()
        );
    }
    if a.concurrency == 0 {
        bail!("--concurrency must be at least 1");
    }
    let (cols, rows) = (a.matrix.cols, a.matrix.rows);
    let (dataset, notes) = Dataset::discover(&a.dataset)?;
    for n in notes {
        agrivln_core::say!("{n}");
    }
    out_outside_dataset(&a.out, &a.dataset)?;
    let globs = shard::globs(&a.episodes)?;
    let chosen = shard::select(&dataset.episodes, globs.as_ref(), a.shard);
    if chosen.is_empty() {
        bail!(
            "no episode of {} matches --episodes/--shard; check the patterns",
            a.dataset.display()
        );
    }
    let mut episodes = Vec::with_capacity(chosen.len());
    for d in &chosen {
        let (ep, problems) = Episode::load(d.id, &d.dir).map_err(|e| {
            anyhow::anyhow!(
                "{e}; `agrivln check {}` lists every problem",
                a.dataset.display()
            )
        })?;
        for p in &problems {
            agrivln_core::say!("{p}");
        }
        episodes.push(ep);
    }
    let templates = Arc::new(Templates::load(a.prompts.as_deref())?);
    let stl_by_llm = a.stl_from.is_none() && (a.llm.is_some() || method.representation().is_some());
    let usage = TemplateUse {
        steps: method.representation(),
        stl: stl_by_llm,
    };
    templates.validate(usage)?;
    let key = Endpoint::key_from_env();
    let options = ChatOptions {
        temperature: Some(a.temperature),
        num_ctx: a.num_ctx,
        keep_alive: a.keep_alive.clone(),
        max_tokens: None,
    };
    let timeouts = Timeouts {
        connect: secs(a.timeout_connect, "timeout-connect")?,
        first_token: secs(a.timeout_first_token, "timeout-first-token")?,
        reply: secs(a.timeout_reply, "timeout-reply")?,
    };
    let retry = RetryPolicy {
        max_retries: a.retries,
        ..RetryPolicy::default()
    };
    if method.representation().is_some() && a.vlm.is_empty() {
        bail!(
            "--method {} needs a model server: pass --vlm ollama://HOST:PORT/MODEL or --vlm openai://HOST:PORT/v1/MODEL",
            method.name()
        );
    }
    if method == Method::Replay && a.replay.is_none() {
        bail!("--method replay needs --replay RUN, the run whose predictions to repeat");
    }
    // Last, once every argument is known to be usable: estimating may take long.
    let mut depth_dir = a.depth_dir.clone();
    if let Some(name) = onnx {
        let dir = estimate_ahead(a, name, &chosen)?;
        depth = depth_inputs(&a.dataset, Some("cache"), Some(&dir), None)?;
        depth_dir = Some(dir);
    }
    let depth: Arc<dyn DepthInputs> = depth.unwrap_or_else(|| Arc::new(NoDepth));
    let client_with = |url: &str, options: ChatOptions| -> anyhow::Result<ChatClient> {
        ChatClient::new(
            Endpoint::parse(url, a.api, key.clone())?,
            options,
            timeouts,
            retry,
        )
    };
    let client = |url: &str| client_with(url, options.clone());
    let llm_client = |url: &str| {
        client_with(
            url,
            ChatOptions {
                temperature: a.llm_temperature,
                ..options.clone()
            },
        )
    };
    let lanes: Vec<Lane> = match method.representation() {
        Some(rep) => a
            .vlm
            .iter()
            .map(|u| {
                let policy: Arc<dyn Policy> = Arc::new(Vlm {
                    client: client(u)?,
                    templates: templates.clone(),
                    representation: rep,
                    depth: depth.clone(),
                    size: (cols, rows),
                    max_image_side: a.max_image_side,
                });
                Ok(Lane {
                    policy,
                    concurrency: a.concurrency,
                })
            })
            .collect::<anyhow::Result<_>>()?,
        None => {
            let policy: Arc<dyn Policy> = match method {
                Method::Random => Arc::new(Random { seed: a.seed }),
                Method::Fixed => Arc::new(Fixed),
                Method::DepthRule => Arc::new(agrivln_agent::policy::DepthRule {
                    depth: depth.clone(),
                    size: (cols, rows),
                }),
                Method::Replay => {
                    let run = a.replay.clone().context(
                        "--method replay needs --replay RUN, the run whose predictions to repeat",
                    )?;
                    RunDir::open(&run)?;
                    Arc::new(Replay { run })
                }
                _ => unreachable!("model methods have a representation"),
            };
            vec![Lane {
                policy,
                concurrency: a.concurrency,
            }]
        }
    };
    let stl = match (&a.stl_from, &a.llm, method.representation()) {
        (Some(run), _, _) => {
            RunDir::open(run)?;
            StlSource::From(run.clone())
        }
        // Replayed state sentences refer to the replayed run's subtasks.
        (None, None, None) if method == Method::Replay => {
            StlSource::From(a.replay.clone().unwrap_or_default())
        }
        (None, Some(u), _) => StlSource::Llm(Arc::new(llm_client(u)?), templates.clone()),
        (None, None, Some(_)) => {
            StlSource::Llm(Arc::new(llm_client(&a.vlm[0])?), templates.clone())
        }
        (None, None, None) => StlSource::Empty,
    };
    let manifest = manifest(a, method, &templates, usage, depth_dir.as_deref())?;
    let cfg = BatchConfig {
        manifest: Some(manifest),
        adopt: a.adopt,
        steal_locks: a.steal_locks,
        out: a.out.clone(),
        method: method.name().to_string(),
        loop_opts: LoopOptions {
            early_exit: a.early_exit,
            resume: a.resume,
            ..LoopOptions::default()
        },
        stl,
        lanes,
        quiet: a.quiet,
    };
    Ok(Plan {
        cfg,
        episodes,
        depth_dir,
    })
}

/// What run.json records for this run (crates/core/src/run/manifest.rs).
fn manifest(
    a: &RunArgs,
    method: Method,
    templates: &Templates,
    usage: TemplateUse,
    depth_dir: Option<&std::path::Path>,
) -> anyhow::Result<RunManifest> {
    let model = |url: &str| -> anyhow::Result<ModelRef> {
        let e = Endpoint::parse(url, a.api, None)?;
        Ok(ModelRef {
            api: match e.api {
                Api::Ollama => "ollama",
                Api::Openai => "openai",
            }
            .to_string(),
            model: e.model,
            endpoint: public_endpoint(&e.base),
        })
    };
    let mut m = RunManifest::new(method.name());
    let rep = method.representation();
    m.representation = rep.map(|r| r.as_str().to_string());
    if rep.is_some() {
        m.models = a
            .vlm
            .iter()
            .map(|u| model(u))
            .collect::<anyhow::Result<_>>()?;
        m.max_image_side = a.max_image_side;
    }
    // The LLM is --llm, else the first --vlm (a method with steps has one).
    if let Some(url) = a.llm.as_deref().or(a.vlm.first().map(String::as_str))
        && usage.stl
    {
        m.llm = Some(model(url)?);
    }
    if rep.is_some() {
        m.temperature = Some(a.temperature);
    }
    if usage.stl {
        m.llm_temperature = a.llm_temperature;
    }
    m.stl_from = a.stl_from.as_ref().map(|p| p.display().to_string());
    m.replay = a
        .replay
        .as_ref()
        .filter(|_| method == Method::Replay)
        .map(|p| p.display().to_string());
    m.prompts = templates
        .hashes(usage)
        .into_iter()
        .map(|(n, h)| (n.to_string(), h))
        .chain(templates.literal_hashes())
        .collect();
    if method.needs_depth() {
        m.estimator = Some(a.estimator.clone().unwrap_or_else(|| "ground-truth".into()));
        m.depth_source = a
            .model
            .as_ref()
            .filter(|_| {
                a.estimator
                    .as_deref()
                    .is_some_and(|e| !matches!(e, "ground-truth" | "cache"))
            })
            .map(|p| p.display().to_string())
            .or_else(|| depth_dir.map(|d| d.display().to_string()));
        m.matrix = Some(a.matrix.to_string());
    }
    if method == Method::Random {
        m.seed = Some(a.seed);
    }
    Ok(m)
}

/// Refuses an `--out` that is the dataset or inside it (the run would be read as
/// episodes, and its files mixed with the data). Compared as canonical paths; the out
/// folder may not exist yet, so its nearest existing ancestor is canonicalised and the
/// rest appended.
fn out_outside_dataset(out: &std::path::Path, dataset: &std::path::Path) -> anyhow::Result<()> {
    use std::path::Component;
    let Ok(data) = dataset.canonicalize() else {
        return Ok(());
    };
    let abs = if out.is_absolute() {
        out.to_path_buf()
    } else {
        std::env::current_dir()
            .context("cannot read the current folder")?
            .join(out)
    };
    let mut base = abs.as_path();
    let mut rest = Vec::new();
    let existing = loop {
        if let Ok(c) = base.canonicalize() {
            break c;
        }
        match (base.parent(), base.file_name()) {
            (Some(p), Some(name)) => {
                rest.push(Component::Normal(name));
                base = p;
            }
            (Some(p), None) => {
                rest.push(Component::ParentDir);
                base = p;
            }
            _ => return Ok(()),
        }
    };
    let mut full = existing;
    for c in rest.into_iter().rev() {
        match c {
            Component::ParentDir => {
                full.pop();
            }
            other => full.push(other),
        }
    }
    if full.starts_with(&data) {
        bail!(
            "--out {} is inside the dataset {}{}: a run folder must lie outside it, e.g. --out runs/NAME next to the dataset",
            out.display(),
            dataset.display(),
            if full == data {
                " (it is the dataset itself)"
            } else {
                ""
            }
        );
    }
    Ok(())
}

fn headless(a: &RunArgs, cfg: BatchConfig, episodes: Vec<Episode>) -> anyhow::Result<ExitCode> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .context("cannot start the async runtime")?;
    let shared: Vec<Arc<Episode>> = episodes.iter().cloned().map(Arc::new).collect();
    let summary = rt.block_on(async {
        let (tx, cancel) = Cancel::new();
        tokio::spawn(async move {
            if tokio::signal::ctrl_c().await.is_ok() {
                agrivln_core::say!("\ninterrupted: letting the writes in flight finish (Ctrl-C again quits at once)");
                let _ = tx.send(true);
                if tokio::signal::ctrl_c().await.is_ok() {
                    std::process::exit(130);
                }
            }
        });
        run_batch(shared, cfg, cancel, None).await
    })?;
    rt.shutdown_timeout(Duration::from_secs(1));
    for (_, why) in &summary.repaired {
        agrivln_core::say!("note: {why}");
    }
    for (_, why) in &summary.busy {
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
        if summary.busy.is_empty() {
            String::new()
        } else {
            format!(", {} left to other processes", summary.busy.len())
        },
        summary.failed.len(),
        t.steps,
        t.prompt_tokens,
        t.completion_tokens,
        t.retries,
        if a.early_exit {
            format!(", early exit saved up to {} model calls", t.calls_saved)
        } else {
            String::new()
        },
        summary.elapsed.as_secs_f64()
    );
    if summary.interrupted {
        agrivln_core::say!("interrupted: run again with --resume to continue");
        return Ok(ExitCode::from(130));
    }
    if !a.quiet {
        let failed: Vec<_> = summary.failed.iter().map(|(id, _)| *id).collect();
        print_table(a, &episodes, &failed);
    }
    if !summary.failed.is_empty() {
        let n = summary.failed.len();
        agrivln_core::say!(
            "{n} episode{} failed and {} left out of the table (run again with --resume to finish {}):",
            if n == 1 { "" } else { "s" },
            if n == 1 { "is" } else { "are" },
            if n == 1 { "it" } else { "them" },
        );
        for (count, why) in summary.failure_causes() {
            agrivln_core::say!("  {count} × {why}");
        }
    }
    Ok(if summary.failed.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// The eval table of the episodes that did not fail: a failed episode stopped because of
/// its server, not its navigation, and scoring its partial predictions would count the
/// failure as a deviation.
/// Returns how many were left out.
fn print_table(
    a: &RunArgs,
    episodes: &[Episode],
    failed: &[agrivln_core::episode::EpisodeId],
) -> usize {
    let run = RunDir::new(&a.out);
    // Failed in this batch (including those refused before running, such as a finished
    // episode whose files are gone) or marked failed on disk by an earlier one.
    let scored: Vec<Episode> = episodes
        .iter()
        .filter(|e| {
            !failed.contains(&e.id)
                && !agrivln_core::run::RunStatus::load(&run.episode_dir(e.id))
                    .ok()
                    .flatten()
                    .is_some_and(|s| s.status == agrivln_core::run::status::Status::Failed)
        })
        .cloned()
        .collect();
    let ev = evaluate_run(&scored, &run, &EvalOptions::default());
    let ctx = ReportContext {
        dataset: a.dataset.display().to_string(),
        protocol: Default::default(),
        uncertainty: None,
        manifests: Vec::new(),
    };
    agrivln_core::out!("{}", render(Format::Table, &[ev], &ctx));
    episodes.len() - scored.len()
}

/// The live viewer's configuration, resolved once from this run's own arguments: the
/// matrix the panel shows is the one the model is sent, the depth the one it reads.
pub fn live_view(
    a: &RunArgs,
    depth_dir: Option<PathBuf>,
) -> anyhow::Result<crate::cli::view::ViewConfig> {
    crate::cli::view::ViewConfig::resolve(
        &a.dataset,
        &[],
        &crate::cli::view::DepthSourceArgs {
            dir: depth_dir,
            estimator: None,
            // Ground truth is metres by definition; other folders say so in meta.json.
            units: a.units.or((a.estimator.as_deref() == Some("ground-truth"))
                .then_some(agrivln_depth::Units::Metres)),
        },
        &a.display,
        a.matrix,
        None,
    )
}

/// Without `--headless`: the run in the viewer. One episode opens at once and is followed
/// step by step; several start as a batch shown in the browser (R reruns the selected one,
/// p pauses, x stops). The eval table follows when the viewer is closed.
fn live(
    a: &RunArgs,
    cfg: BatchConfig,
    episodes: Vec<Episode>,
    depth_dir: Option<PathBuf>,
) -> anyhow::Result<ExitCode> {
    use crate::cli::view::{build_with_status, interactive};
    use agrivln_tui::live::LiveRunner;
    let view = live_view(a, depth_dir)?;
    let shared: Vec<Arc<Episode>> = episodes.iter().cloned().map(Arc::new).collect();
    let code = interactive(
        "agrivln run",
        a.display.protocol,
        |protocol, status, images, events| {
            let mut app = build_with_status(&view, protocol, status, images)?;
            let mut runner = LiveRunner::new(cfg, events)?;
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
    if !a.quiet {
        let failed = print_table(a, &episodes, &[]);
        if failed > 0 {
            agrivln_core::say!(
                "{failed} failed episode{} left out of the table (their run_status.json says why; --resume finishes them)",
                if failed == 1 { " is" } else { "s are" }
            );
        }
    }
    Ok(code)
}
