//! Live runs in the viewer: the runner's batch loop on a background runtime, its events
//! turned into [`LiveEvent`]s on the app's channel, and pause / stop from the keys. The
//! result is an ordinary run folder, exactly as `agrivln run --headless` writes it.

use std::collections::HashSet;
use std::sync::Arc;
use std::sync::mpsc::Sender;
use std::time::Duration;

use tokio::sync::{mpsc, watch};

use super::event::{AppEvent, LiveEvent};
use agrivln_agent::batch::{BatchConfig, run_batch};
use agrivln_agent::policy::{BoxFuture, Decision, Prepared, StepContext};
use agrivln_agent::vlm::Token;
use agrivln_agent::{Cancel, EpisodeEvent, Policy};
use agrivln_core::episode::{Episode, EpisodeId, TimeKey};

/// A policy that waits while the viewer has paused the run (between steps: a call in
/// flight always finishes, so nothing is half-written).
struct Pausable {
    inner: Arc<dyn Policy>,
    paused: watch::Receiver<bool>,
}

impl Policy for Pausable {
    fn name(&self) -> String {
        self.inner.name()
    }
    fn calls_model(&self) -> bool {
        self.inner.calls_model()
    }
    fn reports_tokens(&self) -> bool {
        self.inner.reports_tokens()
    }
    fn prepare(&self, ep: &Episode, key: TimeKey) -> anyhow::Result<Prepared> {
        self.inner.prepare(ep, key)
    }
    fn decide<'a>(&'a self, cx: StepContext<'a>) -> BoxFuture<'a, anyhow::Result<Decision>> {
        Box::pin(async move {
            let mut rx = self.paused.clone();
            let _ = rx.wait_for(|p| !*p).await;
            self.inner.decide(cx).await
        })
    }
}

/// The state of the live run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LiveState {
    /// Nothing running.
    Idle,
    /// Running these episodes.
    Running(Vec<EpisodeId>),
}

/// Starts, pauses and stops runs of one configured method into one run folder.
pub struct LiveRunner {
    rt: tokio::runtime::Runtime,
    cfg: BatchConfig,
    name: String,
    events: Sender<AppEvent>,
    paused: watch::Sender<bool>,
    cancel: Option<watch::Sender<bool>>,
    task: Option<tokio::task::JoinHandle<()>>,
    running: Vec<EpisodeId>,
    /// `--resume` was given.
    user_resume: bool,
    /// Episodes this runner has started: stopped, they continue where they stopped.
    started: HashSet<EpisodeId>,
    /// A stop was asked for and the run has not ended yet.
    stopping: bool,
    /// Warnings of the run go to the status line while the viewer owns the screen.
    _notices: agrivln_core::notice::Capture,
    /// Episodes to start once the stopping run ends (R pressed right after x).
    queued: Option<Vec<Arc<Episode>>>,
}

/// How [`LiveRunner::start`] took the episodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Started {
    /// Running now.
    Now,
    /// Waiting for the run being stopped to end; they start then.
    Queued,
}

impl std::fmt::Debug for LiveRunner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "LiveRunner({}, {:?})", self.name, self.running)
    }
}

impl LiveRunner {
    /// A runner for `cfg` (its progress output is silenced: the viewer owns the terminal),
    /// reporting to `events` under the run folder's name.
    pub fn new(mut cfg: BatchConfig, events: Sender<AppEvent>) -> anyhow::Result<LiveRunner> {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .enable_all()
            .worker_threads(2)
            .thread_name("agrivln-live")
            .build()?;
        let (paused, rx) = watch::channel(false);
        for lane in &mut cfg.lanes {
            lane.policy = Arc::new(Pausable {
                inner: lane.policy.clone(),
                paused: rx.clone(),
            });
        }
        cfg.quiet = true;
        let user_resume = cfg.loop_opts.resume;
        let name = cfg
            .out
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "live".into());
        let notices = {
            let events = events.clone();
            agrivln_core::notice::capture(move |message| {
                let _ = events.send(AppEvent::Live(LiveEvent::Notice { message }));
            })
        };
        Ok(LiveRunner {
            _notices: notices,
            rt,
            cfg,
            name,
            events,
            paused,
            cancel: None,
            task: None,
            running: Vec::new(),
            user_resume,
            started: HashSet::new(),
            stopping: false,
            queued: None,
        })
    }

    /// The run folder's name (the run's name in the viewer).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The run folder.
    pub fn out(&self) -> &std::path::Path {
        &self.cfg.out
    }

    /// What is running.
    pub fn state(&self) -> LiveState {
        match &self.task {
            Some(t) if !t.is_finished() => LiveState::Running(self.running.clone()),
            _ => LiveState::Idle,
        }
    }

    /// True while paused.
    pub fn paused(&self) -> bool {
        *self.paused.borrow()
    }

    /// Starts the loop on `episodes` (finished ones are skipped, partial ones resumed).
    /// While a run is being stopped they wait for it to end ([`LiveRunner::on_idle`]);
    /// while one runs, this is refused.
    pub fn start(&mut self, episodes: Vec<Arc<Episode>>) -> Result<Started, String> {
        if let LiveState::Running(ids) = self.state() {
            if self.stopping {
                self.queued = Some(episodes);
                return Ok(Started::Queued);
            }
            return Err(format!(
                "{} is running {}: stop it first",
                self.name,
                ids.first().map(ToString::to_string).unwrap_or_default()
            ));
        }
        self.launch(episodes);
        Ok(Started::Now)
    }

    /// The run ended (its `Idle` event reached the viewer): starts what
    /// [`LiveRunner::start`] queued while it was stopping, and returns their ids.
    pub(crate) fn on_idle(&mut self) -> Option<Vec<EpisodeId>> {
        self.stopping = false;
        let episodes = self.queued.take()?;
        // The ended task sends `Idle` last; it may not have returned yet, and is done.
        self.task = None;
        let ids = episodes.iter().map(|e| e.id).collect();
        self.launch(episodes);
        Some(ids)
    }

    fn launch(&mut self, episodes: Vec<Arc<Episode>>) {
        self.stopping = false;
        let _ = self.paused.send(false);
        self.running = episodes.iter().map(|e| e.id).collect();
        let (cancel_tx, cancel) = Cancel::new();
        let (ev_tx, ev_rx) = mpsc::unbounded_channel();
        let mut cfg = self.cfg.clone();
        // Partial folders are continued as headless does: with --resume, or when this
        // runner wrote them (started here, then stopped).
        cfg.loop_opts.resume =
            self.user_resume || self.running.iter().all(|id| self.started.contains(id));
        self.started.extend(self.running.iter().copied());
        let (name, events) = (self.name.clone(), self.events.clone());
        self.task = Some(self.rt.spawn(async move {
            let bridge = tokio::spawn(forward(ev_rx, name.clone(), events.clone()));
            let r = run_batch(episodes, cfg, cancel, Some(ev_tx)).await;
            let _ = bridge.await;
            // A fatal endpoint error also stops the batch: say why before saying it stopped.
            let message = match r {
                Ok(s) => match (&s.fatal, s.failed.first()) {
                    (Some(f), _) => format!("{name}: stopped: {f}"),
                    (None, Some((id, why))) => format!("{name}: {id} failed: {why}"),
                    _ if s.interrupted => format!("{name}: stopped; start again to continue"),
                    // Another process holds the episode's lock (crates/core/src/run/lock.rs).
                    _ if s.finished == 0 && !s.busy.is_empty() => {
                        format!("{name}: {}", s.busy[0].1)
                    }
                    _ if s.finished == 0 && s.skipped > 0 => {
                        format!("{name}: already finished (remove its folder to run it again)")
                    }
                    _ => format!("{name}: finished {} episode(s)", s.finished),
                },
                Err(e) => format!("{name}: {e:#}"),
            };
            let _ = events.send(AppEvent::Live(LiveEvent::Idle { run: name, message }));
        }));
        self.cancel = Some(cancel_tx);
    }

    /// Pauses or resumes (between steps); returns whether it is now paused.
    pub(crate) fn toggle_pause(&mut self) -> bool {
        let now = !self.paused();
        let _ = self.paused.send(now);
        now
    }

    /// Stops the run: no new step starts, the step in flight is dropped unwritten.
    pub fn stop(&mut self) {
        if let Some(c) = &self.cancel {
            let _ = c.send(true);
            self.stopping = self.state() != LiveState::Idle;
        }
        // A paused loop must wake to see the stop.
        let _ = self.paused.send(false);
    }

    /// Stops and waits (a few seconds at most) for the writes in flight.
    pub fn shutdown(mut self) {
        self.stop();
        if let Some(t) = self.task.take() {
            let _ = self
                .rt
                .block_on(async { tokio::time::timeout(Duration::from_secs(10), t).await });
        }
        self.rt.shutdown_timeout(Duration::from_secs(1));
    }
}

/// Turns the loop's events into the viewer's.
async fn forward(
    mut rx: mpsc::UnboundedReceiver<EpisodeEvent>,
    run: String,
    events: Sender<AppEvent>,
) {
    while let Some(e) = rx.recv().await {
        let live = match e {
            EpisodeEvent::StepStarted { id, key } => LiveEvent::StepStarted {
                run: run.clone(),
                episode: id,
                key,
            },
            EpisodeEvent::Token { id, token, .. } => LiveEvent::Token {
                run: run.clone(),
                episode: id,
                text: match token {
                    Token::Content(t) | Token::Reasoning(t) => t,
                },
            },
            EpisodeEvent::StepDone {
                id,
                prediction,
                log,
                tokens,
                ..
            } => LiveEvent::StepFinished {
                run: run.clone(),
                episode: id,
                prediction,
                log: Some(log),
                tokens: Some(tokens),
            },
            EpisodeEvent::Started { .. } | EpisodeEvent::Finished { .. } => continue,
        };
        if events.send(AppEvent::Live(live)).is_err() {
            return;
        }
    }
}
