//! The events the main loop waits on, all through one channel: terminal input, finished
//! image and depth work, playback ticks, and (for live runs) the runner's progress.

use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender, channel};
use std::thread;

use ratatui::crossterm::event::{self, Event};

use super::images::{Sink, WorkResult};
use agrivln_core::episode::{EpisodeId, TimeKey};
use agrivln_core::run::{LogEntry, Prediction, TokenEntry};

/// Everything that can wake the main loop.
#[derive(Debug)]
pub enum AppEvent {
    /// A key, mouse or resize event from the terminal.
    Input(Event),
    /// An image or a depth array is ready (or failed: the message is shown in place).
    Work(WorkResult),
    /// The background scorer has a run's verdict on an episode.
    Scored(super::data::Scored),
    /// Playback: time to show the next frame.
    Tick,
    /// Progress of a live run (fed by the runner).
    Live(LiveEvent),
    /// Claims analysed, or a label map read (`tui::claims_view`).
    Claims(super::claims_view::ClaimsEvent),
    /// A signal that ends the viewer as `q` does (SIGTERM from `scancel` or a time limit,
    /// SIGHUP when the terminal goes): how to say it, and the exit status it gives.
    Stop(&'static str, u8),
}

/// What a runner reports while it works on an episode; the viewer shows the thought as it
/// streams and appends the prediction when the step is done.
#[derive(Debug, Clone, PartialEq)]
pub enum LiveEvent {
    /// A warning from the run (shown in the status line rather than over the screen).
    Notice {
        /// The sentence.
        message: String,
    },
    /// The runner started the step at `key` of `episode` in run `run`.
    StepStarted {
        /// The run's folder name.
        run: String,
        episode: EpisodeId,
        /// The step.
        key: TimeKey,
    },
    /// More reply text for the step in progress.
    Token {
        /// The run's folder name.
        run: String,
        episode: EpisodeId,
        /// The text to append.
        text: String,
    },
    /// The step finished with this prediction.
    StepFinished {
        /// The run's folder name.
        run: String,
        episode: EpisodeId,
        /// The parsed prediction, as written to predict.json.
        prediction: Box<Prediction>,
        /// The log entry written with it (subtask states from the next step on).
        log: Option<Box<LogEntry>>,
        /// Its token counts, when the run records them.
        tokens: Option<TokenEntry>,
    },
    /// The run ended (finished, stopped or failed), with one line saying how.
    Idle {
        /// The run's folder name.
        run: String,
        /// What happened.
        message: String,
    },
}

/// A new event channel.
pub fn channel_pair() -> (Sender<AppEvent>, Receiver<AppEvent>) {
    channel()
}

/// A sink that hands the image workers' results to the app's channel.
pub fn work_sink(tx: Sender<AppEvent>) -> Sink {
    let tx = std::sync::Mutex::new(tx);
    Arc::new(move |r| {
        tx.lock()
            .map(|t| t.send(AppEvent::Work(r)).is_ok())
            .unwrap_or(false)
    })
}

/// Starts the thread that forwards terminal input into the channel. It ends when the
/// receiver is gone or the terminal stops answering.
pub fn spawn_input(tx: Sender<AppEvent>) {
    thread::Builder::new()
        .name("agrivln-input".into())
        .spawn(move || {
            while let Ok(ev) = event::read() {
                if tx.send(AppEvent::Input(ev)).is_err() {
                    break;
                }
            }
        })
        .expect("spawn input thread");
}
