//! What is in the way of a run's writes: something other than what agrivln writes where it
//! writes (a file where the run or an episode's folder goes, a folder where run.json or
//! predict.json goes). Said before the episode starts, because the error the write itself
//! would meet ("Not a directory") reads like damage that `--resume` repairs, and it does not.

use std::fs;
use std::path::Path;

use super::RunDir;
use crate::episode::EpisodeId;
use crate::fsio::FileError;

/// The fix for what stands inside the run folder.
const AGAIN: &str = "move or remove it, then run again";

impl RunDir {
    /// Something in the way of what a run writes: the run folder itself, or its run.json,
    /// not of the kind agrivln writes there. One sentence naming the path, what it is and
    /// the fix; running again, with `--resume` or not, meets the same thing, so it never
    /// advises that.
    pub fn blocked(&self) -> Option<FileError> {
        in_the_way(
            &self.root,
            true,
            "the run folder",
            "move it away or pass another --out",
        )
        .or_else(|| {
            in_the_way(
                &super::RunManifest::path(&self.root),
                false,
                "the run's settings",
                AGAIN,
            )
        })
    }

    /// [`RunDir::blocked`] for episode `id`'s folder and each file a run writes in it.
    pub fn episode_blocked(&self, id: EpisodeId) -> Option<FileError> {
        let dir = self.episode_dir(id);
        if let Some(e) = in_the_way(&dir, true, "this episode's folder", AGAIN) {
            return Some(e);
        }
        [
            (super::names::PREDICT, "this episode's predictions"),
            (super::names::LOG, "this episode's subtask states"),
            (super::names::TOKEN, "this episode's token counts"),
            (super::names::STL, "this episode's subtask list"),
            (super::status::STATUS_FILE, "this episode's status"),
            (super::lock::LOCK_FILE, "this episode's lock"),
        ]
        .into_iter()
        .find_map(|(name, what)| in_the_way(&dir.join(name), false, what, AGAIN))
    }
}

/// `path` when something other than what agrivln writes there (a folder when `folder`,
/// else a regular file) is there, as one sentence: what it is, what agrivln writes there
/// (`what`), and `fix`.
fn in_the_way(path: &Path, folder: bool, what: &str, fix: &str) -> Option<FileError> {
    fs::symlink_metadata(path).ok()?;
    // Links are followed: a link to a folder or a file of the right kind is the user's
    // arrangement, and what is done with it is up to the code that writes there.
    let Ok(meta) = fs::metadata(path) else {
        return Some(FileError::new(
            path,
            format!(
                "is a link to nothing where agrivln writes {what}; point it at {}, or {fix}",
                if folder { "a folder" } else { "a file" }
            ),
        ));
    };
    let t = meta.file_type();
    if (folder && t.is_dir()) || (!folder && t.is_file()) {
        return None;
    }
    let kind = crate::fsio::kind_of(&t);
    Some(FileError::new(
        path,
        format!("is {kind} where agrivln writes {what}; {fix}"),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_kind_of_thing_in_the_way_is_named_and_what_belongs_is_not() {
        let d = tempfile::tempdir().unwrap();
        let run = RunDir::new(d.path());
        let id: EpisodeId = "farm_1".parse().unwrap();
        let ep = run.episode_dir(id);
        assert_eq!(run.blocked(), None, "an empty folder");
        assert_eq!(run.episode_blocked(id), None, "nothing there yet");
        std::fs::create_dir_all(&ep).unwrap();
        std::fs::write(ep.join("predict.json"), "[]").unwrap();
        assert_eq!(run.episode_blocked(id), None, "what a run writes");
        let what = |e: Option<FileError>| e.map(|e| e.to_string()).unwrap_or_default();
        std::fs::create_dir(ep.join("log.json")).unwrap();
        let e = what(run.episode_blocked(id));
        assert!(
            e.ends_with("log.json: is a folder where agrivln writes this episode's subtask states; move or remove it, then run again"),
            "{e}"
        );
        std::fs::remove_dir(ep.join("log.json")).unwrap();
        std::os::unix::fs::symlink(d.path().join("nowhere"), ep.join("token.json")).unwrap();
        let e = what(run.episode_blocked(id));
        assert!(e.contains("token.json: is a link to nothing"), "{e}");
        std::fs::remove_file(ep.join("token.json")).unwrap();
        // A link to a file is the user's arrangement, and so is an episode folder that is a
        // link to a folder.
        std::os::unix::fs::symlink(ep.join("predict.json"), ep.join("STL.json")).unwrap();
        assert_eq!(run.episode_blocked(id), None);
        std::fs::create_dir(d.path().join("elsewhere")).unwrap();
        let other: EpisodeId = "farm_2".parse().unwrap();
        std::os::unix::fs::symlink(d.path().join("elsewhere"), run.episode_dir(other)).unwrap();
        assert_eq!(run.episode_blocked(other), None);
        std::fs::write(run.episode_dir("farm_3".parse().unwrap()), "notes").unwrap();
        let e = what(run.episode_blocked("farm_3".parse().unwrap()));
        assert!(
            e.contains("farm_3: is a file where agrivln writes this episode's folder"),
            "{e}"
        );
        std::fs::create_dir(d.path().join("run.json")).unwrap();
        let e = what(run.blocked());
        assert!(
            e.contains("run.json: is a folder where agrivln writes the run's settings"),
            "{e}"
        );
        let file = d.path().join("notes.txt");
        std::fs::write(&file, "mine").unwrap();
        let e = what(RunDir::new(&file).blocked());
        assert!(
            e.ends_with("notes.txt: is a file where agrivln writes the run folder; move it away or pass another --out"),
            "{e}"
        );
    }
}
