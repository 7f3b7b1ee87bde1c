//! Object marks made with the cursor, in the episode view and in annotation mode alike: cells
//! are added to a mark, then the object is named and the mark saved where `agrivln marks`
//! keeps them (crates/claims/src/marks.rs), so `agrivln misalign`, the figures and this
//! viewer's own claims check the claims about that object on this frame. The marks already
//! saved are read once per episode (and after each change), never while drawing.

use std::collections::BTreeSet;

use agrivln_claims::marks::{EpisodeMarks, Mark, Marker, default_folder};
use agrivln_core::episode::{EpisodeId, TimeKey};

use super::App;
use crate::action::{Action, Command};
use crate::images;
use crate::keymap::Context;
use crate::mode::MarkDraft;

/// The saved marks of one episode as last read: none read yet is an empty file; a file that
/// could not be read is its sentence.
pub(crate) type SavedMarks = (EpisodeId, Result<EpisodeMarks, String>);

/// The ending of a counted noun: `""` for one, `"s"` otherwise.
fn plural(n: usize) -> &'static str {
    if n == 1 { "" } else { "s" }
}

impl App {
    fn draft(&mut self) -> Option<&mut Option<MarkDraft>> {
        self.mode.marking_mut().map(|(_, mark)| mark)
    }

    /// Puts the cursor on `cell`, or takes it off (`None`), dropping a mark being made.
    pub(super) fn set_cursor(&mut self, cell: Option<(usize, usize)>) {
        if let Some((cursor, mark)) = self.mode.marking_mut() {
            *cursor = cell;
            if cell.is_none() && mark.take().is_some() {
                self.status = Some("object mark dropped".into());
            }
        }
    }

    /// The cursor's commands, the same in the episode view and in annotation mode; false
    /// for any other command.
    pub(super) fn cursor_command(&mut self, c: Command) -> bool {
        let (cols, rows) = self.matrix_shape();
        match c {
            Command::Cursor => {
                let next = match self.cursor() {
                    Some(_) => None,
                    None => Some((cols / 2, rows / 2)),
                };
                self.set_cursor(next);
            }
            Command::CursorLeft
            | Command::CursorRight
            | Command::CursorUp
            | Command::CursorDown => {
                if let Some((x, y)) = self.cursor() {
                    self.set_cursor(Some(match c {
                        Command::CursorLeft => (x.saturating_sub(1), y),
                        Command::CursorRight => ((x + 1).min(cols.saturating_sub(1)), y),
                        Command::CursorUp => (x, y.saturating_sub(1)),
                        _ => (x, (y + 1).min(rows.saturating_sub(1))),
                    }));
                }
            }
            Command::MarkCell => self.toggle_mark_cell(),
            Command::MarkObject => self.start_naming(),
            Command::Unmark => self.unmark(),
            _ => return false,
        }
        true
    }

    /// Back while marking: drops the mark being made first, then takes the cursor off;
    /// false when neither is on.
    pub(super) fn cursor_back(&mut self) -> bool {
        let Some((cursor, mark)) = self.mode.marking_mut() else {
            return false;
        };
        if mark.take().is_some() {
            self.status = Some("object mark dropped".into());
        } else if cursor.take().is_none() {
            return false;
        }
        true
    }

    /// Adds the cursor's cell to the mark being made, or takes it out.
    fn toggle_mark_cell(&mut self) {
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
        let enter = self.keys.describe(Context::Cursor, Command::MarkObject);
        self.status = Some(match n {
            0 => "object mark empty".into(),
            n => format!("{n} cell{} marked; {enter} names the object", plural(n)),
        });
    }

    /// Starts typing the object's name (the cursor's cell is the mark when none is yet).
    fn start_naming(&mut self) {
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

    /// Who marks: the annotator by name while annotating, else a person unnamed.
    fn marker(&self) -> Marker {
        match self.mode.annotation() {
            Some(a) => Marker::Annotator(a.session.annotator().to_string()),
            None => Marker::Human,
        }
    }

    /// The marks folder of the episode in view, with its id.
    fn marks_folder(&self) -> Option<(EpisodeId, std::path::PathBuf)> {
        let ep = self.episode()?;
        Some((ep.id, default_folder(&ep.dir)))
    }

    /// Writes the mark of `name` on `cells` (`(col, row)`) at the current step, and has the
    /// episode's claims read again.
    fn save_mark(&mut self, name: &str, cells: &BTreeSet<(usize, usize)>) {
        let key = self.key();
        let by = self.marker();
        let Some((id, folder)) = self.marks_folder() else {
            return;
        };
        // Marks stand in for label maps; where the episode has its own, they are what counts.
        let labelled = self.episode().is_some_and(|ep| ep.is_synthetic());
        let saved = EpisodeMarks::load(&folder, id).and_then(|m| {
            let mut m = m.unwrap_or_else(|| EpisodeMarks::new(id));
            m.put(Mark {
                time: key.to_string(),
                object: name.to_string(),
                target: false,
                cells: cells.iter().map(|&(c, r)| [r + 1, c + 1]).collect(),
                bbox: None,
                absent: false,
                by,
            });
            m.save(&folder)
        });
        match saved {
            Ok(path) => {
                if let Some(draft) = self.draft() {
                    *draft = None;
                }
                // The path last: on a narrow terminal it is what is cut.
                self.status = Some(format!(
                    "marked {name} on {} cell{} at {key}{}: {}",
                    cells.len(),
                    plural(cells.len()),
                    if labelled {
                        " (this episode has label maps, which misalign checks instead)"
                    } else {
                        ""
                    },
                    path.display(),
                ));
                self.marks_changed(id);
            }
            // Shown in place; the name stays, to try again or to cancel.
            Err(e) => self.status = Some(format!("mark not saved: {e}")),
        }
    }

    /// Removes the saved marks that cover the cursor's cell at the current step.
    fn unmark(&mut self) {
        let Some((c, r)) = self.cursor() else { return };
        let key = self.key();
        let names: Vec<String> = self
            .marks_here()
            .into_iter()
            .filter(|(_, cells)| cells.contains(&(c, r)))
            .map(|(name, _)| name.to_string())
            .collect();
        if names.is_empty() {
            self.status = Some(match self.marks_problem() {
                Some(e) => format!("marks not read: {e}"),
                None => format!("no saved mark on ({},{}) at {key}", r + 1, c + 1),
            });
            return;
        }
        let Some((id, folder)) = self.marks_folder() else {
            return;
        };
        // Read afresh: `agrivln marks` may have changed the file since it was shown.
        let removed = EpisodeMarks::load(&folder, id).and_then(|m| {
            let Some(mut m) = m else { return Ok(None) };
            for n in &names {
                m.remove(key, n);
            }
            m.save(&folder).map(Some)
        });
        self.status = Some(match removed {
            Ok(Some(path)) => format!(
                "removed the mark{} of {} at {key}: {}",
                plural(names.len()),
                names.join(", "),
                path.display()
            ),
            Ok(None) => format!("no marks file for {id} any more"),
            Err(e) => format!("mark not removed: {e}"),
        });
        self.marks_changed(id);
    }

    /// After a mark of episode `id` was written: the marks are read again for the screen
    /// and the episode's claims checked again.
    fn marks_changed(&mut self, id: EpisodeId) {
        self.saved_marks = None;
        let note = self.status.take();
        self.read_marks();
        // A read that fails right after a write says so after what was written.
        self.status = match (note, self.status.take()) {
            (Some(a), Some(b)) => Some(format!("{a}; {b}")),
            (a, b) => a.or(b),
        };
        for run in 0..self.runs.len() {
            self.claims.again(run, id);
        }
    }

    /// Reads the saved marks of the episode in view, unless they are read already; a file
    /// that cannot be read is one sentence in the status line, and nothing is shown of it.
    pub(super) fn read_marks(&mut self) {
        let Some((id, folder)) = self.marks_folder() else {
            return;
        };
        if self.saved_marks.as_ref().is_some_and(|(i, _)| *i == id) {
            return;
        }
        let read = match EpisodeMarks::load(&folder, id) {
            Ok(m) => Ok(m.unwrap_or_else(|| EpisodeMarks::new(id))),
            Err(e) => Err(e.to_string()),
        };
        if let Err(e) = &read {
            let note = format!("marks of {id} not read: {e}");
            self.status = Some(match self.status.take() {
                Some(s) => format!("{s}; {note}"),
                None => note,
            });
        }
        self.saved_marks = Some((id, read));
    }

    /// Why the saved marks of the episode in view are not shown, if they could not be read.
    pub(crate) fn marks_problem(&self) -> Option<&str> {
        let id = self.episode()?.id;
        match &self.saved_marks {
            Some((i, Err(e))) if *i == id => Some(e),
            _ => None,
        }
    }

    /// The saved marks of the current step, each object with the cells `(col, row)` it
    /// covers on the matrix on screen (a box: the cells whose sampled pixel is inside it).
    pub(crate) fn marks_here(&self) -> Vec<(&str, BTreeSet<(usize, usize)>)> {
        self.marks_at(self.key())
    }

    fn marks_at(&self, key: TimeKey) -> Vec<(&str, BTreeSet<(usize, usize)>)> {
        let Some(id) = self.episode().map(|e| e.id) else {
            return Vec::new();
        };
        let Some((i, Ok(marks))) = &self.saved_marks else {
            return Vec::new();
        };
        if *i != id {
            return Vec::new();
        }
        let (cols, rows) = self.matrix_shape();
        let (points, (w, h), _) = self.sample_points();
        let at = |r: usize, c: usize| {
            points
                .get(r)
                .and_then(|row| row.get(c))
                .map_or((f64::NAN, f64::NAN), |&(x, y)| {
                    (x as f64 / w.max(1) as f64, y as f64 / h.max(1) as f64)
                })
        };
        marks
            .at(key)
            .map(|m| {
                let cells = (0..rows)
                    .flat_map(|r| (0..cols).map(move |c| (r, c)))
                    .filter(|&(r, c)| m.covers(r, c, &at))
                    .map(|(r, c)| (c, r))
                    .collect();
                (m.object.as_str(), cells)
            })
            .collect()
    }

    /// The outlines of the object marks at step `key` for graphics-protocol images
    /// (halfblocks draw them as text instead): the saved ones, then the one being made.
    pub(crate) fn object_marks(&self, key: TimeKey) -> Vec<images::Mark> {
        let t = &self.theme;
        let saved = self
            .marks_at(key)
            .into_iter()
            .flat_map(|(_, cells)| cells)
            .map(|cell| (cell, t.ok));
        let draft = self
            .mode
            .mark()
            .filter(|_| key == self.key())
            .into_iter()
            .flat_map(|d| d.cells.iter().copied())
            .map(|cell| (cell, t.accent));
        saved
            .chain(draft)
            .filter_map(|((c, r), colour)| {
                Some(images::Mark {
                    outline: self.cell_outline(c, r)?,
                    rgb: crate::theme::rgb_of(colour, t.cursor_rgb()),
                })
            })
            .collect()
    }

    /// The object's name while it is typed, with the number of cells it marks.
    pub(crate) fn mark_naming(&self) -> Option<(&str, usize)> {
        let d = self.mode.mark()?;
        Some((d.naming.as_deref()?, d.cells.len()))
    }
}
