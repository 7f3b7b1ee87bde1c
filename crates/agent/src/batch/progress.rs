//! Progress of a batch: a bar on a terminal (episodes, steps/s, tokens, retries, errors),
//! plain lines otherwise.

use std::io::IsTerminal;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::EpisodeEvent;
use agrivln_core::run::status::Status;

/// Running totals, updated from the loop's events.
#[derive(Debug, Default, Clone)]
pub struct Totals {
    /// Episodes ended (any status).
    pub episodes: usize,
    /// Steps written.
    pub steps: u64,
    pub prompt_tokens: u64,
    pub completion_tokens: u64,
    /// Requests re-sent.
    pub retries: u64,
    /// Episodes failed.
    pub errors: usize,
    /// Model calls skipped by early exit.
    pub calls_saved: u64,
}

/// Shows progress.
pub struct Progress {
    bar: Option<ProgressBar>,
    total: usize,
    started: Instant,
    pub totals: Totals,
    /// Tokens of each episode in flight (prompt, completion), so the line an episode ends
    /// with gives its own count beside the run's totals.
    per_episode: std::collections::HashMap<agrivln_core::episode::EpisodeId, (u64, u64)>,
}

impl Progress {
    /// A bar on a terminal stderr, plain lines otherwise (or nothing when `quiet`).
    pub fn new(total: usize, quiet: bool) -> Self {
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let b = ProgressBar::with_draw_target(Some(total as u64), ProgressDrawTarget::stderr());
            b.set_style(
                ProgressStyle::with_template("{bar:30.cyan/blue} {pos}/{len} episodes  {msg}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            b
        });
        Progress {
            bar,
            total,
            started: Instant::now(),
            totals: Totals::default(),
            per_episode: Default::default(),
        }
    }

    fn rate(&self) -> f64 {
        self.totals.steps as f64 / self.started.elapsed().as_secs_f64().max(1e-9)
    }

    fn message(&self) -> String {
        let t = &self.totals;
        format!(
            "{:.1} steps/s · tokens {}/{} · retries {} · errors {}",
            self.rate(),
            t.prompt_tokens,
            t.completion_tokens,
            t.retries,
            t.errors
        )
    }

    /// Takes one event.
    pub fn on(&mut self, e: &EpisodeEvent, quiet: bool) {
        match e {
            EpisodeEvent::StepDone {
                id,
                tokens,
                retries,
                ..
            } => {
                let (p, c) = (
                    tokens.token_prompt.unwrap_or(0),
                    tokens.token_completion.unwrap_or(0),
                );
                self.totals.steps += 1;
                self.totals.prompt_tokens += p;
                self.totals.completion_tokens += c;
                let mine = self.per_episode.entry(*id).or_default();
                mine.0 += p;
                mine.1 += c;
                self.totals.retries += *retries as u64;
                if let Some(b) = &self.bar {
                    b.set_message(self.message());
                }
            }
            EpisodeEvent::Finished { id, status } => {
                let (p, c) = self.per_episode.remove(id).unwrap_or_default();
                if matches!(status.status, Status::Running | Status::Stopped) {
                    return; // interrupted; not counted as ended
                }
                self.totals.episodes += 1;
                self.totals.calls_saved += status.calls_saved as u64;
                if status.status == Status::Failed {
                    self.totals.errors += 1;
                    // Failed before its first step (no subtask list): no StepDone carried
                    // the retries of that request.
                    if status.calls == 0 {
                        self.totals.retries += status.retries;
                    }
                }
                let what = match status.status {
                    Status::Failed => format!(
                        "failed: {}",
                        status.reason.as_deref().unwrap_or("unknown reason")
                    ),
                    Status::EarlyExit => format!(
                        "verdict fixed after {} steps ({} calls saved)",
                        status.steps, status.calls_saved
                    ),
                    _ => format!("{} steps", status.steps),
                };
                match &self.bar {
                    Some(b) => {
                        b.inc(1);
                        b.set_message(self.message());
                        if status.status == Status::Failed {
                            // The reason quotes the model's error text; the bar
                            // bypasses `say!`, which would make it visible.
                            b.println(agrivln_core::text::visible(&format!("{id}: {what}")));
                        }
                    }
                    // The episode's own tokens (those of the steps run now), then the run's.
                    None if !quiet => agrivln_core::say!(
                        "[{}/{}] {id}: {what}, tokens {p}/{c} · run so far: {}",
                        self.totals.episodes,
                        self.total,
                        self.message()
                    ),
                    None => {}
                }
            }
            _ => {}
        }
    }

    /// Removes the bar.
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}
