//! Annotation mode (`agrivln annotate`): the viewer's panels and key map over an
//! [`annotate::Session`](crate::annotate::Session). Keys become session calls; after each
//! one the view is moved to the session's episode and time, so the frame panel, the image
//! prefetch and (with `--reveal`) the timeline show exactly what is being annotated.

use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};

use super::action::Action;
use super::app::{App, Screen};
use super::data::{RunData, RunEpisode, score};
use super::layout::Panel;
use crate::annotate::{Outcome, Session};
use crate::episode::Action as Move;

/// The annotation state the app holds.
#[derive(Debug)]
pub struct Annotation {
    /// The session: steps, undo, autosave, resume.
    pub session: Session,
    /// Show the depth map beside the frame.
    pub show_depth: bool,
    /// Show the ground truth (timeline against the labels, metrics).
    pub reveal: bool,
    /// A note being typed (`t`), `None` otherwise.
    pub typing: Option<String>,
}

impl Annotation {
    /// Annotation over `session`, showing depth and ground truth as asked.
    pub fn new(session: Session, show_depth: bool, reveal: bool) -> Annotation {
        Annotation {
            session,
            show_depth,
            reveal,
            typing: None,
        }
    }
}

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
            }];
        } else {
            // Nothing the annotator should not see: no model or label outcome.
            self.runs.clear();
        }
        self.annotation = Some(a);
        self.screen = Screen::Annotate;
        self.view.run = 0;
        self.sync_annotation();
    }

    /// Types into the note being written; Enter keeps it for the next action, Esc drops it.
    pub(super) fn type_note(&mut self, key: KeyEvent) {
        if key.modifiers.contains(KeyModifiers::CONTROL) && key.code == KeyCode::Char('c') {
            // Ctrl-C quits from anywhere; the note was not kept yet, the steps are saved.
            self.quit = true;
            return;
        }
        let Some(an) = self.annotation.as_mut() else {
            return;
        };
        let Some(text) = an.typing.as_mut() else {
            return;
        };
        match key.code {
            KeyCode::Char(c) => text.push(c),
            KeyCode::Backspace => {
                text.pop();
            }
            KeyCode::Enter => {
                let t = std::mem::take(text);
                an.session.set_thought(&t);
                an.typing = None;
                self.status = Some(if t.trim().is_empty() {
                    "note cleared".into()
                } else {
                    "note kept for the next action".into()
                });
            }
            KeyCode::Esc => {
                an.typing = None;
                self.status = Some("note not changed".into());
            }
            _ => {}
        }
        self.dirty = true;
    }

    /// True while a note is being typed (keys are text then, not actions).
    pub fn typing_note(&self) -> bool {
        self.annotation.as_ref().is_some_and(|a| a.typing.is_some())
    }

    /// Esc in annotation mode: cancels a pending STOP, else leaves the zoom.
    pub(super) fn annotate_back(&mut self) {
        if !self.cancel_pending_stop() {
            self.view.zoom = None;
        }
    }

    /// Takes back a pending STOP (a STOP ends the episode, so it must never happen by a
    /// slip); returns whether one was pending.
    pub(super) fn cancel_pending_stop(&mut self) -> bool {
        let Some(an) = self.annotation.as_mut() else {
            return false;
        };
        if !an.session.confirming_stop() {
            return false;
        }
        an.session.cancel_stop();
        self.status = Some("STOP cancelled".into());
        self.dirty = true;
        true
    }

    /// Applies an action in annotation mode.
    pub(super) fn update_annotate(&mut self, a: Action) {
        if a != Action::Confirm && self.cancel_pending_stop() {
            return;
        }
        let Some(an) = self.annotation.as_mut() else {
            return;
        };
        let s = &mut an.session;
        let r = match a {
            Action::Forward => s.act(Move::Forward),
            Action::LeftRotate => s.act(Move::LeftRotate),
            Action::RightRotate => s.act(Move::RightRotate),
            Action::Stop => s.act(Move::Stop),
            Action::Confirm => s.confirm_stop(),
            Action::Undo => s.undo(),
            Action::Thought => {
                if s.current().is_some() {
                    an.typing = Some(s.draft_thought().unwrap_or_default().to_string());
                }
                return;
            }
            Action::Zoom => {
                self.view.zoom = match self.view.zoom {
                    None => Some(Panel::Frame),
                    Some(_) => None,
                };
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
            Ok(Outcome::Nothing) if a == Action::Undo => Some("nothing to undo".into()),
            Ok(_) => None,
            Err(e) => Some(format!("not saved: {e}")),
        };
        self.sync_annotation();
    }

    /// Moves the view to the session's episode and time (and refreshes the revealed run).
    fn sync_annotation(&mut self) {
        self.dirty = true;
        let Some(an) = &self.annotation else { return };
        let Some(ep) = an.session.current() else {
            return;
        };
        let (id, n) = (ep.id, an.session.steps().len());
        let Some(i) = self.episodes.loaded.iter().position(|e| e.id == id) else {
            return;
        };
        if self.view.episode != i || self.view.steps.is_empty() {
            self.view.episode = i;
            self.view.steps = self.episodes.loaded[i].step_keys();
            self.view.cursor = None;
        }
        if an.reveal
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
        self.set_step(n);
    }
}
