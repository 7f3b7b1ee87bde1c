//! Annotation mode's changes: keys become session calls; after each one the view is moved
//! to the session's episode and time, so the frame panel, the image prefetch and (with
//! `--reveal`) the timeline show exactly what is being annotated.

use super::App;
use crate::action::{Action, Command};
use crate::annotation::Annotation;
use crate::data::{RunData, RunEpisode, score};
use crate::layout::Panel;
use crate::mode::Mode;
use agrivln_agent::annotate::Outcome;
use agrivln_core::episode::Action as Move;

impl App {
    /// Switches the app to annotation mode on `a`'s session.
    pub fn start_annotation(&mut self, a: Annotation) {
        if a.reveal {
            let out = a.session.out().to_path_buf();
            self.runs = vec![RunData {
                name: out
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_else(|| "annotation".into()),
                root: out,
                episodes: Default::default(),
                unknown: Vec::new(),
                written_by: Default::default(),
            }];
        } else {
            // Nothing the annotator should not see: no model or label outcome.
            self.runs.clear();
        }
        self.mode = Mode::Annotate(Box::new(a));
        self.view.run = 0;
        self.sync_annotation();
    }

    /// Applies an action in annotation mode.
    pub(super) fn update_annotate(&mut self, a: Action) {
        let Mode::Annotate(an) = &mut self.mode else {
            return;
        };
        if let Some(text) = an.typing.as_mut() {
            match a {
                Action::Type(c) => text.push(c),
                Action::Erase => {
                    text.pop();
                }
                Action::Submit => {
                    let t = std::mem::take(text);
                    an.session.set_thought(&t);
                    an.typing = None;
                    self.status = Some(if t.trim().is_empty() {
                        "note cleared".into()
                    } else {
                        "note kept for the next action".into()
                    });
                }
                Action::Cancel => {
                    an.typing = None;
                    self.status = Some("note not changed".into());
                }
                _ => {}
            }
            return;
        }
        if a == Action::CancelStop {
            an.session.cancel_stop();
            self.status = Some("STOP cancelled".into());
            return;
        }
        if self.mode.typing() {
            return self.update_naming(a);
        }
        let Action::Command(c) = a else { return };
        let done = self
            .mode
            .annotation()
            .is_some_and(|an| an.session.current().is_none());
        // Once every episode is done there is no frame to mark.
        if !done && self.cursor_command(c) {
            return;
        }
        if self.cursor().is_some() {
            // Marking is on one frame: no action may move the annotation on under it.
            match c {
                Command::Back => {
                    self.cursor_back();
                }
                Command::Zoom => self.toggle_zoom(),
                _ => {
                    self.status = Some(format!(
                        "marking objects: {} takes the cursor off before actions are entered",
                        self.keys
                            .describe_live(&self.mode.contexts(), Command::Back)
                    ))
                }
            }
            return;
        }
        let Mode::Annotate(an) = &mut self.mode else {
            return;
        };
        let s = &mut an.session;
        let r = match c {
            Command::Forward => s.act(Move::Forward),
            Command::LeftRotate => s.act(Move::LeftRotate),
            Command::RightRotate => s.act(Move::RightRotate),
            Command::Stop => s.act(Move::Stop),
            Command::Confirm => s.confirm_stop(),
            Command::Undo => s.undo(),
            Command::Thought => {
                if s.current().is_some() {
                    an.typing = Some(s.draft_thought().unwrap_or_default().to_string());
                }
                return;
            }
            Command::Zoom => {
                self.toggle_zoom();
                return;
            }
            Command::Back => {
                self.view.zoom = None;
                return;
            }
            _ => return,
        };
        let finished = s.current().is_none();
        self.status = match r {
            Ok(Outcome::EpisodeDone) => s
                .current()
                .map(|e| format!("episode saved; next: {}", e.id)),
            Ok(Outcome::AllDone) if finished => Some("every episode is annotated".into()),
            Ok(Outcome::Nothing) if c == Command::Undo => Some("nothing to undo".into()),
            Ok(_) => None,
            Err(e) => Some(format!("not saved: {e}")),
        };
        self.sync_annotation();
    }

    /// Zooms the frame to the whole body, or back.
    fn toggle_zoom(&mut self) {
        self.view.zoom = match self.view.zoom {
            None => Some(Panel::Frame),
            Some(_) => None,
        };
    }

    /// Moves the view to the session's episode and time (and refreshes the revealed run).
    fn sync_annotation(&mut self) {
        self.dirty = true;
        let Some(an) = self.mode.annotation() else {
            return;
        };
        let Some(ep) = an.session.current() else {
            return;
        };
        let (id, n, reveal) = (ep.id, an.session.steps().len(), an.reveal);
        let Some(i) = self.episodes.loaded.iter().position(|e| e.id == id) else {
            return;
        };
        if self.view.episode != i || self.view.steps.is_empty() {
            self.view.episode = i;
            self.view.steps = self.episodes.loaded[i].step_keys();
        }
        if reveal
            && let Some(run) = an.session.episode_run()
            && let Some(r) = self.runs.first_mut()
        {
            // The session holds exactly what it saved: no need to read it back.
            let s = score(&self.episodes.loaded[i], &run);
            r.episodes.insert(
                id,
                RunEpisode::Loaded {
                    run: Box::new(run),
                    score: Box::new(s),
                },
            );
        }
        self.read_marks();
        self.set_step(n);
    }
}
