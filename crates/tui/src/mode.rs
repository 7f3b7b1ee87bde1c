//! The viewer's modes as one enum: each variant holds the state only it has, so that
//! combinations that cannot happen (help over a search being typed, a cursor in the
//! browser, a note typed outside annotation) cannot be represented.

use super::annotation::Annotation;
use super::keymap::Context;

/// An overlay drawn over a mode, which keeps its state underneath.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Overlay {
    /// The key help.
    Help,
    /// The whole instruction of the episode in view (or selected).
    Instruction,
    /// The dashboard of the loaded runs (over the browser).
    Dashboard,
}

/// Which screen a mode shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Screen {
    /// The episode list.
    Browser,
    /// One episode.
    Episode,
    /// Annotation mode: one frame at a time, actions entered by hand.
    Annotate,
}

pub use super::marking::MarkDraft;

/// What the viewer is doing.
#[derive(Debug)]
pub enum Mode {
    /// The episode list; `typing` while the search line takes the keys.
    Browser {
        /// The search line is being typed.
        typing: bool,
    },
    /// One episode; the misalignment cursor on a matrix cell `(col, row)` when on, and an
    /// object mark being made with it.
    Episode {
        cursor: Option<(usize, usize)>,
        mark: Option<MarkDraft>,
    },
    /// Annotation (`agrivln annotate`): the session, a note while one is typed, and the
    /// cursor and object mark as in the episode view.
    Annotate(Box<Annotation>),
    /// An overlay over a mode.
    Overlay(Overlay, Box<Mode>),
}

impl Mode {
    /// The mode under any overlays.
    pub fn base(&self) -> &Mode {
        match self {
            Mode::Overlay(_, m) => m.base(),
            m => m,
        }
    }

    /// The mode under any overlays, to change.
    pub fn base_mut(&mut self) -> &mut Mode {
        match self {
            Mode::Overlay(_, m) => m.base_mut(),
            m => m,
        }
    }

    /// The overlay on top, if any.
    pub fn overlay(&self) -> Option<Overlay> {
        match self {
            Mode::Overlay(o, _) => Some(*o),
            _ => None,
        }
    }

    /// Whether `o` is open, on top or under another overlay.
    pub(crate) fn has_overlay(&self, o: Overlay) -> bool {
        match self {
            Mode::Overlay(p, m) => *p == o || m.has_overlay(o),
            _ => false,
        }
    }

    /// The screen drawn under the overlays.
    pub fn screen(&self) -> Screen {
        match self.base() {
            Mode::Browser { .. } => Screen::Browser,
            Mode::Episode { .. } => Screen::Episode,
            Mode::Annotate(_) => Screen::Annotate,
            Mode::Overlay(..) => unreachable!("base() peels overlays"),
        }
    }

    /// The misalignment cursor, in the episode view or annotation mode.
    pub fn cursor(&self) -> Option<(usize, usize)> {
        match self.base() {
            Mode::Episode { cursor, .. } => *cursor,
            Mode::Annotate(a) => a.cursor,
            _ => None,
        }
    }

    /// The object mark being made, in the episode view or annotation mode.
    pub fn mark(&self) -> Option<&MarkDraft> {
        match self.base() {
            Mode::Episode { mark, .. } => mark.as_ref(),
            Mode::Annotate(a) => a.mark.as_ref(),
            _ => None,
        }
    }

    /// The cursor and the object mark being made, to change (the episode view and
    /// annotation mode hold them alike, so marking is written once: `tui::app::marks`).
    pub(crate) fn marking_mut(&mut self) -> Option<super::marking::MarkingMut<'_>> {
        match self.base_mut() {
            Mode::Episode { cursor, mark } => Some((cursor, mark)),
            Mode::Annotate(a) => Some((&mut a.cursor, &mut a.mark)),
            _ => None,
        }
    }

    /// The annotation session, in annotation mode.
    pub fn annotation(&self) -> Option<&Annotation> {
        match self.base() {
            Mode::Annotate(a) => Some(a),
            _ => None,
        }
    }

    /// The annotation session, to change.
    pub fn annotation_mut(&mut self) -> Option<&mut Annotation> {
        match self.base_mut() {
            Mode::Annotate(a) => Some(a),
            _ => None,
        }
    }

    /// True while keys are text (the search line, a note), not commands.
    pub(crate) fn typing(&self) -> bool {
        match self {
            Mode::Browser { typing } => *typing,
            Mode::Annotate(a) => {
                a.typing.is_some() || a.mark.as_ref().is_some_and(|m| m.naming.is_some())
            }
            Mode::Episode {
                mark: Some(MarkDraft {
                    naming: Some(_), ..
                }),
                ..
            } => true,
            _ => false,
        }
    }

    /// The key map contexts a key is looked up in, most specific first.
    pub(crate) fn contexts(&self) -> Vec<Context> {
        let innermost = if self.has_overlay(Overlay::Dashboard) {
            Context::Dashboard
        } else {
            match self.base() {
                Mode::Browser { .. } => Context::Browser,
                Mode::Episode {
                    cursor: Some(_), ..
                } => Context::Cursor,
                Mode::Episode { cursor: None, .. } => Context::Episode,
                // The action keys stay looked up, so that the status line can say why they
                // wait (crates/tui/src/app/annotate.rs); the cursor's keys come first.
                Mode::Annotate(a) if a.cursor.is_some() => {
                    return Context::ANNOTATE_CURSOR.to_vec();
                }
                Mode::Annotate(_) => Context::Annotate,
                Mode::Overlay(..) => unreachable!("base() peels overlays"),
            }
        };
        innermost.stack().to_vec()
    }
}
