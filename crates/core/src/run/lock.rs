//! Episode locks: `{episode}/.agrivln.lock` says which process runs the episode, so that two
//! `run` processes on one run folder (two terminals, or `--shard` jobs on machines sharing
//! the folder) never run the same episode.
//!
//! The lock is created only if absent and complete (written under a temporary name, then
//! hard-linked into place, which fails like `O_CREAT|O_EXCL` when the name is taken, so no
//! reader ever sees half a lock). It holds the writer's pid, host and start time,
//! and is removed when the episode ends or the run is interrupted. A holder refreshes its
//! file's modification time every [`HEARTBEAT`]. A lock is stale, and is taken over, when
//! it is from this host and its pid is dead, or when it is from another host (whose pids
//! cannot be checked) and has not been refreshed for [`STALE_AFTER`], or with
//! `--steal-locks`.

use std::fs;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

use serde::{Deserialize, Serialize};

use crate::fsio::{self, FileError};

/// The lock's file name inside the episode folder.
pub(crate) const LOCK_FILE: &str = ".agrivln.lock";

/// How often a holder refreshes its locks.
pub const HEARTBEAT: Duration = Duration::from_secs(60);

/// How long a lock of another host may go unrefreshed before it is taken over.
pub(crate) const STALE_AFTER: Duration = Duration::from_secs(10 * 60);

/// The lock file's contents.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub(crate) struct LockInfo {
    /// The holder's process id.
    pub pid: u32,
    /// The holder's host name.
    pub host: String,
    /// When it took the lock (UTC).
    pub since: String,
    /// Tells this holder's lock from a later one of a process with the same pid.
    #[serde(default)]
    pub token: String,
}

impl LockInfo {
    fn mine() -> LockInfo {
        let nanos = SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos());
        LockInfo {
            pid: std::process::id(),
            host: fsio::host_name(),
            since: super::manifest::utc_now(),
            token: format!("{:x}-{nanos:x}", std::process::id()),
        }
    }
}

/// A held lock; dropping it removes the file (if it is still this holder's).
#[derive(Debug)]
pub struct EpisodeLock {
    path: PathBuf,
    info: LockInfo,
}

/// Why an episode could not be locked.
#[derive(Debug)]
pub enum Claim {
    /// Ours now.
    Held(EpisodeLock),
    /// A live process holds it: one sentence saying which.
    Busy(String),
}

impl EpisodeLock {
    /// Takes the lock of episode folder `dir` (created if needed), taking over a stale one
    /// (or any one with `steal`).
    pub fn claim(dir: &Path, steal: bool) -> Result<Claim, FileError> {
        fs::create_dir_all(dir)
            .map_err(|e| FileError::new(dir, format!("cannot create folder ({e})")))?;
        let path = dir.join(LOCK_FILE);
        if let Some(what) = fsio::not_a_plain_file(&path) {
            // agrivln made nothing here but plain lock files: someone else put this in
            // the way, and only removing it lets the episode run.
            return Err(FileError::new(
                &path,
                format!(
                    "is {what}, not an episode lock (agrivln keeps the lock of a running episode here as a plain file): remove it and run again"
                ),
            ));
        }
        // Two tries: a stale lock is moved aside once, then created anew.
        for _ in 0..2 {
            let info = LockInfo::mine();
            if create(&path, &info)? {
                return Ok(Claim::Held(EpisodeLock { path, info }));
            }
            let held = read(&path);
            if held.is_none() && !steal && !old(&path) {
                return Ok(Claim::Busy(format!(
                    "{}: the episode lock {} cannot be read; it is left alone until it is {} minutes old",
                    dir.display(),
                    path.display(),
                    STALE_AFTER.as_secs() / 60
                )));
            }
            match &held {
                Some(h) if !steal && !is_stale(&path, h) => {
                    return Ok(Claim::Busy(format!(
                        "{}: being run by pid {} on {} since {} (lock {}); it is left to that process{}",
                        dir.display(),
                        h.pid,
                        h.host,
                        h.since,
                        path.display(),
                        if h.host == fsio::host_name() {
                            ""
                        } else {
                            "; if that job is gone, rerun with --steal-locks"
                        }
                    )));
                }
                _ => take_over(&path, held.as_ref())?,
            }
        }
        Ok(Claim::Busy(format!(
            "{}: another process took the lock at the same moment; it is left to that process",
            dir.display()
        )))
    }

    /// Marks the lock as alive (its modification time is the heartbeat).
    pub fn refresh(&self) {
        if let Ok(f) = fs::OpenOptions::new().append(true).open(&self.path) {
            let _ = f.set_modified(SystemTime::now());
        }
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for EpisodeLock {
    fn drop(&mut self) {
        // Only our own: after a takeover the file may be someone else's.
        if read(&self.path).as_ref() == Some(&self.info) {
            let _ = fs::remove_file(&self.path);
        }
    }
}

/// Creates the lock if there is none: `Ok(false)` when one exists.
fn create(path: &Path, info: &LockInfo) -> Result<bool, FileError> {
    fsio::stage(path, &fsio::to_json_bytes(info, 2))?.commit_new()
}

fn read(path: &Path) -> Option<LockInfo> {
    let bytes = fsio::read_bytes(path, fsio::FileKind::Json).ok()?;
    serde_json::from_slice(&bytes).ok()
}

/// A lock nobody holds any more.
fn is_stale(path: &Path, h: &LockInfo) -> bool {
    if h.host == fsio::host_name() {
        return !fsio::pid_alive(h.pid);
    }
    old(path)
}

/// Not refreshed for [`STALE_AFTER`].
fn old(path: &Path) -> bool {
    let age = fs::metadata(path)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| SystemTime::now().duration_since(t).ok());
    age.is_some_and(|a| a > STALE_AFTER)
}

/// Moves a stale lock aside. The rename is atomic, so of two processes taking over the same
/// stale lock one moves it and the other finds nothing to move. If what was moved is not
/// the lock judged stale (a third process had just created a fresh one), it is put back.
fn take_over(path: &Path, judged: Option<&LockInfo>) -> Result<(), FileError> {
    let aside = path.with_file_name(format!(
        "{LOCK_FILE}.stale.{}.{:x}",
        std::process::id(),
        SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos())
    ));
    match fs::rename(path, &aside) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => {
            return Err(FileError::new(
                path,
                format!("cannot take over the stale episode lock ({e})"),
            ));
        }
    }
    let moved = read(&aside);
    if judged.is_some() && moved.as_ref() != judged {
        // Someone else's fresh lock: restore it unless yet another one exists.
        let _ = fs::hard_link(&aside, path);
    }
    let _ = fs::remove_file(&aside);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_holder_at_a_time_and_dead_holders_are_replaced() {
        let d = tempfile::tempdir().unwrap();
        let Claim::Held(a) = EpisodeLock::claim(d.path(), false).unwrap() else {
            panic!("first claim")
        };
        assert!(matches!(
            EpisodeLock::claim(d.path(), false).unwrap(),
            Claim::Busy(m) if m.contains("being run by pid")
        ));
        drop(a);
        assert!(!d.path().join(LOCK_FILE).exists(), "released on drop");
        // A lock of this host whose process is gone.
        let dead = LockInfo {
            pid: u32::MAX - 1,
            ..LockInfo::mine()
        };
        assert!(create(&d.path().join(LOCK_FILE), &dead).unwrap());
        let Claim::Held(b) = EpisodeLock::claim(d.path(), false).unwrap() else {
            panic!("stale lock not taken over")
        };
        assert_eq!(read(b.path()).unwrap().pid, std::process::id());
        drop(b);
        // Another host's fresh lock is left alone unless stolen.
        let other = LockInfo {
            host: "elsewhere".into(),
            ..LockInfo::mine()
        };
        assert!(create(&d.path().join(LOCK_FILE), &other).unwrap());
        assert!(matches!(
            EpisodeLock::claim(d.path(), false).unwrap(),
            Claim::Busy(m) if m.contains("--steal-locks")
        ));
        assert!(matches!(
            EpisodeLock::claim(d.path(), true).unwrap(),
            Claim::Held(_)
        ));
        // Without a heartbeat for longer than STALE_AFTER it is taken over anyway.
        assert!(create(&d.path().join(LOCK_FILE), &other).unwrap());
        fs::File::options()
            .append(true)
            .open(d.path().join(LOCK_FILE))
            .unwrap()
            .set_modified(SystemTime::now() - STALE_AFTER - Duration::from_secs(5))
            .unwrap();
        let Claim::Held(c) = EpisodeLock::claim(d.path(), false).unwrap() else {
            panic!("an old lock of another host is not taken over")
        };
        // The holder's heartbeat keeps it fresh.
        c.refresh();
        assert!(!old(c.path()));
        drop(c);
        let leftovers: Vec<_> = fs::read_dir(d.path()).unwrap().flatten().collect();
        assert!(leftovers.is_empty(), "{leftovers:?}");
    }

    #[test]
    fn a_folder_or_link_where_the_lock_goes_is_named_for_what_it_is() {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join(LOCK_FILE);
        fs::create_dir(&path).unwrap();
        let e = EpisodeLock::claim(d.path(), false).unwrap_err().to_string();
        assert!(
            e.contains("is a folder, not an episode lock") && e.contains("remove it"),
            "{e}"
        );
        assert!(!e.contains("output path"), "{e}");
        fs::remove_dir(&path).unwrap();
        let target = d.path().join("elsewhere.json");
        fs::write(&target, b"{}").unwrap();
        std::os::unix::fs::symlink(&target, &path).unwrap();
        let e = EpisodeLock::claim(d.path(), true).unwrap_err().to_string();
        assert!(
            e.contains("is a symbolic link") && e.contains("not an episode lock"),
            "{e}"
        );
        assert_eq!(
            fs::read(&target).unwrap(),
            b"{}",
            "what it points to is untouched"
        );
    }
}
