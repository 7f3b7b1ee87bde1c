//! Which episodes of a run have not ended, as `eval` and `check --run` name them: it reads
//! both the lock (`lock.rs`) and run_status.json (`status.rs`), which is why it is neither.

use std::path::Path;

use super::status::{RunStatus, Status};

/// Why an episode folder does not hold a whole episode, as `eval` and `check --run` name
/// it: its lock is there (a process runs it, or was killed or suspended while it did), or
/// its run_status.json says it has not ended (`running`, `stopped`, `failed`). `None` for
/// an episode that ended, or a folder of the reference tools (no status, no lock).
pub fn unfinished(dir: &Path) -> Option<String> {
    let lock = super::lock::describe(dir);
    let status = RunStatus::load(dir).ok().flatten().filter(|s| !s.is_done());
    let said = status.as_ref().map(|s| {
        let at = format!("at step {} of {}", s.steps, s.steps_total);
        match s.status {
            Status::Failed => format!(
                "failed {at}{}",
                s.reason
                    .as_deref()
                    .map(|r| format!(" ({})", clip(r, 120)))
                    .unwrap_or_default()
            ),
            Status::Stopped => format!("stopped {at}"),
            _ => format!("running {at}"),
        }
    });
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    match (lock, said) {
        (Some(l), Some(s)) => Some(format!("{name}: {l}; {s}")),
        (Some(l), None) => Some(format!("{name}: {l}")),
        (None, Some(s)) if status.is_some_and(|s| s.status == Status::Running) => Some(format!(
            "{name}: {s}, and no process holds its lock (its process was killed); `agrivln run --resume` finishes it"
        )),
        (None, Some(s)) => Some(format!("{name}: {s}; `agrivln run --resume` finishes it")),
        (None, None) => None,
    }
}

/// What to say of the dataset episodes an agrivln run (one with run.json) has no folder
/// for: a run of part of the dataset (`--episodes`) has none for the rest, but a task cut
/// short before it got to its later episodes leaves none either, and nothing else tells
/// the two apart. Folders of the reference tools get no such hint.
pub const NOT_STARTED: &str = "if the run was meant to cover them, no process got to them (a task cancelled early, or not run yet): running the same `agrivln run` again runs them";

/// The first `n` characters of a reason (a server's message may be long).
fn clip(s: &str, n: usize) -> String {
    match s.char_indices().nth(n) {
        Some((i, _)) => format!("{}…", &s[..i]),
        None => s.to_string(),
    }
}
