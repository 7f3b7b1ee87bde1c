//! Episode locks: `{episode}/.agrivln.lock` says which process runs the episode, so that two
//! `run` processes on one run folder (two terminals, or `--shard` jobs on machines sharing
//! the folder) never run the same episode.
//!
//! The lock is created only if absent and complete (written under a temporary name, then
//! hard-linked into place, which fails like `O_CREAT|O_EXCL` when the name is taken, so no
//! reader ever sees half a lock). It holds the writer's pid, host, start time, heartbeat
//! and a token drawn when it was taken, and is removed when the episode ends or the run is
//! interrupted. A holder refreshes its file's modification time every heartbeat
//! ([`LockTiming`]). A lock is stale, and is taken over, when its holder is provably gone
//! (the lock records its scope: host, boot id, PID namespace and the process's start time,
//! and only in this process's own scope does the pid say anything; crates/core/src/process.rs),
//! when it has not been refreshed for the stale limit (at least three of its holder's
//! heartbeats, whatever the taker's own limit), or with `--steal-locks`. A holder in another
//! container or boot of this host, or on another node, is judged by its heartbeat alone.
//!
//! A holder may lose its lock without knowing: a job suspended (SIGSTOP, Slurm's
//! suspend) past the stale limit wakes up to find another process running, or having
//! finished, its episode. So every write of an episode's files is fenced
//! ([`EpisodeLock::commit`]): the files are staged under temporary names, then the lock
//! file is checked to be still this holder's (the same file, by device and inode, holding
//! the same token), and only then renamed into place. A holder that lost its lock writes
//! nothing more. What is left unfenced is the moment between that check and the renames,
//! a few system calls, against a stale limit of minutes.

use std::fs;
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant, SystemTime};

use serde::{Deserialize, Serialize};

use crate::fsio::{self, FileError, Staged};
use crate::process::{self, Holder};

/// The lock's file name inside the episode folder.
pub const LOCK_FILE: &str = ".agrivln.lock";

/// How often a holder refreshes its locks by default.
pub const HEARTBEAT: Duration = Duration::from_secs(60);

/// How long a lock may go unrefreshed before it is taken over, by default.
pub const STALE_AFTER: Duration = Duration::from_secs(10 * 60);

/// The stale limit is at least this many heartbeats: one late refresh (a loaded machine,
/// a slow shared file system) must not make a live holder's lock look abandoned.
pub const STALE_HEARTBEATS: u32 = 3;

/// The shortest heartbeat: a refresh is a file-system call on every held lock.
pub const MIN_HEARTBEAT: Duration = Duration::from_secs(1);

/// How locks are kept: how often a holder refreshes its own, and how long another's may go
/// unrefreshed before it is taken over.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LockTiming {
    /// How often this process refreshes its locks.
    pub heartbeat: Duration,
    /// How old another holder's heartbeat must be before its lock is taken over.
    pub stale_after: Duration,
}

impl Default for LockTiming {
    fn default() -> Self {
        LockTiming {
            heartbeat: HEARTBEAT,
            stale_after: STALE_AFTER,
        }
    }
}

impl LockTiming {
    /// Checks the pair: the heartbeat at least [`MIN_HEARTBEAT`], the stale limit at least
    /// [`STALE_HEARTBEATS`] heartbeats. The error is one sentence naming both flags.
    pub fn new(heartbeat: Duration, stale_after: Duration) -> Result<LockTiming, String> {
        if heartbeat < MIN_HEARTBEAT {
            return Err(format!(
                "--lock-heartbeat {} is too short: at least {} s",
                secs(heartbeat),
                MIN_HEARTBEAT.as_secs()
            ));
        }
        if stale_after < heartbeat * STALE_HEARTBEATS {
            return Err(format!(
                "--stale-after {} is shorter than {STALE_HEARTBEATS} heartbeats (--lock-heartbeat {}): a live holder's lock would be taken over after one late refresh; use at least {}",
                secs(stale_after),
                secs(heartbeat),
                secs(heartbeat * STALE_HEARTBEATS)
            ));
        }
        Ok(LockTiming {
            heartbeat,
            stale_after,
        })
    }

    /// How old the heartbeat of a lock whose holder refreshes every `theirs` must be
    /// before it is taken over: our limit, but never under three of its heartbeats.
    fn limit_for(&self, theirs: Duration) -> Duration {
        self.stale_after.max(theirs * STALE_HEARTBEATS)
    }
}

/// A duration as a user writes it: `90 s`, `10 min`.
pub fn secs(d: Duration) -> String {
    let s = d.as_secs_f64();
    if s >= 60.0 && s % 60.0 == 0.0 {
        format!("{} min", s / 60.0)
    } else {
        format!("{s} s")
    }
}

/// The lock file's contents.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct LockInfo {
    /// The holder's process id.
    pub pid: u32,
    /// The holder's host name.
    pub host: String,
    /// When it took the lock (UTC).
    pub since: String,
    /// Drawn when the lock was taken: tells this holding from any other, a later one of a
    /// process with the same pid included.
    #[serde(default)]
    pub token: String,
    /// How often the holder refreshes the lock, in milliseconds (absent in locks of
    /// earlier agrivln versions, which refreshed every minute).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heartbeat_ms: Option<u64>,
    /// The holder's boot (crates/core/src/process.rs): with `pid_ns`, what makes `pid`
    /// mean something. Absent in locks of earlier versions, which are judged by their
    /// heartbeat alone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub boot_id: Option<String>,
    /// The holder's PID namespace (a container has its own).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pid_ns: Option<String>,
    /// When the holder started, in clock ticks since boot: a pid reused by another program
    /// has another start time.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pid_start: Option<u64>,
}

impl LockInfo {
    fn mine(timing: &LockTiming) -> LockInfo {
        let me = process::me();
        LockInfo {
            pid: std::process::id(),
            host: me.scope.host.clone(),
            since: super::manifest::utc_now(),
            token: format!("{:x}-{:016x}", std::process::id(), random_u64()),
            heartbeat_ms: Some(timing.heartbeat.as_millis().min(u64::MAX as u128) as u64),
            // Only a scope this process can look pids up in is worth recording: another
            // process of the same scope then judges the holder by its pid.
            boot_id: me
                .scope
                .provable()
                .then(|| me.scope.boot_id.clone())
                .flatten(),
            pid_ns: me
                .scope
                .provable()
                .then(|| me.scope.pid_ns.clone())
                .flatten(),
            pid_start: me.start,
        }
    }

    /// What this process can tell of the holder from its pid.
    fn holder(&self) -> Holder {
        let scope = process::Scope {
            host: self.host.clone(),
            boot_id: self.boot_id.clone(),
            pid_ns: self.pid_ns.clone(),
        };
        process::judge(&scope, self.pid, self.pid_start)
    }

    fn heartbeat(&self) -> Duration {
        self.heartbeat_ms.map_or(HEARTBEAT, Duration::from_millis)
    }
}

/// A random number without a dependency: the standard library seeds each `RandomState`
/// from the operating system's random source; the time and a counter make two draws in one
/// process differ too.
fn random_u64() -> u64 {
    use std::hash::{BuildHasher, Hasher};
    use std::sync::atomic::{AtomicU64, Ordering};
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u64(COUNTER.fetch_add(1, Ordering::Relaxed));
    h.write_u128(
        SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos()),
    );
    h.finish()
}

/// A held lock; dropping it removes the file (if it is still this holder's).
#[derive(Debug)]
pub struct EpisodeLock {
    path: PathBuf,
    info: LockInfo,
    /// Device and inode of the file created: a lock moved aside and created anew by
    /// another process is another file even if it held the same bytes.
    file: (u64, u64),
    /// When the lock was last found to be ours (a heartbeat or a write).
    seen: Mutex<Instant>,
    heartbeat: Duration,
}

/// Why an episode could not be locked.
#[derive(Debug)]
pub enum Claim {
    /// Ours now (boxed: a lock holds its whole record, a busy claim one sentence).
    Held(Box<EpisodeLock>),
    /// A live process holds it: one sentence saying which.
    Busy(String),
}

/// A holder found that its lock is no longer its own: another process took the episode
/// over. Nothing more of the episode may be written by this holder.
#[derive(Debug, Clone)]
pub struct LockLost {
    /// The episode folder.
    pub dir: PathBuf,
    /// Who holds it now, when the lock reads.
    pub now: Option<Box<LockInfo>>,
    /// Time since the lock was last found to be ours.
    pub unseen: Duration,
    /// This holder's heartbeat.
    heartbeat: Duration,
}

impl std::fmt::Display for LockLost {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let name = self
            .dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| self.dir.display().to_string());
        let who = match &self.now {
            Some(h) => format!(" (now pid {} on {} since {})", h.pid, h.host, h.since),
            None => String::new(),
        };
        // A gap of several heartbeats is a process that did not run (suspended, or its
        // machine stalled); a short one is a lock stolen or removed under a running holder.
        if self.unseen > self.heartbeat * 2 {
            write!(
                f,
                "{name}: another process took this episode's lock{who} while this one was stopped (suspended for {} s?); its files are left as that process wrote them",
                self.unseen.as_secs()
            )
        } else {
            write!(
                f,
                "{name}: another process took this episode's lock{who} (--steal-locks, or its lock file was removed); its files are left as that process wrote them"
            )
        }
    }
}

impl std::error::Error for LockLost {}

impl EpisodeLock {
    /// Takes the lock of episode folder `dir` (created if needed), taking over a stale one
    /// (or any one with `steal`).
    pub fn claim(dir: &Path, steal: bool, timing: &LockTiming) -> Result<Claim, FileError> {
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
            let info = LockInfo::mine(timing);
            if let Some(file) = create(&path, &info)? {
                return Ok(Claim::Held(Box::new(EpisodeLock {
                    path,
                    info,
                    file,
                    seen: Mutex::new(Instant::now()),
                    heartbeat: timing.heartbeat,
                })));
            }
            let held = read(&path);
            if held.is_none() && !steal && !old(&path, timing.stale_after) {
                return Ok(Claim::Busy(format!(
                    "{}: the episode lock {} cannot be read; it is left alone until it is {} old",
                    dir.display(),
                    path.display(),
                    secs(timing.stale_after)
                )));
            }
            match &held {
                Some(h) if !steal && !is_stale(&path, h, timing) => {
                    return Ok(Claim::Busy(format!(
                        "{}: being run by pid {} on {} since {} (lock {}); it is left to that process, and taken over once its heartbeat is {} old{}",
                        dir.display(),
                        h.pid,
                        h.host,
                        h.since,
                        path.display(),
                        secs(timing.limit_for(h.heartbeat())),
                        match h.holder() {
                            Holder::Alive => "",
                            _ if h.host == process::me().scope.host => {
                                " (its pid means nothing here: it is from another container, PID namespace or boot of this host, or from an agrivln that recorded none, so only its heartbeat tells whether it runs); if that job is gone, rerun with --steal-locks"
                            }
                            _ => "; if that job is gone, rerun with --steal-locks",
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

    /// Whether the lock is still ours: the file we created, holding our token.
    pub fn check(&self) -> Result<(), LockLost> {
        let ours = fs::symlink_metadata(&self.path)
            .ok()
            .is_some_and(|m| (m.dev(), m.ino()) == self.file);
        let now = read(&self.path);
        let mut seen = self.seen.lock().unwrap_or_else(|e| e.into_inner());
        if ours && now.as_ref() == Some(&self.info) {
            *seen = Instant::now();
            return Ok(());
        }
        Err(LockLost {
            dir: self
                .path
                .parent()
                .map(Path::to_path_buf)
                .unwrap_or_default(),
            now: now.filter(|n| *n != self.info).map(Box::new),
            unseen: seen.elapsed(),
            heartbeat: self.heartbeat,
        })
    }

    /// Renames staged files of the episode into place, in order, if the lock is still
    /// ours; otherwise drops them (their temporary files are removed) and returns
    /// [`LockLost`] (as the error's source) without touching what another holder wrote.
    pub fn commit(&self, files: Vec<Staged>) -> anyhow::Result<()> {
        commit_fenced(Some(self), files)
    }

    /// Marks the lock as alive (its modification time is the heartbeat), if it is still
    /// ours: refreshing another holder's lock would keep a dead holder's lock looking alive.
    pub fn refresh(&self) {
        if self.check().is_err() {
            return;
        }
        if let Ok(f) = fs::OpenOptions::new().append(true).open(&self.path) {
            let _ = f.set_modified(SystemTime::now());
        }
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// Writes staged files of an episode, fenced by its lock when there is one (see
/// [`EpisodeLock::commit`]); without one (a caller that runs a single episode outside a
/// run folder's locking), in order as they are.
pub fn commit_fenced(lock: Option<&EpisodeLock>, files: Vec<Staged>) -> anyhow::Result<()> {
    if let Some(l) = lock {
        l.check()?;
    }
    for f in files {
        f.commit()?;
    }
    Ok(())
}

impl Drop for EpisodeLock {
    fn drop(&mut self) {
        // Only our own: after a takeover the file may be someone else's.
        if self.check().is_ok() {
            let _ = fs::remove_file(&self.path);
        }
    }
}

/// Creates the lock if there is none: the new file's device and inode, `None` when one
/// exists.
fn create(path: &Path, info: &LockInfo) -> Result<Option<(u64, u64)>, FileError> {
    let staged = fsio::stage(path, &fsio::to_json_bytes(info, 2))?;
    // The hard link shares the staged file's inode: read before linking, it cannot be
    // another process's file.
    let meta = fs::symlink_metadata(staged.tmp_path())
        .map_err(|e| FileError::new(path, format!("cannot be created ({e})")))?;
    Ok(staged.commit_new()?.then(|| (meta.dev(), meta.ino())))
}

fn read(path: &Path) -> Option<LockInfo> {
    let bytes = fsio::read_bytes(path, fsio::FileKind::Json).ok()?;
    serde_json::from_slice(&bytes).ok()
}

/// A lock nobody holds any more: its holder is provably gone (same host, boot and PID
/// namespace as this process, and no process with its pid and start time), or it has not
/// been refreshed for the stale limit. A pid from anywhere else says nothing: in another
/// container or boot of this host it names another process, or none. The age counts for a
/// live holder too: a suspended one is fenced off (see the top).
fn is_stale(path: &Path, h: &LockInfo, timing: &LockTiming) -> bool {
    h.holder() == Holder::Dead || old(path, timing.limit_for(h.heartbeat()))
}

/// Not refreshed for `limit`.
fn old(path: &Path, limit: Duration) -> bool {
    heartbeat_age(path).is_some_and(|a| a > limit)
}

/// How long ago the lock's holder last refreshed it.
fn heartbeat_age(path: &Path) -> Option<Duration> {
    fs::metadata(path)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| SystemTime::now().duration_since(t).ok())
}

/// What an episode folder's lock says, for `eval` and `check`: `None` without a lock.
pub fn describe(dir: &Path) -> Option<String> {
    let path = dir.join(LOCK_FILE);
    fs::symlink_metadata(&path).ok()?;
    let age = heartbeat_age(&path)
        .map(|a| format!(", heartbeat {} s ago", a.as_secs()))
        .unwrap_or_default();
    Some(match read(&path) {
        Some(h) => format!(
            "locked by pid {} on {} since {}{age}{}",
            h.pid,
            h.host,
            h.since,
            if h.holder() == Holder::Dead {
                " (that process is gone: the next run takes the episode over)"
            } else {
                ""
            }
        ),
        None => format!("holds a lock file that cannot be read{age}"),
    })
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

    const T: LockTiming = LockTiming {
        heartbeat: HEARTBEAT,
        stale_after: STALE_AFTER,
    };

    #[test]
    fn one_holder_at_a_time_and_dead_holders_are_replaced() {
        let d = tempfile::tempdir().unwrap();
        let Claim::Held(a) = EpisodeLock::claim(d.path(), false, &T).unwrap() else {
            panic!("first claim")
        };
        assert!(matches!(
            EpisodeLock::claim(d.path(), false, &T).unwrap(),
            Claim::Busy(m) if m.contains("being run by pid")
        ));
        drop(a);
        assert!(!d.path().join(LOCK_FILE).exists(), "released on drop");
        // A lock of this host whose process is gone.
        let dead = LockInfo {
            pid: u32::MAX - 1,
            ..LockInfo::mine(&T)
        };
        assert!(create(&d.path().join(LOCK_FILE), &dead).unwrap().is_some());
        let Claim::Held(b) = EpisodeLock::claim(d.path(), false, &T).unwrap() else {
            panic!("stale lock not taken over")
        };
        assert_eq!(read(b.path()).unwrap().pid, std::process::id());
        drop(b);
        // Another host's fresh lock is left alone unless stolen.
        let other = LockInfo {
            host: "elsewhere".into(),
            ..LockInfo::mine(&T)
        };
        assert!(create(&d.path().join(LOCK_FILE), &other).unwrap().is_some());
        assert!(matches!(
            EpisodeLock::claim(d.path(), false, &T).unwrap(),
            Claim::Busy(m) if m.contains("--steal-locks")
        ));
        assert!(matches!(
            EpisodeLock::claim(d.path(), true, &T).unwrap(),
            Claim::Held(_)
        ));
        // Without a heartbeat for longer than STALE_AFTER it is taken over anyway.
        assert!(create(&d.path().join(LOCK_FILE), &other).unwrap().is_some());
        fs::File::options()
            .append(true)
            .open(d.path().join(LOCK_FILE))
            .unwrap()
            .set_modified(SystemTime::now() - STALE_AFTER - Duration::from_secs(5))
            .unwrap();
        let Claim::Held(c) = EpisodeLock::claim(d.path(), false, &T).unwrap() else {
            panic!("an old lock of another host is not taken over")
        };
        // The holder's heartbeat keeps it fresh.
        c.refresh();
        assert!(!old(c.path(), STALE_AFTER));
        drop(c);
        let leftovers: Vec<_> = fs::read_dir(d.path()).unwrap().flatten().collect();
        assert!(leftovers.is_empty(), "{leftovers:?}");
    }

    #[test]
    fn a_holder_whose_lock_was_taken_over_writes_nothing() {
        let d = tempfile::tempdir().unwrap();
        let Claim::Held(a) = EpisodeLock::claim(d.path(), false, &T).unwrap() else {
            panic!("first claim")
        };
        let file = d.path().join("predict.json");
        a.commit(vec![fsio::stage(&file, b"[1]").unwrap()]).unwrap();
        assert_eq!(fs::read(&file).unwrap(), b"[1]");
        // Another process takes the lock over (moved aside, created anew) and writes.
        fs::rename(a.path(), d.path().join("aside")).unwrap();
        let Claim::Held(b) = EpisodeLock::claim(d.path(), false, &T).unwrap() else {
            panic!("second claim")
        };
        b.commit(vec![fsio::stage(&file, b"[1, 2, 3]").unwrap()])
            .unwrap();
        let e = a
            .commit(vec![fsio::stage(&file, b"[1, 2]").unwrap()])
            .unwrap_err();
        let lost = e.downcast_ref::<LockLost>().expect("a LockLost");
        assert!(lost.now.is_some(), "{lost}");
        assert!(
            e.to_string()
                .contains("another process took this episode's lock")
                && e.to_string().contains("left as that process wrote them"),
            "{e}"
        );
        assert_eq!(fs::read(&file).unwrap(), b"[1, 2, 3]", "the winner's file");
        // The same bytes in another file (a lock copied back) are not ours either.
        fs::remove_file(d.path().join("aside")).unwrap();
        drop(a);
        assert!(b.path().exists(), "the loser removes nobody's lock");
        let bytes = fs::read(b.path()).unwrap();
        let info = b.info.clone();
        drop(b);
        fs::write(d.path().join(LOCK_FILE), &bytes).unwrap();
        let fake = EpisodeLock {
            path: d.path().join(LOCK_FILE),
            info,
            file: (0, 0),
            seen: Mutex::new(Instant::now()),
            heartbeat: HEARTBEAT,
        };
        assert!(fake.check().is_err());
        let leftovers: Vec<_> = fs::read_dir(d.path())
            .unwrap()
            .flatten()
            .map(|e| e.file_name())
            .filter(|n| n != "predict.json" && n != LOCK_FILE)
            .collect();
        assert!(
            leftovers.is_empty(),
            "no temporary file left: {leftovers:?}"
        );
    }

    #[test]
    fn a_live_pid_of_this_host_that_stopped_refreshing_is_taken_over() {
        let d = tempfile::tempdir().unwrap();
        let short = LockTiming::new(Duration::from_secs(1), Duration::from_secs(3)).unwrap();
        let mine = LockInfo {
            heartbeat_ms: Some(1000),
            ..LockInfo::mine(&short)
        };
        assert!(create(&d.path().join(LOCK_FILE), &mine).unwrap().is_some());
        assert!(matches!(
            EpisodeLock::claim(d.path(), false, &short).unwrap(),
            Claim::Busy(m) if m.contains("taken over once its heartbeat is 3 s old")
        ));
        let set_age = |age: u64| {
            fs::File::options()
                .append(true)
                .open(d.path().join(LOCK_FILE))
                .unwrap()
                .set_modified(SystemTime::now() - Duration::from_secs(age))
                .unwrap()
        };
        set_age(5);
        let Claim::Held(l) = EpisodeLock::claim(d.path(), false, &short).unwrap() else {
            panic!("a suspended holder's lock is not taken over")
        };
        drop(l);
        // A holder with a slower heartbeat is given three of its own heartbeats, whatever
        // the taker's limit.
        let slow = LockInfo {
            heartbeat_ms: Some(60_000),
            ..LockInfo::mine(&short)
        };
        assert!(create(&d.path().join(LOCK_FILE), &slow).unwrap().is_some());
        set_age(100);
        assert!(matches!(
            EpisodeLock::claim(d.path(), false, &short).unwrap(),
            Claim::Busy(m) if m.contains("3 min old")
        ));
    }

    #[test]
    fn a_pid_is_judged_only_in_the_scope_it_was_taken_in() {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join(LOCK_FILE);
        let busy = |hint: &str| match EpisodeLock::claim(d.path(), false, &T).unwrap() {
            Claim::Busy(m) => assert!(m.contains(hint), "{m}"),
            Claim::Held(_) => panic!("a lock that may be alive was taken over"),
        };
        // Same host name, a pid dead here: in another container (PID namespace), in an
        // earlier boot, or written by an earlier version that recorded neither, it may name
        // a live process. Only its heartbeat can tell.
        for lock in [
            LockInfo {
                pid: u32::MAX - 1,
                pid_ns: Some("pid:[1]".into()),
                ..LockInfo::mine(&T)
            },
            LockInfo {
                pid: u32::MAX - 1,
                boot_id: Some("an earlier boot".into()),
                ..LockInfo::mine(&T)
            },
            LockInfo {
                pid: u32::MAX - 1,
                boot_id: None,
                pid_ns: None,
                pid_start: None,
                ..LockInfo::mine(&T)
            },
        ] {
            fs::write(&path, fsio::to_json_bytes(&lock, 2)).unwrap();
            busy("from another container, PID namespace or boot of this host");
            busy("rerun with --steal-locks");
            fs::remove_file(&path).unwrap();
        }
        // This process's own pid, but another start time: the pid was reused, the holder
        // is gone.
        let reused = LockInfo {
            pid_start: process::me().start.map(|s| s + 1),
            ..LockInfo::mine(&T)
        };
        assert!(reused.pid_start.is_some());
        fs::write(&path, fsio::to_json_bytes(&reused, 2)).unwrap();
        let Claim::Held(l) = EpisodeLock::claim(d.path(), false, &T).unwrap() else {
            panic!("a reused pid kept the lock")
        };
        drop(l);
        // With the right start time it is a live holder, and no --steal-locks is offered.
        let live = LockInfo::mine(&T);
        fs::write(&path, fsio::to_json_bytes(&live, 2)).unwrap();
        match EpisodeLock::claim(d.path(), false, &T).unwrap() {
            Claim::Busy(m) => assert!(!m.contains("--steal-locks"), "{m}"),
            Claim::Held(_) => panic!("a live holder's lock was taken over"),
        }
    }

    #[test]
    fn the_stale_limit_is_at_least_three_heartbeats() {
        assert!(LockTiming::new(Duration::from_secs(60), Duration::from_secs(180)).is_ok());
        let e = LockTiming::new(Duration::from_secs(60), Duration::from_secs(179)).unwrap_err();
        assert!(
            e.contains("--stale-after") && e.contains("at least 3 min"),
            "{e}"
        );
        let e = LockTiming::new(Duration::from_millis(500), Duration::from_secs(9)).unwrap_err();
        assert!(e.contains("--lock-heartbeat"), "{e}");
        assert_eq!(LockTiming::default(), T);
    }

    #[test]
    fn a_folder_or_link_where_the_lock_goes_is_named_for_what_it_is() {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join(LOCK_FILE);
        fs::create_dir(&path).unwrap();
        let e = EpisodeLock::claim(d.path(), false, &T)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("is a folder, not an episode lock") && e.contains("remove it"),
            "{e}"
        );
        assert!(!e.contains("output path"), "{e}");
        fs::remove_dir(&path).unwrap();
        let target = d.path().join("elsewhere.json");
        fs::write(&target, b"{}").unwrap();
        std::os::unix::fs::symlink(&target, &path).unwrap();
        let e = EpisodeLock::claim(d.path(), true, &T)
            .unwrap_err()
            .to_string();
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
