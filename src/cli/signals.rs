//! The signals that end a command as Ctrl-C or `q` would, so that a job a cluster stops
//! (Slurm sends SIGTERM, then SIGKILL after `KillWait`, 30 s by default) releases its
//! locks, records its episodes as stopped and says how to go on, instead of dying where it
//! stands.
//!
//! One [`Watch`] listens for the whole command, from its first step: a signal that comes
//! between two phases (while the plan is checked, after the depth was estimated ahead) is
//! not lost, and the next phase sees it and ends at once. Each phase says what a signal
//! does to it ([`Watch::on_stop`]): estimating depth stops after the frame in flight, a
//! headless run abandons the step in flight, the viewer closes as `q` closes it.

use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};
use std::sync::{Arc, Mutex};

use anyhow::Context;

use agrivln_tui::AppEvent;

/// SIGINT (Ctrl-C), SIGTERM (`scancel`, a time limit, preemption, requeueing) and SIGHUP
/// (the terminal or the session went away).
struct StopSignals {
    term: tokio::signal::unix::Signal,
    hup: tokio::signal::unix::Signal,
}

impl StopSignals {
    fn new() -> anyhow::Result<StopSignals> {
        use tokio::signal::unix::{SignalKind, signal};
        Ok(StopSignals {
            term: signal(SignalKind::terminate()).context("cannot handle SIGTERM")?,
            hup: signal(SignalKind::hangup()).context("cannot handle SIGHUP")?,
        })
    }

    /// The next one: how to say it, and the conventional exit status (128 + its number).
    async fn next(&mut self) -> (&'static str, u8) {
        tokio::select! {
            r = tokio::signal::ctrl_c() => {
                if r.is_err() {
                    std::future::pending::<()>().await;
                }
                ("interrupted (Ctrl-C)", 130)
            }
            _ = self.term.recv() => ("SIGTERM (scancel, a time limit or preemption)", 143),
            _ = self.hup.recv() => ("SIGHUP (the terminal or session closed)", 129),
        }
    }
}

type OnStop = Box<dyn Fn(&'static str, u8) + Send>;

/// The command's signal watcher: the first signal is recorded and handed to the phase
/// running; a second one exits at once.
pub struct Watch {
    code: Arc<AtomicU8>,
    flag: Arc<AtomicBool>,
    stopped: tokio::sync::watch::Receiver<u8>,
    on_stop: Arc<Mutex<OnStop>>,
}

impl Watch {
    /// Starts listening on a thread of its own (the work may be async or not).
    pub(crate) fn start() -> anyhow::Result<Watch> {
        let code = Arc::new(AtomicU8::new(0));
        let flag = Arc::new(AtomicBool::new(false));
        let (tx, stopped) = tokio::sync::watch::channel(0u8);
        let on_stop: Arc<Mutex<OnStop>> = Arc::new(Mutex::new(Box::new(|what, _| {
            agrivln_core::say!("\n{what}: stopping (a second signal quits at once)")
        })));
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .context("cannot start the signal watcher")?;
        // Registered here, before the command goes on: from now on no signal kills it
        // unannounced.
        let mut signals = rt.block_on(async { StopSignals::new() })?;
        let (c, f, hook) = (code.clone(), flag.clone(), on_stop.clone());
        std::thread::Builder::new()
            .name("signals".into())
            .spawn(move || {
                rt.block_on(async move {
                    let (what, first) = signals.next().await;
                    c.store(first, Ordering::SeqCst);
                    f.store(true, Ordering::SeqCst);
                    (hook.lock().unwrap_or_else(|p| p.into_inner()))(what, first);
                    let _ = tx.send(first);
                    let (_, again) = signals.next().await;
                    std::process::exit(again.into());
                });
            })
            .context("cannot start the signal watcher")?;
        Ok(Watch {
            code,
            flag,
            stopped,
            on_stop,
        })
    }

    /// What the first signal does from now on, besides being recorded: it is told how to
    /// say the signal and the exit status it gives.
    pub(crate) fn on_stop(&self, f: impl Fn(&'static str, u8) + Send + 'static) {
        *self.on_stop.lock().unwrap_or_else(|p| p.into_inner()) = Box::new(f);
    }

    /// The exit status of the signal that stopped the command, if one came.
    pub(crate) fn stopped_by(&self) -> Option<u8> {
        match self.code.load(Ordering::SeqCst) {
            0 => None,
            c => Some(c),
        }
    }

    /// A flag for work that is not async, set by the first signal.
    pub(crate) fn flag(&self) -> Arc<AtomicBool> {
        self.flag.clone()
    }

    /// Resolves once a signal came (at once if one already did), with its exit status.
    pub(crate) fn stopped(&self) -> impl std::future::Future<Output = u8> + Send + 'static {
        let mut rx = self.stopped.clone();
        async move {
            let code = rx.wait_for(|c| *c != 0).await.map(|c| *c);
            match code {
                Ok(c) => c,
                Err(_) => std::future::pending().await,
            }
        }
    }

    /// Sends the first signal to the viewer as [`AppEvent::Stop`]: its terminal is in raw
    /// mode (Ctrl-C reaches it as a key, not as SIGINT), so it closes as `q` closes it, the
    /// terminal is restored and a live run is stopped like `x`.
    pub(crate) fn forward_to_viewer(&self, tx: std::sync::mpsc::Sender<AppEvent>) {
        self.on_stop(move |what, code| {
            let _ = tx.send(AppEvent::Stop(what, code));
        });
    }
}
