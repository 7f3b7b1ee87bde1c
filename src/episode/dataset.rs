//! Dataset discovery: a folder of `{place}_{id}` episode folders, or one episode folder.

use std::fs;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use super::episode::Episode;
use super::id::EpisodeId;
use crate::fsio::FileError;
use crate::problem::Problem;

/// An episode folder found on disk, not yet loaded.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EpisodeDir {
    /// Parsed from the folder name.
    pub id: EpisodeId,
    /// The folder.
    pub dir: PathBuf,
}

/// The episodes of an A2A dataset, sorted by scene then number.
#[derive(Debug, Clone)]
pub struct Dataset {
    /// The folder given by the user.
    pub root: PathBuf,
    /// Episode folders.
    pub episodes: Vec<EpisodeDir>,
}

const EXPECTED: &str = "expected folders named {place}_{id} (e.g. farm_1) holding info.json, label.json and frames/, or one such folder";

impl Dataset {
    /// Finds the episodes under `root`. Folders that look like something else are reported
    /// as warnings; a folder with no episodes at all is an error.
    pub fn discover(root: &Path) -> Result<(Dataset, Vec<Problem>), FileError> {
        let meta = fs::metadata(root)
            .map_err(|_| FileError::new(root, format!("dataset folder not found: {EXPECTED}")))?;
        if !meta.is_dir() {
            return Err(FileError::new(
                root,
                format!("is a file, not a dataset folder: {EXPECTED}"),
            ));
        }
        if is_episode_dir(root) {
            let name = dir_name(root);
            let id = name.parse::<EpisodeId>().map_err(|e| {
                FileError::new(
                    root,
                    format!("holds label.json but its name is not an episode name ({e})"),
                )
            })?;
            return Ok((
                Dataset {
                    root: root.to_path_buf(),
                    episodes: vec![EpisodeDir {
                        id,
                        dir: root.to_path_buf(),
                    }],
                },
                Vec::new(),
            ));
        }
        let mut problems = Vec::new();
        let mut episodes = Vec::new();
        let entries = fs::read_dir(root)
            .map_err(|e| FileError::new(root, format!("cannot list folder ({e})")))?;
        for ent in entries.flatten() {
            let path = ent.path();
            if !path.is_dir() {
                continue;
            }
            let name = ent.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') {
                continue;
            }
            match name.parse::<EpisodeId>() {
                Ok(id) => episodes.push(EpisodeDir { id, dir: path }),
                Err(e) => problems.push(Problem::warning(&path, None, format!("skipped: {e}"))),
            }
        }
        if episodes.is_empty() {
            return Err(FileError::new(
                root,
                format!("is not an A2A dataset: no episode folders found; {EXPECTED}"),
            ));
        }
        episodes.sort_by_key(|e| e.id);
        Ok((
            Dataset {
                root: root.to_path_buf(),
                episodes,
            },
            problems,
        ))
    }

    /// Loads every episode in parallel, keeping dataset order.
    pub fn load_all(&self) -> Vec<Result<(Episode, Vec<Problem>), FileError>> {
        self.episodes
            .par_iter()
            .map(|e| Episode::load(e.id, &e.dir))
            .collect()
    }

    /// The folder of episode `id`, if the dataset has it.
    pub fn find(&self, id: EpisodeId) -> Option<&EpisodeDir> {
        self.episodes
            .binary_search_by_key(&id, |e| e.id)
            .ok()
            .map(|i| &self.episodes[i])
    }
}

fn is_episode_dir(p: &Path) -> bool {
    p.join("label.json").is_file() || p.join("info.json").is_file()
}

/// The last component of a path as text (for `.` and `..` too).
pub fn dir_name(p: &Path) -> String {
    let canon = p.canonicalize().unwrap_or_else(|_| p.to_path_buf());
    canon
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}
