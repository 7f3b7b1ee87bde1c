//! A run's plan: every argument of `agrivln run` checked and resolved once, the dataset
//! discovered once, the episodes chosen once, before anything is written. The steps below
//! keep the order in which the checks have always failed, so one mistake gives the same
//! sentence as before.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use anyhow::{Context, bail};

use super::depth::DepthChoice;
use super::{Method, RunArgs};
use agrivln_agent::batch::{BatchConfig, Lane, StlSource, shard};
use agrivln_agent::inputs::DepthInputs;
use agrivln_agent::policy::{Fixed, Random, Replay, Vlm};
use agrivln_agent::prompt::{TemplateUse, Templates};
use agrivln_agent::vlm::{Api, ChatClient, ChatOptions, Endpoint, RetryPolicy, Timeouts};
use agrivln_agent::{LoopOptions, Policy};
use agrivln_core::episode::{Dataset, Episode, EpisodeDir};
use agrivln_core::run::endpoint::public_endpoint;
use agrivln_core::run::manifest::ModelRef;
use agrivln_core::run::{RunDir, RunManifest};

/// What `agrivln run` resolves to: the batch, its episodes, and what the run's output
/// (progress, the live viewer, the table) needs of the arguments.
pub struct RunPlan {
    /// The batch configuration (policies, subtask lists, run folder, run.json).
    pub batch: BatchConfig,
    /// The chosen episodes, loaded.
    pub episodes: Vec<Episode>,
    /// The npz folder the steps read depth from, if any (the viewer shows the same).
    pub depth_dir: Option<PathBuf>,
    /// The method run.
    pub method: Method,
    /// The dataset folder, as given.
    pub dataset: PathBuf,
    /// The run folder.
    pub out: PathBuf,
    /// `--headless`.
    pub headless: bool,
    /// `--quiet`.
    pub quiet: bool,
    /// `--early-exit` (the summary says how many calls it saved).
    pub early_exit: bool,
    /// Errors `agrivln check` reports that were found (and printed) while the dataset was
    /// read; the episodes still run, and the exit status says so.
    pub dataset_errors: usize,
    /// The live viewer's settings.
    view: LiveView,
}

/// What the live viewer is opened with, kept until it is (a headless run never reads its
/// theme or key map, so a mistake in them does not stop one).
struct LiveView {
    display: crate::cli::view::DisplayArgs,
    matrix: agrivln_depth::MatrixSize,
    units: Option<agrivln_depth::Units>,
}

impl RunPlan {
    /// Checks the arguments and builds the batch (no network). With an ONNX estimator the
    /// chosen episodes' depth is then estimated ahead into its cache folder, after every
    /// other check.
    pub fn resolve(a: &RunArgs) -> anyhow::Result<RunPlan> {
        Self::resolve_watched(a, None)
    }

    /// [`RunPlan::resolve`], with the command's signal watcher, which stops the depth
    /// estimated ahead after the frame in flight.
    pub(crate) fn resolve_watched(
        a: &RunArgs,
        watch: Option<&crate::cli::signals::Watch>,
    ) -> anyhow::Result<RunPlan> {
        // Discovered once: the offline default asks whether the episodes are synthetic
        // before the method is known, but a discovery error is only reported after the
        // method checks.
        let discovered = Dataset::discover(&a.dataset);
        let depth = DepthChoice::resolve(a, discovered.as_ref().ok().map(|(d, _)| d))?;
        let method = choose_method(a, &depth)?;
        if a.concurrency == 0 {
            bail!("--concurrency must be at least 1");
        }
        let (chosen, episodes, dataset_errors) = choose_episodes(a, discovered)?;
        let (templates, usage) = templates(a, method)?;
        let chat = Chat::resolve(a)?;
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
        let (depth, depth_dir) = depth.finish(a, &chosen, watch)?;
        let lanes = lanes(a, method, &chat, &templates, &depth)?;
        let stl = stl_source(a, method, &chat, &templates)?;
        let manifest = manifest(a, method, &templates, usage, depth_dir.as_deref())?;
        let batch = BatchConfig {
            manifest: Some(manifest),
            adopt: a.adopt,
            steal_locks: a.steal_locks,
            wait_for_locks: a.wait_for_locks,
            lock_timing: agrivln_core::run::lock::LockTiming::new(a.lock_heartbeat, a.stale_after)
                .map_err(anyhow::Error::msg)?,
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
        Ok(RunPlan {
            batch,
            episodes,
            depth_dir,
            method,
            dataset: a.dataset.clone(),
            out: a.out.clone(),
            headless: a.headless,
            quiet: a.quiet,
            early_exit: a.early_exit,
            dataset_errors,
            view: LiveView {
                display: a.display.clone(),
                matrix: a.matrix,
                // Ground truth is metres by definition; other folders say so in meta.json.
                units: a.units.or((a.estimator.as_deref() == Some("ground-truth"))
                    .then_some(agrivln_depth::Units::Metres)),
            },
        })
    }

    /// The live viewer's configuration: the matrix the panel shows is the one the model is
    /// sent, the depth the one it reads. Made here rather than by `ViewConfig::resolve`, as
    /// the plan has already discovered the dataset.
    pub fn view(&self) -> anyhow::Result<crate::cli::view::ViewConfig> {
        let v = &self.view;
        let depth = crate::cli::view::DepthSourceArgs {
            dir: self.depth_dir.clone(),
            estimator: None,
            units: v.units,
        }
        .open()?;
        Ok(crate::cli::view::ViewConfig {
            dataset: self.dataset.clone(),
            runs: Vec::new(),
            depth,
            theme: agrivln_tui::theme::Theme::load(&v.display.theme)?,
            keys: agrivln_tui::keymap::KeyMap::load(v.display.keys.as_deref())?,
            protocol: v.display.protocol,
            matrix: v.matrix,
            episode: None,
            figures: v.display.figures.clone(),
        })
    }

    /// `--protocol` of the live viewer.
    pub fn protocol(&self) -> crate::cli::view::ProtocolArg {
        self.view.display.protocol
    }
}

/// `--method`, or the offline default depth-rule when there is depth.
fn choose_method(a: &RunArgs, depth: &DepthChoice) -> anyhow::Result<Method> {
    let method = match a.method {
        Some(m) => m,
        None if depth.available() => Method::DepthRule,
        None => bail!(
            "no --method given and no depth available for the offline default depth-rule: pass --method random --seed 1 or --method fixed (no server needed), or --method agrivln --vlm URL"
        ),
    };
    if method.needs_depth() && !depth.available() {
        bail!(
            "--method {} needs depth: pass --estimator ground-truth (synthetic episodes), cache or an ONNX preset",
            method.name()
        );
    }
    Ok(method)
}

/// The episodes `--episodes` and `--shard` choose, loaded (their problems printed), after
/// `--out` is known to lie outside the dataset, with the number of errors among what was
/// printed.
fn choose_episodes(
    a: &RunArgs,
    discovered: Result<
        (Dataset, Vec<agrivln_core::problem::Problem>),
        agrivln_core::fsio::FileError,
    >,
) -> anyhow::Result<(Vec<EpisodeDir>, Vec<Episode>, usize)> {
    use agrivln_core::problem::Severity;
    let (dataset, notes) = discovered?;
    let mut errors = 0;
    for n in notes {
        agrivln_core::say!("{n}");
        errors += usize::from(n.severity == Severity::Error);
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
            errors += usize::from(p.severity == Severity::Error);
        }
        episodes.push(ep);
    }
    Ok((chosen, episodes, errors))
}

/// The prompt templates (built in, or `--prompts` file by file) and which of them this
/// method sends, checked.
fn templates(a: &RunArgs, method: Method) -> anyhow::Result<(Arc<Templates>, TemplateUse)> {
    let templates = Arc::new(Templates::load(a.prompts.as_deref())?);
    let stl_by_llm = a.stl_from.is_none() && (a.llm.is_some() || method.representation().is_some());
    let usage = TemplateUse {
        steps: method.representation(),
        stl: stl_by_llm,
    };
    templates.validate(usage)?;
    Ok((templates, usage))
}

/// How every model server is asked: the key, sampling options, timeouts and retries.
struct Chat {
    api: Option<Api>,
    key: Option<String>,
    options: ChatOptions,
    llm_temperature: Option<f64>,
    timeouts: Timeouts,
    retry: RetryPolicy,
}

impl Chat {
    fn resolve(a: &RunArgs) -> anyhow::Result<Chat> {
        Ok(Chat {
            api: a.api,
            key: Endpoint::key_from_env(),
            options: ChatOptions {
                temperature: a.temperature.0,
                num_ctx: a.num_ctx,
                keep_alive: a.keep_alive.clone(),
                max_tokens: None,
            },
            llm_temperature: a.llm_temperature,
            timeouts: Timeouts {
                connect: secs(a.timeout_connect, "timeout-connect")?,
                first_token: secs(a.timeout_first_token, "timeout-first-token")?,
                reply: secs(a.timeout_reply, "timeout-reply")?,
            },
            retry: RetryPolicy {
                max_retries: a.retries,
                ..RetryPolicy::default()
            },
        })
    }

    fn client_with(&self, url: &str, options: ChatOptions) -> anyhow::Result<ChatClient> {
        ChatClient::new(
            Endpoint::parse(url, self.api, self.key.clone())?,
            options,
            self.timeouts,
            self.retry,
        )
    }

    /// A client for a VLM endpoint.
    fn client(&self, url: &str) -> anyhow::Result<ChatClient> {
        self.client_with(url, self.options.clone())
    }

    /// A client for the subtask-list LLM (its own temperature, or none).
    fn llm_client(&self, url: &str) -> anyhow::Result<ChatClient> {
        self.client_with(
            url,
            ChatOptions {
                temperature: self.llm_temperature,
                ..self.options.clone()
            },
        )
    }
}

/// One lane per VLM endpoint, or the one offline policy.
fn lanes(
    a: &RunArgs,
    method: Method,
    chat: &Chat,
    templates: &Arc<Templates>,
    depth: &Arc<dyn DepthInputs>,
) -> anyhow::Result<Vec<Lane>> {
    let size = (a.matrix.cols, a.matrix.rows);
    if let Some(rep) = method.representation() {
        return a
            .vlm
            .iter()
            .map(|u| {
                let policy: Arc<dyn Policy> = Arc::new(Vlm {
                    client: chat.client(u)?,
                    templates: templates.clone(),
                    representation: rep,
                    depth: depth.clone(),
                    size,
                    max_image_side: a.max_image_side,
                });
                Ok(Lane {
                    policy,
                    concurrency: a.concurrency,
                })
            })
            .collect();
    }
    let policy: Arc<dyn Policy> = match method {
        Method::Random => Arc::new(Random { seed: a.seed }),
        Method::Fixed => Arc::new(Fixed),
        Method::DepthRule => Arc::new(agrivln_agent::policy::DepthRule {
            depth: depth.clone(),
            size,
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
    Ok(vec![Lane {
        policy,
        concurrency: a.concurrency,
    }])
}

/// Where each episode's subtask list comes from.
fn stl_source(
    a: &RunArgs,
    method: Method,
    chat: &Chat,
    templates: &Arc<Templates>,
) -> anyhow::Result<StlSource> {
    Ok(match (&a.stl_from, &a.llm, method.representation()) {
        (Some(run), _, _) => {
            RunDir::open(run)?;
            StlSource::From(run.clone())
        }
        // Replayed state sentences refer to the replayed run's subtasks.
        (None, None, None) if method == Method::Replay => {
            StlSource::From(a.replay.clone().unwrap_or_default())
        }
        (None, Some(u), _) => StlSource::Llm(Arc::new(chat.llm_client(u)?), templates.clone()),
        (None, None, Some(_)) => {
            StlSource::Llm(Arc::new(chat.llm_client(&a.vlm[0])?), templates.clone())
        }
        (None, None, None) => StlSource::Empty,
    })
}

fn secs(s: f64, flag: &str) -> anyhow::Result<Duration> {
    if !(s.is_finite() && s > 0.0) {
        bail!("--{flag} {s} must be a positive number of seconds");
    }
    Ok(Duration::from_secs_f64(s))
}

/// What run.json records for this run (crates/core/src/run/manifest.rs).
fn manifest(
    a: &RunArgs,
    method: Method,
    templates: &Templates,
    usage: TemplateUse,
    depth_dir: Option<&Path>,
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
        m.temperature = a.temperature.0;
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
fn out_outside_dataset(out: &Path, dataset: &Path) -> anyhow::Result<()> {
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
