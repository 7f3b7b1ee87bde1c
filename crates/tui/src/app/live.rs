//! Live runs in the app: the runner's progress applied to the state (the thought streams
//! into its panel, each finished step joins the run and is re-scored), and `R`, `p`, `x`.

use std::path::PathBuf;
use std::sync::Arc;

use super::{App, LiveStep};
use crate::action::Command;
use crate::data::{RunData, RunEpisode, score};
use crate::event::LiveEvent;
use crate::live::{LiveRunner, LiveState, Started};
use crate::mode::Screen;
use agrivln_core::run::EpisodeRun;

impl App {
    /// Attaches a live runner: its run folder is shown as a run (read from disk when it
    /// exists, so a resumed run shows its earlier steps).
    pub fn attach_runner(&mut self, r: LiveRunner) {
        if !self.runs.iter().any(|x| x.name == r.name()) {
            let data = if r.out().is_dir() {
                RunData::load(r.out(), &self.episodes.loaded).ok()
            } else {
                None
            };
            self.runs.push(data.unwrap_or_else(|| RunData {
                name: r.name().to_string(),
                root: r.out().to_path_buf(),
                episodes: Default::default(),
                unknown: Vec::new(),
                written_by: Default::default(),
            }));
        }
        self.runner = Some(r);
        self.dirty = true;
    }

    /// `● live farm_1 (paused)` while a live run is in progress.
    pub(crate) fn live_badge(&self) -> Option<String> {
        let r = self.runner.as_ref()?;
        match r.state() {
            LiveState::Idle => None,
            LiveState::Running(ids) => {
                let what = match ids.as_slice() {
                    [one] => one.to_string(),
                    many => format!("{} episodes", many.len()),
                };
                Some(format!(
                    "● live {what}{}",
                    if r.paused() { " (paused)" } else { "" }
                ))
            }
        }
    }

    /// Starts, pauses or stops the live run.
    pub(super) fn live_key(&mut self, a: Command) {
        let target = match self.screen() {
            Screen::Episode => self.episode().cloned(),
            _ => self
                .browser_rows()
                .get(self.browser.selected)
                .and_then(|i| self.episodes.loaded.get(*i))
                .cloned(),
        };
        let on_episode = self.screen() == Screen::Episode;
        let Some(r) = self.runner.as_mut() else {
            self.status = Some(
                "no live runner: start the viewer with `agrivln run DATASET --method … --out RUN` (without --headless)"
                    .into(),
            );
            return;
        };
        self.status = Some(match a {
            Command::RunLive => match target {
                None => "no episode selected".into(),
                Some(ep) => {
                    let id = ep.id;
                    match r.start(vec![Arc::new(ep)]) {
                        Ok(Started::Now) => {
                            self.view.follow = on_episode;
                            format!("{}: running {id}", r.name())
                        }
                        Ok(Started::Queued) => {
                            format!("{}: {id} starts once the stop finishes", r.name())
                        }
                        Err(e) => e,
                    }
                }
            },
            Command::PauseLive if r.state() == LiveState::Idle => "nothing is running".into(),
            Command::PauseLive => {
                if r.toggle_pause() {
                    "paused after the step in flight".into()
                } else {
                    "resumed".into()
                }
            }
            Command::StopLive if r.state() == LiveState::Idle => "nothing is running".into(),
            _ => {
                r.stop();
                "stopping: the step in flight is dropped, nothing half-written".into()
            }
        });
        self.dirty = true;
    }

    pub(super) fn live(&mut self, l: LiveEvent) {
        match l {
            LiveEvent::Notice { message } => self.status = Some(message),
            LiveEvent::StepStarted { run, episode, key } => {
                if self.screen() == Screen::Episode && self.episode().map(|e| e.id) == Some(episode)
                {
                    if !self.view.steps.contains(&key) {
                        self.view.steps.push(key);
                        self.view.steps.sort();
                    }
                    let i = self.view.steps.iter().position(|k| *k == key).unwrap_or(0);
                    // Follow when asked to, or when the view was on the step just before.
                    if self.view.follow || self.view.step + 1 == i {
                        self.set_step(i);
                    }
                }
                self.live.insert(
                    (run, episode),
                    LiveStep {
                        key: Some(key),
                        text: String::new(),
                    },
                );
            }
            LiveEvent::Token { run, episode, text } => {
                self.live
                    .entry((run, episode))
                    .or_default()
                    .text
                    .push_str(&text);
            }
            LiveEvent::Idle { run, message } => {
                self.live.retain(|(r, _), _| *r != run);
                self.view.follow = false;
                self.status = Some(message);
                // R pressed while the run was stopping: start it now.
                let on_episode = self.screen() == Screen::Episode;
                if let Some(r) = self.runner.as_mut()
                    && let Some(ids) = r.on_idle()
                {
                    self.view.follow = on_episode;
                    let first = ids.first().map(ToString::to_string).unwrap_or_default();
                    self.status = Some(format!("{}: running {first}", r.name()));
                }
            }
            LiveEvent::StepFinished {
                run,
                episode,
                prediction,
                log,
                tokens,
            } => {
                self.live.remove(&(run.clone(), episode));
                let Some(ep) = self.episodes.loaded.iter().find(|e| e.id == episode) else {
                    return;
                };
                let idx = match self.runs.iter().position(|r| r.name == run) {
                    Some(i) => i,
                    None => {
                        self.runs.push(RunData {
                            name: run.clone(),
                            root: PathBuf::new(),
                            episodes: Default::default(),
                            unknown: Vec::new(),
                            written_by: Default::default(),
                        });
                        self.runs.len() - 1
                    }
                };
                let key = prediction.key();
                // The first step seen of an episode: read what is on disk (its subtask list,
                // earlier steps), so scores are what `eval` will see. Later steps come
                // complete in their events; the UI thread does no file work for them.
                let root = self.runs[idx].root.clone();
                let known = matches!(
                    self.runs[idx].episodes.get(&episode),
                    Some(RunEpisode::Loaded { .. })
                );
                if !known {
                    let dir = root.join(episode.to_string());
                    let run = (!root.as_os_str().is_empty())
                        .then(|| EpisodeRun::load(&dir).ok())
                        .flatten()
                        .unwrap_or_default();
                    // Written with the step, before its event: this process is named.
                    if !root.as_os_str().is_empty() {
                        self.runs[idx]
                            .written_by
                            .insert(episode, crate::data::writers(&dir));
                    }
                    let s = score(ep, &run);
                    self.runs[idx].episodes.insert(
                        episode,
                        RunEpisode::Loaded {
                            run: Box::new(run),
                            score: Box::new(s),
                        },
                    );
                }
                // The event's step replaces the same step read from disk.
                if let Some(RunEpisode::Loaded { run, score: s }) =
                    self.runs[idx].episodes.get_mut(&episode)
                {
                    let preds = run.predictions.get_or_insert_with(Vec::new);
                    preds.retain(|p| p.key().is_none() || p.key() != key);
                    preds.push(*prediction);
                    if let Some(l) = log {
                        let logs = run.log.get_or_insert_with(Vec::new);
                        logs.retain(|e| e.time != l.time);
                        logs.push(*l);
                    }
                    if let Some(t) = tokens {
                        let toks = run.tokens.get_or_insert_with(Vec::new);
                        toks.retain(|e| e.time != t.time);
                        toks.push(t);
                    }
                    **s = score(ep, run);
                }
                // The step is on disk before its event: its claims can be read now.
                self.claims.again(idx, episode);
                if let Some(k) = key
                    && self.episode().map(|e| e.id) == Some(episode)
                    && !self.view.steps.contains(&k)
                {
                    self.view.steps.push(k);
                    self.view.steps.sort();
                }
            }
        }
        self.dirty = true;
    }
}
