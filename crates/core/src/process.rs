//! Whether the process a file names (a lock's holder, a temporary file's writer) is gone.
//!
//! A process id means something only where it was taken: on one machine, during one boot,
//! inside one PID namespace. Two jobs sharing a run folder may be on two machines with the
//! same host name, in two containers on one machine (Apptainer `--containall`, Docker: same
//! host name, other PID namespace), or on one machine before and after a reboot (the old id
//! now names an unrelated program). So a file records its writer's [`Scope`] (host name,
//! boot id, PID namespace) and the process's start time, and a holder is judged by its pid
//! only when the scope is provably this process's own; anywhere else it is [`Holder::Unknown`]
//! and only its heartbeat (or the file's age) can tell.

use std::path::Path;
use std::sync::OnceLock;

/// Where a process id is valid.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Scope {
    /// The host name (the UTS namespace's).
    pub host: String,
    /// The kernel's id of this boot (`/proc/sys/kernel/random/boot_id`).
    pub boot_id: Option<String>,
    /// The PID namespace, as `/proc/self/ns/pid` names it (`pid:[4026531836]`); `None` when
    /// this process cannot read its own pids in `/proc` (a PID namespace without its own
    /// `/proc` mounted), where no pid can be looked up.
    pub pid_ns: Option<String>,
}

impl Scope {
    /// Whether pids in this scope can be looked up by this process.
    pub fn provable(&self) -> bool {
        self.boot_id.is_some() && self.pid_ns.is_some()
    }
}

/// This process: its scope, its start time, and the short tag of its scope that
/// temporary file names carry.
#[derive(Debug)]
pub struct Me {
    /// Where this process's pid is valid.
    pub scope: Scope,
    /// When this process started (clock ticks since boot, `/proc/self/stat`).
    pub start: Option<u64>,
    /// [`Scope`] in eight hex digits, `u` when it is not provable.
    pub tag: String,
}

/// This process, read once: the host name is the one it started under.
pub fn me() -> &'static Me {
    static ME: OnceLock<Me> = OnceLock::new();
    ME.get_or_init(|| {
        let scope = Scope {
            host: host_name(),
            boot_id: read_trimmed(Path::new("/proc/sys/kernel/random/boot_id")),
            pid_ns: own_pid_namespace(),
        };
        let tag = tag_of(&scope);
        Me {
            start: start_time(std::process::id()),
            scope,
            tag,
        }
    })
}

/// The tag of a scope: a hash of its three parts, so that names stay short.
fn tag_of(scope: &Scope) -> String {
    match (&scope.boot_id, &scope.pid_ns) {
        (Some(boot), Some(ns)) => {
            let h = crate::hash::text_hash(format!("{}\0{boot}\0{ns}", scope.host).as_bytes());
            let hex = h.rsplit(':').next().unwrap_or(&h);
            hex[..hex.len().min(8)].to_string()
        }
        _ => "u".to_string(),
    }
}

/// The PID namespace, if `/proc` shows this process under its own pid: after
/// `unshare --pid` without a new `/proc`, `/proc/self` is the parent namespace's view,
/// and every pid looked up there would be another process's.
fn own_pid_namespace() -> Option<String> {
    let shown = std::fs::read_link("/proc/self").ok()?;
    if shown.to_str()? != std::process::id().to_string() {
        return None;
    }
    std::fs::read_link("/proc/self/ns/pid")
        .ok()
        .and_then(|p| p.to_str().map(str::to_string))
}

/// This machine's host name (the UTS namespace's), `localhost` when none is set.
pub fn host_name() -> String {
    read_trimmed(Path::new("/proc/sys/kernel/hostname"))
        .or_else(|| read_trimmed(Path::new("/etc/hostname")))
        .unwrap_or_else(|| "localhost".to_string())
}

/// Whether `/proc` lists a process with this id (of this process's own PID namespace only
/// when [`Scope::provable`]).
fn pid_listed(pid: u32) -> bool {
    pid != 0 && Path::new("/proc").join(pid.to_string()).exists()
}

fn read_trimmed(path: &Path) -> Option<String> {
    let s = std::fs::read_to_string(path).ok()?;
    let s = s.trim();
    (!s.is_empty()).then(|| s.to_string())
}

/// When process `pid` started, in clock ticks since boot (field 22 of `/proc/PID/stat`,
/// counted after the command name, which may hold spaces and parentheses).
pub fn start_time(pid: u32) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    start_time_of(&stat)
}

fn start_time_of(stat: &str) -> Option<u64> {
    let after_name = &stat[stat.rfind(')')? + 1..];
    // Fields 3 onwards follow the name: the start time is the 20th of them.
    after_name.split_whitespace().nth(19)?.parse().ok()
}

/// What can be said of a process named by a file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Holder {
    /// In this process's own scope, and running (with the recorded start time, when one is).
    Alive,
    /// In this process's own scope, and gone: no such pid, or the pid now belongs to a
    /// process started at another time.
    Dead,
    /// In another scope (another host, boot or PID namespace), or one that cannot be
    /// proven to be this one's: only a heartbeat can tell.
    Unknown,
}

/// Judges process `pid` of `scope`, started at `start` when that was recorded.
pub fn judge(scope: &Scope, pid: u32, start: Option<u64>) -> Holder {
    let mine = &me().scope;
    if !mine.provable() || scope != mine {
        return Holder::Unknown;
    }
    if !pid_listed(pid) {
        return Holder::Dead;
    }
    match start {
        Some(s) if start_time(pid).is_some_and(|now| now != s) => Holder::Dead,
        _ => Holder::Alive,
    }
}

/// Judges the writer of a temporary file whose name carries `pid` and scope tag `tag`
/// (`None`: a name written before names carried one). The tag stands for the whole scope,
/// so a match is this process's own scope; a writer's start time is not in the name, so a
/// reused pid reads as alive (its file is kept, never wrongly removed).
pub fn judge_tagged(tag: Option<&str>, pid: u32) -> Holder {
    let m = me();
    match tag {
        Some(t) if m.scope.provable() && t == m.tag => {
            if pid_listed(pid) {
                Holder::Alive
            } else {
                Holder::Dead
            }
        }
        _ => Holder::Unknown,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_start_time_is_read_past_a_name_with_spaces_and_parentheses() {
        let stat =
            "4242 (a (b) c) S 1 4242 4242 0 -1 4194560 99 0 0 0 0 0 0 0 20 0 1 0 987654 1000 10";
        assert_eq!(start_time_of(stat), Some(987654));
        assert_eq!(start_time_of("4242 (x) S 1"), None);
        assert_eq!(start_time_of("no name"), None);
        assert!(start_time(std::process::id()).is_some());
    }

    #[test]
    fn only_this_scope_is_judged_by_pid() {
        let m = me();
        assert!(
            m.scope.provable(),
            "/proc shows this process's own pids: {m:?}"
        );
        let here = m.scope.clone();
        let pid = std::process::id();
        assert_eq!(judge(&here, pid, m.start), Holder::Alive);
        assert_eq!(judge(&here, pid, None), Holder::Alive);
        // The same pid started at another time is another process: the old one is gone.
        assert_eq!(judge(&here, pid, m.start.map(|s| s + 1)), Holder::Dead);
        assert_eq!(judge(&here, 0, None), Holder::Dead);
        assert_eq!(judge(&here, u32::MAX - 1, None), Holder::Dead);
        for other in [
            Scope {
                host: format!("{}-other", here.host),
                ..here.clone()
            },
            Scope {
                boot_id: Some("another boot".into()),
                ..here.clone()
            },
            Scope {
                pid_ns: Some("pid:[1]".into()),
                ..here.clone()
            },
            Scope {
                pid_ns: None,
                ..here.clone()
            },
        ] {
            // Even a pid that is dead here says nothing of a process elsewhere.
            assert_eq!(
                judge(&other, u32::MAX - 1, None),
                Holder::Unknown,
                "{other:?}"
            );
            assert_eq!(judge(&other, pid, m.start), Holder::Unknown, "{other:?}");
        }
        assert_eq!(judge_tagged(Some(&m.tag), pid), Holder::Alive);
        assert_eq!(judge_tagged(Some(&m.tag), u32::MAX - 1), Holder::Dead);
        assert_eq!(
            judge_tagged(Some("0badc0de"), u32::MAX - 1),
            Holder::Unknown
        );
        assert_eq!(judge_tagged(None, u32::MAX - 1), Holder::Unknown);
        assert_eq!(m.tag.len(), 8);
        assert!(!host_name().is_empty());
        assert_ne!(
            tag_of(&here),
            tag_of(&Scope {
                boot_id: Some("b".into()),
                ..here.clone()
            })
        );
    }
}
