//! Object marks: where a named object is on a frame, said by a person (`agrivln marks add`)
//! or by a grounding model, for the episodes that have no label maps (the real A2A ones).
//! The finder checks a claim's object against them as it does against a label map.
//!
//! One file per episode, `{marks folder}/{episode}.json`, beside the dataset and never in
//! its A2A files (the default folder is the dataset's hidden `.agrivln-marks`). Cells are
//! written (row,col) counted from 1, as every output writes them; a box is given in
//! fractions of the frame's width and height (`[x0, y0, x1, y1]`), so it holds at any
//! resolution and means the cells whose sampled pixel lies inside it. A mark lists where
//! its object is in that frame: a claim about the object that cites none of its cells is
//! a mismatch.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::truth::{FrameTruth, TrueObject, class_of};
use agrivln_core::episode::{EpisodeId, TimeKey};
use agrivln_core::fsio::{self, FileError};

/// The value of `format` in a marks file.
pub const FORMAT: &str = "agrivln-marks/1";

/// The marks folder used when none is given: hidden, so the dataset reads as before.
pub const DEFAULT_FOLDER: &str = ".agrivln-marks";

/// The marks folder of the dataset holding the episode folder `episode_dir` when none is
/// given: `{dataset}/.agrivln-marks`, beside the episodes.
pub fn default_folder(episode_dir: &Path) -> PathBuf {
    episode_dir
        .parent()
        .unwrap_or(Path::new("."))
        .join(DEFAULT_FOLDER)
}

/// Marks beyond this many in one file are refused, so a damaged file cannot take memory.
const MAX_MARKS: usize = 100_000;

/// Who said where the object is.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Marker {
    /// A person, in `agrivln marks add` or the viewer.
    Human,
    /// A grounding model (its name as given, e.g. `ollama://qwen2.5vl:32b`).
    Grounder(String),
    /// A person by name: the annotator of `agrivln annotate`, who marked while annotating.
    Annotator(String),
}

impl Marker {
    /// Who marked, as `marks list` prints it: `human`, `human ana`, or the model's name.
    pub fn who(&self) -> String {
        match self {
            Marker::Human => "human".into(),
            Marker::Annotator(n) => format!("human {n}"),
            Marker::Grounder(g) => g.clone(),
        }
    }
}

/// One object on one frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mark {
    /// The frame's time key as the episode names it (`2'4`).
    pub time: String,
    /// The object as a thought would name it (`the crate`, `the farmer in the red shirt`).
    pub object: String,
    /// The instruction's destination.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub target: bool,
    /// Cells, (row,col) counted from 1.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub cells: Vec<[usize; 2]>,
    /// A box in fractions of the frame: `[x0, y0, x1, y1]`.
    #[serde(default, rename = "box", skip_serializing_if = "Option::is_none")]
    pub bbox: Option<[f64; 4]>,
    /// Not in view on this frame (a grounding model's answer).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub absent: bool,
    pub by: Marker,
}

/// The marks of one episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeMarks {
    pub format: String,
    pub episode: String,
    pub marks: Vec<Mark>,
}

impl EpisodeMarks {
    /// No marks yet.
    pub fn new(id: EpisodeId) -> EpisodeMarks {
        EpisodeMarks {
            format: FORMAT.into(),
            episode: id.to_string(),
            marks: Vec::new(),
        }
    }

    /// The file of episode `id` in `folder`.
    pub fn path(folder: &Path, id: EpisodeId) -> PathBuf {
        folder.join(format!("{id}.json"))
    }

    /// Reads the marks of `id`; `None` when it has none. A file that is not a marks file of
    /// this episode is one sentence naming the file, the entry and the fix.
    pub fn load(folder: &Path, id: EpisodeId) -> Result<Option<EpisodeMarks>, FileError> {
        let path = Self::path(folder, id);
        let read = agrivln_core::run::dir::read_optional::<EpisodeMarks>(&path).map_err(|e| {
            FileError::new(
                &e.path,
                format!(
                    "{}; mend it, or remove it to mark the episode afresh",
                    e.what
                ),
            )
        })?;
        let Some(m) = read else {
            return Ok(None);
        };
        m.check(&path, id)?;
        Ok(Some(m))
    }

    fn check(&self, path: &Path, id: EpisodeId) -> Result<(), FileError> {
        let bad = |what: String| Err(FileError::new(path, what));
        if self.format != FORMAT {
            return bad(format!(
                "\"format\" is {:?}, not {FORMAT:?}: this is not an agrivln marks file (write marks with `agrivln marks add`)",
                self.format
            ));
        }
        if self.episode != id.to_string() {
            return bad(format!(
                "holds the marks of {} but is the file of {id}; move it to {}.json",
                self.episode, self.episode
            ));
        }
        if self.marks.len() > MAX_MARKS {
            return bad(format!(
                "holds {} marks, more than the {MAX_MARKS} a marks file may hold",
                self.marks.len()
            ));
        }
        for (i, m) in self.marks.iter().enumerate() {
            if let Err(e) = m.check() {
                return bad(format!("marks[{i}] ({} at {}): {e}", m.object, m.time));
            }
        }
        Ok(())
    }

    /// Writes the file whole, atomically.
    pub fn save(&self, folder: &Path) -> Result<PathBuf, FileError> {
        let id: EpisodeId = self
            .episode
            .parse()
            .map_err(|e: String| FileError::new(folder, e))?;
        let path = Self::path(folder, id);
        std::fs::create_dir_all(folder)
            .map_err(|e| FileError::new(folder, format!("cannot create the marks folder ({e})")))?;
        let mut bytes =
            serde_json::to_vec_pretty(self).map_err(|e| FileError::new(&path, e.to_string()))?;
        bytes.push(b'\n');
        fsio::write_atomic(&path, &bytes)?;
        Ok(path)
    }

    /// Adds `m`, replacing a mark of the same object at the same time.
    pub fn put(&mut self, m: Mark) {
        let key = m.time.parse::<TimeKey>().ok();
        self.marks.retain(|o| {
            !(o.time.parse::<TimeKey>().ok() == key && o.object.eq_ignore_ascii_case(&m.object))
        });
        self.marks.push(m);
    }

    /// Removes the marks of `object` at `time`; how many there were.
    pub fn remove(&mut self, time: TimeKey, object: &str) -> usize {
        let before = self.marks.len();
        self.marks.retain(|o| {
            !(o.time.parse::<TimeKey>().ok() == Some(time)
                && o.object.trim().eq_ignore_ascii_case(object.trim()))
        });
        before - self.marks.len()
    }

    /// These marks with `grounded` ones (a model's) for the objects no mark here names on
    /// the same frame: a person's mark wins.
    pub fn with_grounded(mut self, grounded: &EpisodeMarks) -> EpisodeMarks {
        for g in &grounded.marks {
            let key = g.time.parse::<TimeKey>().ok();
            let known = self.marks.iter().any(|m| {
                m.time.parse::<TimeKey>().ok() == key && m.object.eq_ignore_ascii_case(&g.object)
            });
            if !known {
                self.marks.push(g.clone());
            }
        }
        self
    }

    /// The marks of the frame at `key` (`2'4` and `2'04` are one frame).
    pub fn at(&self, key: TimeKey) -> impl Iterator<Item = &Mark> + '_ {
        self.marks
            .iter()
            .filter(move |m| m.time.parse::<TimeKey>().ok() == Some(key))
    }

    /// The frame truth the marks at `time` give, against the matrix the model was sent:
    /// each marked object on its cells, every other cell unknown (it names nothing).
    /// `points` are the matrix cells' sampled pixels as fractions of the frame; `None`
    /// when nothing is marked at `time`.
    pub fn truth(
        &self,
        time: TimeKey,
        matrix: &[Vec<f64>],
        points: &dyn Fn(usize, usize) -> (f64, f64),
    ) -> Option<FrameTruth> {
        let marks: Vec<&Mark> = self.at(time).collect();
        if marks.is_empty() {
            return None;
        }
        let rows = matrix.len();
        let cols = matrix.first().map_or(0, Vec::len);
        let mut cells = vec![vec![0u32; cols]; rows];
        let mut objects = vec![TrueObject {
            class: "unmarked".into(),
            name: String::new(),
            target: false,
            nearest: None,
            marked_by: None,
        }];
        for m in marks {
            let idx = objects.len() as u32;
            let mut nearest: Option<f64> = None;
            for (r, row) in matrix.iter().enumerate() {
                for (c, &v) in row.iter().enumerate() {
                    if m.covers(r, c, points)
                        && let Some(cell) = cells.get_mut(r).and_then(|row| row.get_mut(c))
                    {
                        *cell = idx;
                        nearest = Some(nearest.map_or(v, |n: f64| n.min(v)));
                    }
                }
            }
            let noun = head_noun(&m.object);
            objects.push(TrueObject {
                class: class_of(&noun).unwrap_or(&noun).to_string(),
                name: m.object.clone(),
                target: m.target,
                nearest,
                // A named annotator is a person: their verdicts count with the human marks.
                marked_by: Some(match &m.by {
                    Marker::Human | Marker::Annotator(_) => "human".to_string(),
                    Marker::Grounder(g) => g.clone(),
                }),
            });
        }
        Some(FrameTruth { cells, objects })
    }
}

/// The last word of a name, lower case and singular enough (`the red crates` → `crate`).
fn head_noun(name: &str) -> String {
    let w = name
        .split(|c: char| !c.is_alphabetic())
        .rfind(|w| !w.is_empty())
        .unwrap_or("")
        .to_ascii_lowercase();
    match w.strip_suffix('s') {
        Some(s) if s.len() > 2 && !w.ends_with("ss") => s.to_string(),
        _ => w,
    }
}

impl Mark {
    fn check(&self) -> Result<(), String> {
        if self.object.trim().is_empty() {
            return Err(
                "the object has no name; give it as a thought would (\"the crate\")".into(),
            );
        }
        if self.time.parse::<TimeKey>().is_err() {
            return Err(format!(
                "the time {:?} is no time key; write it as the episode's frames are named (2'4)",
                self.time
            ));
        }
        match (self.cells.is_empty(), self.bbox) {
            (true, None) if self.absent => {}
            (_, _) if self.absent => {
                return Err("says the object is absent and gives where it is; keep one".into());
            }
            (true, None) => return Err("neither cells nor a box is given".into()),
            (false, Some(_)) => return Err("gives both cells and a box; keep one".into()),
            _ => {}
        }
        if let Some(&[r, c]) = self.cells.iter().find(|[r, c]| *r == 0 || *c == 0) {
            return Err(format!(
                "the cell ({r},{c}) counts from 0; cells count from 1, row first"
            ));
        }
        if let Some(b) = self.bbox {
            let [x0, y0, x1, y1] = b;
            if !b.iter().all(|v| (0.0..=1.0).contains(v)) || x0 >= x1 || y0 >= y1 {
                return Err(format!(
                    "the box {b:?} is not [x0, y0, x1, y1] in fractions of the frame with x0 < x1 and y0 < y1"
                ));
            }
        }
        Ok(())
    }

    /// Whether the mark covers matrix cell (`row`, `col`), 0-based; `points` gives a
    /// cell's sampled pixel as fractions of the frame (for a box).
    pub fn covers(
        &self,
        row: usize,
        col: usize,
        points: &dyn Fn(usize, usize) -> (f64, f64),
    ) -> bool {
        if self.absent {
            return false;
        }
        match self.bbox {
            Some([x0, y0, x1, y1]) => {
                let (x, y) = points(row, col);
                (x0..=x1).contains(&x) && (y0..=y1).contains(&y)
            }
            None => self.cells.contains(&[row + 1, col + 1]),
        }
    }

    /// The first cell beyond a `rows × cols` matrix, to refuse a mark made for another
    /// matrix size.
    pub fn outside(&self, rows: usize, cols: usize) -> Option<[usize; 2]> {
        self.cells
            .iter()
            .copied()
            .find(|&[r, c]| r > rows || c > cols)
    }
}
