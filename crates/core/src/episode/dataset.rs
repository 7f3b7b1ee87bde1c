//! Dataset discovery: a folder of `{place}_{id}` episode folders, or one episode folder.

use std::fs;
use std::io::ErrorKind;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use super::episode::Episode;
use super::id::EpisodeId;
use crate::fsio::FileError;
use crate::problem::{Problem, Severity};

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
    /// Finds the episodes under `root`, for the commands that use them: an entry named like
    /// an episode that cannot be opened (a symbolic link loop, a link to nothing) is an error
    /// here, since going on without it would score the dataset with one episode fewer.
    pub fn discover(root: &Path) -> Result<(Dataset, Vec<Problem>), FileError> {
        let (dataset, problems) = Dataset::survey(root)?;
        if let Some(p) = problems.iter().find(|p| p.severity == Severity::Error) {
            return Err(FileError::new(&p.path, p.what.clone()));
        }
        Ok((dataset, problems))
    }

    /// Finds the episodes under `root` and lists what stands in the way as problems:
    /// folders that look like something else are warnings, entries named like an episode
    /// that cannot be opened are errors. A folder with no episodes at all is an error.
    pub(crate) fn survey(root: &Path) -> Result<(Dataset, Vec<Problem>), FileError> {
        let meta = match fs::metadata(root) {
            Ok(m) => m,
            Err(e) if e.kind() == ErrorKind::NotFound && fs::symlink_metadata(root).is_err() => {
                return Err(FileError::new(
                    root,
                    format!("dataset folder not found: {EXPECTED}"),
                ));
            }
            Err(e) => return Err(FileError::new(root, unopenable(root, &e))),
        };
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
            let name = ent.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') {
                continue;
            }
            // The link's own name is the episode's: a link `farm_3 -> takes/2024-06-01` is
            // farm_3.
            let id = name.parse::<EpisodeId>();
            match (fs::metadata(&path), id) {
                (Ok(m), Ok(id)) if m.is_dir() => episodes.push(EpisodeDir { id, dir: path }),
                (Ok(m), Err(e)) if m.is_dir() => {
                    problems.push(Problem::warning(&path, None, format!("skipped: {e}")))
                }
                (Ok(_), Ok(_)) => problems.push(Problem::warning(
                    &path,
                    None,
                    "skipped: named like an episode but not a folder",
                )),
                (Ok(_), Err(_)) => {}
                (Err(e), Ok(_)) => {
                    problems.push(Problem::error(&path, None, unopenable(&path, &e)))
                }
                (Err(e), Err(_)) => problems.push(Problem::warning(
                    &path,
                    None,
                    format!("skipped: {}", unopenable(&path, &e)),
                )),
            }
        }
        if episodes.is_empty() && !problems.iter().any(|p| p.severity == Severity::Error) {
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

/// A folder holding label.json or info.json, whatever they are: a FIFO or a folder in their
/// place is reported by the reader, not taken as a sign of a dataset folder.
fn is_episode_dir(p: &Path) -> bool {
    ["label.json", "info.json"]
        .iter()
        .any(|f| fs::symlink_metadata(p.join(f)).is_ok())
}

/// The last component of a path as text, as the user named it: a link keeps its own name,
/// not its target's. `.`, `..` and `/` have none of their own and are resolved first.
pub fn dir_name(p: &Path) -> String {
    let own = match p.components().next_back() {
        Some(std::path::Component::Normal(n)) => Some(n.to_string_lossy().into_owned()),
        _ => None,
    };
    own.unwrap_or_else(|| {
        p.canonicalize()
            .ok()
            .and_then(|c| c.file_name().map(|n| n.to_string_lossy().into_owned()))
            .unwrap_or_default()
    })
}

/// Why a path that exists as a directory entry cannot be opened, in one sentence.
fn unopenable(path: &Path, e: &std::io::Error) -> String {
    // ELOOP is 40 on Linux, 62 on macOS and the BSDs (std has no stable ErrorKind for it).
    const ELOOP: i32 = if cfg!(target_os = "linux") { 40 } else { 62 };
    let link = fs::read_link(path).ok();
    if e.raw_os_error() == Some(ELOOP) {
        "is a symbolic link loop (following it leads back to a link): point it at the episode folder or remove it".to_string()
    } else if let (ErrorKind::NotFound, Some(target)) = (e.kind(), &link) {
        format!(
            "is a symbolic link to {}, which does not exist: point it at the episode folder or remove it",
            target.display()
        )
    } else if e.kind() == ErrorKind::PermissionDenied {
        "cannot be opened: permission denied".to_string()
    } else {
        format!("cannot be opened ({e})")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::symlink;

    fn episode(dir: &Path) {
        fs::create_dir_all(dir).unwrap();
        fs::write(dir.join("label.json"), "[]").unwrap();
    }

    #[test]
    fn a_linked_episode_keeps_the_links_name() {
        let d = tempfile::tempdir().unwrap();
        episode(&d.path().join("takes/2024-06-01"));
        let root = d.path().join("ds");
        fs::create_dir(&root).unwrap();
        symlink(d.path().join("takes/2024-06-01"), root.join("farm_3")).unwrap();
        let (ds, p) = Dataset::discover(&root).unwrap();
        assert!(p.is_empty(), "{p:?}");
        assert_eq!(ds.episodes[0].id.to_string(), "farm_3");
        // One linked episode given on its own.
        let (ds, _) = Dataset::discover(&root.join("farm_3")).unwrap();
        assert_eq!(ds.episodes[0].id.to_string(), "farm_3");
        assert_eq!(dir_name(&root.join("farm_3/")), "farm_3");
        assert_eq!(dir_name(&root.join("farm_3/.")), "farm_3");
    }

    #[test]
    fn an_episode_link_that_cannot_be_followed_is_an_error() {
        let d = tempfile::tempdir().unwrap();
        let root = d.path();
        episode(&root.join("farm_1"));
        symlink("forest_2", root.join("forest_2")).unwrap();
        symlink(root.join("gone"), root.join("garden_1")).unwrap();
        symlink("loop", root.join("loop")).unwrap();
        let (ds, p) = Dataset::survey(root).unwrap();
        assert_eq!(ds.episodes.len(), 1);
        let text: Vec<String> = p.iter().map(ToString::to_string).collect();
        assert_eq!(p.len(), 3, "{text:?}");
        assert!(
            text.iter().any(
                |t| t.starts_with("error: ") && t.contains("forest_2: is a symbolic link loop")
            ),
            "{text:?}"
        );
        assert!(
            text.iter().any(|t| t.starts_with("error: ")
                && t.contains("garden_1: is a symbolic link to ")
                && t.contains("which does not exist")),
            "{text:?}"
        );
        assert!(
            text.iter().any(|t| t.starts_with("warning: ")
                && t.contains("loop: skipped: is a symbolic link loop")),
            "{text:?}"
        );
        let e = Dataset::discover(root).unwrap_err();
        assert!(
            e.path.ends_with("forest_2") || e.path.ends_with("garden_1"),
            "{e}"
        );
        // A loop given as the dataset itself.
        let e = Dataset::discover(&root.join("forest_2")).unwrap_err();
        assert!(e.what.contains("symbolic link loop"), "{e}");
    }
}
