//! An object mark being made with the cursor, in the episode view and in annotation mode
//! alike (its changes are in `tui::app::marks`); apart from `mode` so that the annotation
//! state can hold one without depending on the modes.

use std::collections::BTreeSet;

/// An object mark being made on the matrix: the cells so far, `(col, row)`, and the
/// object's name while it is typed.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MarkDraft {
    pub cells: BTreeSet<(usize, usize)>,
    /// The name typed so far, once the cells are done.
    pub naming: Option<String>,
}

/// The cursor on a matrix cell `(col, row)` and the mark being made, to change: what the
/// episode view and annotation mode both hold.
pub(crate) type MarkingMut<'a> = (&'a mut Option<(usize, usize)>, &'a mut Option<MarkDraft>);
