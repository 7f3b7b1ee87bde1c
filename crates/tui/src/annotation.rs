//! Annotation mode's state (`agrivln annotate`): the
//! [`annotate::Session`](agrivln_agent::annotate::Session) and what the screen shows of it. Its
//! changes are in `tui::app::annotate`.

use super::marking::MarkDraft;
use agrivln_agent::annotate::Session;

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
    pub(crate) typing: Option<String>,
    /// The cursor on a matrix cell `(col, row)` of the frame, while objects are marked
    /// (the action keys wait until it is off).
    pub(crate) cursor: Option<(usize, usize)>,
    /// The object mark being made with the cursor.
    pub(crate) mark: Option<MarkDraft>,
}

impl Annotation {
    /// Annotation over `session`, showing depth and ground truth as asked.
    pub fn new(session: Session, show_depth: bool, reveal: bool) -> Annotation {
        Annotation {
            session,
            show_depth,
            reveal,
            typing: None,
            cursor: None,
            mark: None,
        }
    }
}
