//! Object marks made in the episode view: with the cursor on, cells are added to a mark,
//! then the object is named and the mark saved where `agrivln marks` keeps them
//! (crates/claims/src/marks.rs), so `agrivln misalign`, the figures and this viewer's own
//! claims check the claims about that object on this frame.

use agrivln_claims::marks::{EpisodeMarks, Mark, Marker, default_folder};

use super::App;
use crate::action::Action;
use crate::mode::{MarkDraft, Mode};

impl App {
    fn draft(&mut self) -> Option<&mut Option<MarkDraft>> {
        match self.mode.base_mut() {
            Mode::Episode { mark, .. } => Some(mark),
            _ => None,
        }
    }

    /// Adds the cursor's cell to the mark being made, or takes it out.
    pub(super) fn toggle_mark_cell(&mut self) {
        let Some(cell) = self.cursor() else { return };
        let Some(draft) = self.draft() else { return };
        let d = draft.get_or_insert_with(MarkDraft::default);
        if !d.cells.remove(&cell) {
            d.cells.insert(cell);
        }
        let n = d.cells.len();
        if n == 0 {
            *draft = None;
        }
        let enter = self.keys.describe(
            crate::keymap::Context::Cursor,
            crate::action::Command::MarkObject,
        );
        self.status = Some(match n {
            0 => "object mark empty".into(),
            n => format!(
                "{n} cell{} marked; {enter} names the object",
                if n == 1 { "" } else { "s" }
            ),
        });
    }

    /// Starts typing the object's name (the cursor's cell is the mark when none is yet).
    pub(super) fn start_naming(&mut self) {
        let Some(cell) = self.cursor() else { return };
        if self.episode().is_none() {
            return;
        }
        let Some(draft) = self.draft() else { return };
        let d = draft.get_or_insert_with(MarkDraft::default);
        if d.cells.is_empty() {
            d.cells.insert(cell);
        }
        d.naming = Some(String::new());
        self.status = None;
    }

    /// A key while the object's name is typed.
    pub(super) fn update_naming(&mut self, a: Action) {
        let Some(Some(d)) = self.draft() else { return };
        let Some(text) = d.naming.as_mut() else {
            return;
        };
        match a {
            Action::Type(c) => text.push(c),
            Action::Erase => {
                text.pop();
            }
            Action::Cancel => {
                d.naming = None;
                self.status = Some("object not named; the marked cells are kept".into());
            }
            Action::Submit => {
                let name = text.trim().to_string();
                if name.is_empty() {
                    self.status = Some("an object mark needs a name (\"the crate\")".into());
                    return;
                }
                let cells = d.cells.clone();
                self.save_mark(&name, &cells);
            }
            _ => {}
        }
    }

    /// Writes the mark of `name` on `cells` (`(col, row)`) at the current step, and has the
    /// episode's claims read again.
    fn save_mark(&mut self, name: &str, cells: &std::collections::BTreeSet<(usize, usize)>) {
        let key = self.key();
        let Some(ep) = self.episode() else { return };
        let (id, folder) = (ep.id, default_folder(&ep.dir));
        // Marks stand in for label maps; where the episode has its own, they are what counts.
        let labelled = ep.info.raw.get("synth").is_some();
        let saved = EpisodeMarks::load(&folder, id).and_then(|m| {
            let mut m = m.unwrap_or_else(|| EpisodeMarks::new(id));
            m.put(Mark {
                time: key.to_string(),
                object: name.to_string(),
                target: false,
                cells: cells.iter().map(|&(c, r)| [r + 1, c + 1]).collect(),
                bbox: None,
                absent: false,
                by: Marker::Human,
            });
            m.save(&folder)
        });
        match saved {
            Ok(path) => {
                if let Some(draft) = self.draft() {
                    *draft = None;
                }
                self.status = Some(format!(
                    "marked {name} on {} cell{} at {key}: {}{}",
                    cells.len(),
                    if cells.len() == 1 { "" } else { "s" },
                    path.display(),
                    if labelled {
                        " (this episode has label maps, which misalign checks instead)"
                    } else {
                        ""
                    }
                ));
                for run in 0..self.runs.len() {
                    self.claims.again(run, id);
                }
            }
            // Shown in place; the name stays, to try again or to cancel.
            Err(e) => self.status = Some(format!("mark not saved: {e}")),
        }
    }

    /// The object's name while it is typed, with the number of cells it marks.
    pub(crate) fn mark_naming(&self) -> Option<(&str, usize)> {
        let d = self.mode.mark()?;
        Some((d.naming.as_deref()?, d.cells.len()))
    }
}
