//! The decision loop of one episode (docs/a2a-format.md, "Run folders"): steps 0'0, 0'2, …
//! while `t < T_stop + 0.4`, stopping after the third `[STOP]` (or, with early exit, as soon as
//! the A2A verdict is fixed). After every step token.json, log.json and then predict.json are
//! replaced atomically, so a crash loses at most the step in flight and `--resume` continues
//! from the last prediction on disk.
//!
//! Each episode folder also gets `run_status.json` (`running`, `finished`, `early_exit` or
//! `failed` with its reason). The evaluator does not read it; a failed step is recorded in
//! predict.json with `action: null` and an `error` field, which the evaluator scores as a
//! wrong prediction, as the reference would score a reply it cannot parse.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{Context, bail};
use serde_json::Value;
use tokio::sync::{mpsc, watch};

use super::policy::{Decision, Policy, Prepared, StepContext};
use super::subtasks::SubtaskStates;
use super::vlm::Token;
use agrivln_core::episode::{Episode, EpisodeId, TimeKey};
use agrivln_eval::Params;
use agrivln_eval::scan::scan_a2a;

use agrivln_core::run::dir::{stage_log, stage_predictions, stage_stl, stage_tokens};
use agrivln_core::run::lock::commit_fenced;
use agrivln_core::run::resume::{Expect, inspect};
use agrivln_core::run::status::{RunStatus, Status};
use agrivln_core::run::writer::{self, Writer};
use agrivln_core::run::{LogEntry, Prediction, PredictionCore, StopType, Subtask, TokenEntry};

/// The reference stops an episode after this many `[STOP]` predictions.
pub(crate) const MAX_STOPS: usize = 3;

/// A failed status for an episode that could not start (e.g. no subtask list); a failure
/// that will repeat on every episode is marked fatal so the batch stops.
pub fn failed_status(method: &str, steps_total: usize, e: &anyhow::Error) -> RunStatus {
    RunStatus {
        status: Status::Failed,
        method: method.to_string(),
        steps: 0,
        steps_total,
        calls: 0,
        calls_saved: 0,
        retries: e
            .downcast_ref::<super::vlm::ChatError>()
            .map_or(0, |c| c.retries() as u64),
        reason: Some(format!("{e:#}")),
        written_by: Vec::new(),
        fatal: is_fatal(e),
    }
}

/// What the loop reports as it goes (the viewer's live mode and the progress bar read it).
#[derive(Debug, Clone)]
pub enum EpisodeEvent {
    /// The episode began (at step `from` when resumed).
    Started {
        /// The episode.
        id: EpisodeId,
        /// Steps at most.
        steps_total: usize,
        /// First step this run makes.
        from: usize,
    },
    /// A step's model call began.
    StepStarted {
        /// The episode.
        id: EpisodeId,
        /// The step.
        key: TimeKey,
    },
    /// A piece of the reply as it streams.
    Token {
        /// The episode.
        id: EpisodeId,
        /// The step.
        key: TimeKey,
        /// The text.
        token: Token,
    },
    /// A step was decided and written.
    StepDone {
        /// The episode.
        id: EpisodeId,
        /// The prediction as written.
        prediction: Box<Prediction>,
        /// Subtask states from the next step on.
        log: Box<LogEntry>,
        /// Token counts.
        tokens: TokenEntry,
        /// Requests re-sent for this step.
        retries: u32,
    },
    /// The episode ended (or was interrupted: status `running`).
    Finished {
        /// The episode.
        id: EpisodeId,
        /// Its final status.
        status: Box<RunStatus>,
    },
}

/// Where events go.
pub type EventSink = mpsc::UnboundedSender<EpisodeEvent>;

/// Set once on Ctrl-C: no new step starts, the call in flight is dropped (it is never
/// half-written: files are replaced only between calls).
#[derive(Debug, Clone)]
pub struct Cancel(watch::Receiver<bool>);

impl Cancel {
    /// A cancel flag and the sender that raises it.
    pub fn new() -> (watch::Sender<bool>, Cancel) {
        let (tx, rx) = watch::channel(false);
        (tx, Cancel(rx))
    }

    /// A flag that is never raised.
    pub fn never() -> Cancel {
        let (tx, c) = Cancel::new();
        std::mem::forget(tx);
        c
    }

    /// Whether it was raised.
    pub(crate) fn is_cancelled(&self) -> bool {
        *self.0.borrow()
    }

    /// Resolves when it is raised.
    pub async fn cancelled(&self) {
        let mut rx = self.0.clone();
        let _ = rx.wait_for(|v| *v).await;
    }
}

/// Loop settings.
#[derive(Debug, Clone, Copy)]
pub struct LoopOptions {
    /// End as soon as the A2A verdict is fixed.
    pub early_exit: bool,
    /// Continue a partial episode folder instead of refusing it.
    pub resume: bool,
    /// End after this many `[STOP]`s.
    pub max_stops: usize,
    /// The evaluator's constants (for early exit).
    pub params: Params,
}

impl Default for LoopOptions {
    fn default() -> Self {
        LoopOptions {
            early_exit: false,
            resume: false,
            max_stops: MAX_STOPS,
            params: Params::default(),
        }
    }
}

/// One episode to run.
pub struct EpisodeJob {
    /// The episode.
    pub ep: Arc<Episode>,
    /// Its folder inside the run.
    pub out: PathBuf,
    /// The subtask list (written to STL.json unless the folder already has one).
    pub stl: Vec<Subtask>,
    /// Who decides.
    pub policy: Arc<dyn Policy>,
    /// The method name recorded in run_status.json.
    pub method: String,
    /// The episode's lock in the run folder: every write is fenced by it, so a holder that
    /// lost it (suspended past the stale limit while another process took over) writes
    /// nothing more (crates/core/src/run/lock.rs). `None` outside a locked run folder.
    pub lock: Option<Arc<agrivln_core::run::EpisodeLock>>,
}

/// Whether the A2A verdict (stop type, stop time, and so SR, NE and ISR) can no longer
/// change whatever the later steps predict. Uses the evaluator's own judge and scan over
/// the scan points that the predictions so far already cover.
pub(crate) fn verdict_fixed(ep: &Episode, preds: &[Prediction], params: &Params) -> bool {
    let Some(last) = preds.last().and_then(Prediction::seconds) else {
        return false;
    };
    let cores: Vec<PredictionCore> = preds.iter().map(PredictionCore::from).collect();
    let (_, steps) =
        agrivln_eval::scan::judged_steps(&ep.labels, &cores, agrivln_eval::Protocol::A2a);
    let t_stop = ep.stop_time();
    // Scan points t ≤ last only look at predictions at times ≤ t, all already made.
    let v = scan_a2a(&steps, t_stop.min(last), params);
    v.kind != StopType::NoStop || last >= t_stop
}

struct State {
    preds: Vec<Prediction>,
    log: Vec<LogEntry>,
    tokens: Vec<TokenEntry>,
    states: SubtaskStates,
}

/// Loads what a previous run left, or starts afresh. With `resume` the steps that every
/// file agrees on are kept (crates/core/src/run/resume.rs) and the loop goes on after them; without it
/// a folder holding predictions is refused.
fn open(
    job: &EpisodeJob,
    keys: &[TimeKey],
    resume: bool,
) -> anyhow::Result<(State, Vec<Subtask>, bool)> {
    let dir = &job.out;
    let found = inspect(
        dir,
        Expect {
            keys,
            tokens: job.policy.reports_tokens(),
        },
    );
    if found.started && !resume {
        bail!(
            "{}: holds a partial run of this episode; pass --resume to continue it, or choose a new --out",
            dir.join(agrivln_core::run::names::PREDICT).display()
        );
    }
    // Anything dropped is rewritten at once, so the files agree again before the first step.
    let cut = found.kept() < found.on_disk || found.issue.is_some();
    // The batch asks for no new list when the one on disk reads.
    let kept = found.kept();
    let stl = match found.stl {
        Some(s) if resume && job.stl.is_empty() => s,
        _ => job.stl.clone(),
    };
    if kept == 0 {
        let states = SubtaskStates::initial(&stl);
        return Ok((
            State {
                preds: Vec::new(),
                log: vec![states.log_entry(TimeKey::ZERO)],
                tokens: Vec::new(),
                states,
            },
            stl,
            true,
        ));
    }
    let states = SubtaskStates::from_log(&found.log[kept]);
    Ok((
        State {
            preds: found.preds,
            log: found.log,
            tokens: found.tokens,
            states,
        },
        stl,
        cut,
    ))
}

fn prediction(key: TimeKey, d: &Decision) -> Prediction {
    let mut p = Prediction::new(key, d.reply.action.as_deref());
    p.thought = d.reply.thought.clone();
    p.state = d.reply.state.clone();
    if let Some(r) = &d.raw_reply {
        p.extra.insert("raw_reply".into(), Value::from(r.as_str()));
    }
    if let Some(r) = &d.reasoning {
        p.extra.insert("reasoning".into(), Value::from(r.as_str()));
    }
    p
}

/// Writes the step's files, token.json first and predict.json last (see `open`); token.json
/// only for policies with token counts, as the reference writes it only when counting.
/// All three are staged before the lock is checked, so a holder that lost its lock
/// writes none of them.
fn write_step(job: &EpisodeJob, s: &State) -> anyhow::Result<()> {
    let dir = &job.out;
    let mut files = Vec::with_capacity(3);
    if job.policy.reports_tokens() {
        files.push(stage_tokens(dir, &s.tokens)?);
    }
    files.push(stage_log(dir, &s.log)?);
    files.push(stage_predictions(dir, &s.preds)?);
    commit_fenced(job.lock.as_deref(), files)
}

/// Writes run_status.json, fenced by the episode's lock as the step files are.
fn write_status(job: &EpisodeJob, status: &RunStatus) -> anyhow::Result<()> {
    commit_fenced(job.lock.as_deref(), vec![status.stage(&job.out)?])
}

fn spawn_prepare(
    policy: &Arc<dyn Policy>,
    ep: &Arc<Episode>,
    key: TimeKey,
) -> tokio::task::JoinHandle<anyhow::Result<Prepared>> {
    let (policy, ep) = (policy.clone(), ep.clone());
    tokio::task::spawn_blocking(move || policy.prepare(&ep, key))
}

/// Runs (or resumes) one episode, writing its files after every step. Returns the final
/// status; an `Err` means the folder could not be read or written (the batch reports it).
pub async fn run_episode(
    job: EpisodeJob,
    opts: &LoopOptions,
    events: Option<&EventSink>,
    cancel: &Cancel,
) -> anyhow::Result<RunStatus> {
    let ep = job.ep.clone();
    let dir = job.out.clone();
    let keys = ep.step_keys();
    let (mut s, stl, rewrite) = open(&job, &keys, opts.resume)?;
    std::fs::create_dir_all(&dir)
        .with_context(|| format!("{}: cannot create the episode's run folder", dir.display()))?;
    commit_fenced(job.lock.as_deref(), vec![stage_stl(&dir, &stl)?])?;
    // Whoever wrote the steps kept on disk stays named; a fresh start has none of theirs.
    let written_by = if s.preds.is_empty() {
        Vec::new()
    } else {
        RunStatus::load(&dir)
            .ok()
            .flatten()
            .map(|st| st.written_by)
            .unwrap_or_default()
    };
    let me = Writer::this_process(job.policy.client().map(|c| c.endpoint.base.as_str()));
    let mut status = RunStatus {
        status: Status::Running,
        method: job.method.clone(),
        steps: s.preds.len(),
        steps_total: keys.len(),
        calls: 0,
        calls_saved: 0,
        retries: 0,
        reason: None,
        written_by,
        fatal: false,
    };
    if rewrite {
        write_step(&job, &s)?;
    }
    write_status(&job, &status)?;
    let send = |e: EpisodeEvent| {
        if let Some(tx) = events {
            let _ = tx.send(e);
        }
    };
    send(EpisodeEvent::Started {
        id: ep.id,
        steps_total: keys.len(),
        from: s.preds.len(),
    });
    let mut stops = s.preds.iter().filter(|p| p.is_stop()).count();
    let finished_already = stops >= opts.max_stops
        || s.preds.len() >= keys.len()
        || (opts.early_exit && verdict_fixed(&ep, &s.preds, &opts.params));
    let start = s.preds.len();
    if !finished_already {
        let mut next = Some(spawn_prepare(&job.policy, &ep, keys[start]));
        for i in start..keys.len() {
            let key = keys[i];
            if cancel.is_cancelled() {
                break;
            }
            let prepared = match next.take() {
                Some(h) => h
                    .await
                    .map_err(|e| anyhow::anyhow!("step preparation crashed ({e})"))
                    .and_then(|r| r),
                None => job.policy.prepare(&ep, key),
            };
            if i + 1 < keys.len() {
                next = Some(spawn_prepare(&job.policy, &ep, keys[i + 1]));
            }
            send(EpisodeEvent::StepStarted { id: ep.id, key });
            let decided = match prepared {
                Err(e) => Err(e),
                Ok(prepared) => {
                    let (tok_tx, forward) = token_forwarder(events, ep.id, key);
                    let cx = StepContext {
                        ep: &ep,
                        key,
                        stl: &stl,
                        states: &s.states,
                        prepared,
                        sink: tok_tx.as_ref(),
                    };
                    let r = tokio::select! {
                        r = job.policy.decide(cx) => Some(r),
                        _ = cancel.cancelled() => None,
                    };
                    drop(tok_tx);
                    if let Some(f) = forward {
                        let _ = f.await;
                    }
                    match r {
                        Some(r) => r,
                        None => break,
                    }
                }
            };
            if job.policy.calls_model() {
                status.calls += 1;
            }
            let step_retries;
            let (pred, failed) = match decided {
                Ok(d) => {
                    step_retries = d.retries;
                    status.retries += d.retries as u64;
                    s.tokens.push(TokenEntry {
                        place: ep.place().to_string(),
                        time: key.to_string(),
                        token_prompt: d.prompt_tokens,
                        token_completion: d.completion_tokens,
                        extra: Default::default(),
                    });
                    s.states.apply(d.reply.state.as_deref());
                    (prediction(key, &d), None)
                }
                Err(e) => {
                    status.fatal = is_fatal(&e);
                    // A step that failed after retrying re-sent requests all the same.
                    step_retries = e
                        .downcast_ref::<super::vlm::ChatError>()
                        .map_or(0, super::vlm::ChatError::retries);
                    status.retries += step_retries as u64;
                    let reason = format!("{e:#}");
                    let mut p = Prediction::new(key, None);
                    p.extra.insert("error".into(), Value::from(reason.as_str()));
                    s.tokens.push(TokenEntry {
                        place: ep.place().to_string(),
                        time: key.to_string(),
                        token_prompt: None,
                        token_completion: None,
                        extra: Default::default(),
                    });
                    (p, Some(reason))
                }
            };
            let stop = pred.is_stop();
            s.preds.push(pred);
            s.log.push(s.states.log_entry(key.next_step()));
            write_step(&job, &s)?;
            status.steps = s.preds.len();
            writer::record(&mut status.written_by, &me);
            // True at every moment, a paused live run included.
            write_status(&job, &status)?;
            send(EpisodeEvent::StepDone {
                id: ep.id,
                prediction: Box::new(s.preds[s.preds.len() - 1].clone()),
                log: Box::new(s.log[s.log.len() - 1].clone()),
                tokens: s.tokens[s.tokens.len() - 1].clone(),
                retries: step_retries,
            });
            if let Some(reason) = failed {
                status.status = Status::Failed;
                status.reason = Some(reason);
                break;
            }
            stops += stop as usize;
            if stops >= opts.max_stops {
                status.status = Status::Finished;
                break;
            }
            if opts.early_exit && verdict_fixed(&ep, &s.preds, &opts.params) {
                status.status = Status::EarlyExit;
                if job.policy.calls_model() {
                    status.calls_saved = keys.len() - (i + 1);
                }
                break;
            }
        }
        if let Some(h) = next {
            h.abort();
        }
    }
    if status.status == Status::Running
        && (finished_already || s.preds.len() >= keys.len())
        && !cancel.is_cancelled()
    {
        status.status = if opts.early_exit && s.preds.len() < keys.len() && stops < opts.max_stops {
            Status::EarlyExit
        } else {
            Status::Finished
        };
    }
    if status.status == Status::Running && cancel.is_cancelled() {
        status.status = Status::Stopped;
    }
    write_status(&job, &status)?;
    send(EpisodeEvent::Finished {
        id: ep.id,
        status: Box::new(status.clone()),
    });
    Ok(status)
}

/// Whether an error will repeat on every episode of the endpoint.
fn is_fatal(e: &anyhow::Error) -> bool {
    e.downcast_ref::<super::vlm::ChatError>()
        .is_some_and(super::vlm::ChatError::is_fatal)
}

/// A token channel for one step that forwards into the event sink, tagged with the
/// episode and step.
fn token_forwarder(
    events: Option<&EventSink>,
    id: EpisodeId,
    key: TimeKey,
) -> (
    Option<super::vlm::TokenSink>,
    Option<tokio::task::JoinHandle<()>>,
) {
    let Some(ev) = events.cloned() else {
        return (None, None);
    };
    let (tx, mut rx) = mpsc::unbounded_channel::<Token>();
    let h = tokio::spawn(async move {
        while let Some(token) = rx.recv().await {
            let _ = ev.send(EpisodeEvent::Token { id, key, token });
        }
    });
    (Some(tx), Some(h))
}
