//! `run_status.json`: how an episode's run stands (docs/a2a-format.md, "Run folders"). The
//! evaluator never reads it; the runner's resume, `check` and the viewer do.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::dir::read_optional;
use super::writer::Writer;
use crate::fsio;

/// The per-episode status file.
pub const STATUS_FILE: &str = "run_status.json";

/// How an episode's run stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Steps remain and the run is going (or its process was killed).
    Running,
    /// Steps remain: the run was stopped (`x` in the viewer, Ctrl-C). Running it again
    /// continues where it stopped.
    Stopped,
    /// Every step ran, or the third `[STOP]` ended it.
    Finished,
    /// Ended once the verdict was fixed.
    EarlyExit,
    /// A step failed; `reason` says why. `--resume` retries from that step.
    Failed,
}

/// The contents of `run_status.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunStatus {
    /// Where the episode stands.
    pub status: Status,
    /// The policy that ran it.
    pub method: String,
    /// Predictions written.
    pub steps: usize,
    /// Steps the reference loop would run at most.
    pub steps_total: usize,
    /// Model calls made by this process for the episode.
    pub calls: usize,
    /// Model calls early exit skipped (an upper bound: a third STOP might have ended the
    /// full run sooner).
    pub calls_saved: usize,
    /// Requests re-sent.
    pub retries: u64,
    /// Why it failed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// Each process that wrote steps of the episode (host, batch job, endpoint), oldest
    /// first, the latest [`super::writer::KEPT`]; a resumed episode names every node it ran on.
    /// Absent from files of earlier versions.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub written_by: Vec<Writer>,
    /// The failure will repeat on every episode (server unreachable, unknown model, bad
    /// key): the batch stops. Not stored.
    #[serde(skip)]
    pub fatal: bool,
}

impl RunStatus {
    /// Reads an episode folder's status, if any.
    pub fn load(dir: &Path) -> anyhow::Result<Option<RunStatus>> {
        Ok(read_optional(&dir.join(STATUS_FILE))?)
    }

    /// True when the episode needs no more work.
    pub fn is_done(&self) -> bool {
        matches!(self.status, Status::Finished | Status::EarlyExit)
    }

    /// Writes run_status.json into an episode folder.
    pub fn write(&self, dir: &Path) -> anyhow::Result<()> {
        Ok(self.stage(dir)?.commit()?)
    }

    /// run_status.json staged, for a writer that commits only while it holds the
    /// episode's lock (crates/core/src/run/lock.rs).
    pub fn stage(&self, dir: &Path) -> Result<fsio::Staged, fsio::FileError> {
        fsio::stage(&dir.join(STATUS_FILE), &fsio::to_json_bytes(self, 3))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_status_of_an_earlier_version_loads_and_writes_back_unchanged() {
        let d = tempfile::tempdir().unwrap();
        let old = r#"{
   "status": "finished",
   "method": "fixed",
   "steps": 3,
   "steps_total": 3,
   "calls": 0,
   "calls_saved": 0,
   "retries": 0
}"#;
        std::fs::write(d.path().join(STATUS_FILE), old).unwrap();
        let s = RunStatus::load(d.path()).unwrap().unwrap();
        assert!(s.written_by.is_empty() && s.is_done());
        s.write(d.path()).unwrap();
        let back = std::fs::read_to_string(d.path().join(STATUS_FILE)).unwrap();
        assert!(!back.contains("written_by"), "{back}");
        let mut s = s;
        crate::run::writer::record(
            &mut s.written_by,
            &Writer {
                host: "node1".into(),
                job: Some("77_2".into()),
                endpoint: None,
            },
        );
        s.write(d.path()).unwrap();
        let again = RunStatus::load(d.path()).unwrap().unwrap();
        assert_eq!(again.written_by, s.written_by);
    }
}
