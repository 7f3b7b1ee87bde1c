//! One A2A episode folder: info, labels and frames.

use std::path::{Path, PathBuf};

use super::id::{EpisodeId, Place};
use super::info::Info;
use super::label::Labels;
use super::timekey::{MAX_SECONDS, TimeKey};
use crate::fsio::{self, FileError, FileKind};
use crate::problem::Problem;

/// Seconds of frames the reference runs past the label stop (two steps of redundancy).
pub const STEPS_PAST_STOP_SECONDS: f64 = (1.0 / 5.0) * 2.0;

/// Low (2 subtasks) or high (≥ 3) complexity, the paper's split of A2A.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Complexity {
    /// Two subtasks or fewer.
    Low,
    /// Three subtasks or more.
    High,
}

impl Complexity {
    /// The split for a subtask count.
    pub(crate) fn from_count(n: usize) -> Self {
        if n >= 3 {
            Complexity::High
        } else {
            Complexity::Low
        }
    }

    /// `low` or `high`.
    pub fn as_str(self) -> &'static str {
        match self {
            Complexity::Low => "low",
            Complexity::High => "high",
        }
    }
}

/// A loaded episode whose labels are usable for evaluation.
#[derive(Debug, Clone)]
pub struct Episode {
    /// `{place}_{id}`.
    pub id: EpisodeId,
    /// The episode folder.
    pub dir: PathBuf,
    /// info.json.
    pub info: Info,
    /// label.json.
    pub labels: Labels,
}

impl Episode {
    /// Loads info.json and label.json from `dir`, whose name gives the id.
    pub fn load(id: EpisodeId, dir: &Path) -> Result<(Episode, Vec<Problem>), FileError> {
        let (info, mut problems) = Info::load(&dir.join("info.json"))?;
        let (labels, label_warnings) = Labels::load_with_warnings(&dir.join("label.json"))?;
        problems.extend(label_warnings);
        check_frame_files(dir, &step_keys(labels.stop_time().unwrap_or(0.0)))?;
        Ok((
            Episode {
                id,
                dir: dir.to_path_buf(),
                info,
                labels,
            },
            problems,
        ))
    }

    /// The episode was made by `agrivln synth`: its info.json holds the recipe, from which
    /// its exact depth and label maps are rendered (`synth::GroundTruth`). Every reader asks
    /// this, rather than looking for the field itself.
    pub fn is_synthetic(&self) -> bool {
        self.info.raw.get("synth").is_some()
    }

    /// The scene.
    pub fn place(&self) -> Place {
        self.id.place
    }

    /// The instruction text ("" when info.json lacks it).
    pub fn instruction(&self) -> &str {
        self.info.instruction.as_deref().unwrap_or("")
    }

    /// The label stop time `T_stop`; loaded episodes always have one.
    pub fn stop_time(&self) -> f64 {
        self.labels.stop_time().unwrap_or(0.0)
    }

    /// Path of the frame at `key`.
    pub fn frame_path(&self, key: TimeKey) -> PathBuf {
        frame_path(&self.dir, key)
    }

    /// The time keys a method steps through: 0'0, 0'2, … while `t < T_stop + 0.4`.
    pub fn step_keys(&self) -> Vec<TimeKey> {
        step_keys(self.stop_time())
    }

    /// The subtask count used for the complexity split: info.json's explicit count, else
    /// the number of label segments other than `[WAIT]`.
    pub fn subtask_count(&self) -> usize {
        self.info
            .subtask_count
            .unwrap_or_else(|| self.labels.movement_count())
    }

    /// Low or high complexity.
    pub fn complexity(&self) -> Complexity {
        Complexity::from_count(self.subtask_count())
    }
}

/// Refuses, before any command starts on the episode, a frame that is there but is no plain
/// file (a FIFO would block its reader for ever, a link to `/dev/zero` would fill memory) or
/// is over the frame size limit. It only looks at the directory entries (`stat`), never
/// opens a frame: absent frames are for `check` to list and for whoever reads them to report.
pub(crate) fn check_frame_files(dir: &Path, keys: &[TimeKey]) -> Result<(), FileError> {
    if !dir.join("frames").is_dir() {
        return Ok(());
    }
    for &key in keys {
        let path = frame_path(dir, key);
        if let Ok(meta) = std::fs::metadata(&path) {
            fsio::check_regular(&path, &meta)?;
            fsio::check_size(&path, meta.len(), FileKind::Jpeg)?;
        }
    }
    Ok(())
}

/// Path of the frame at `key` inside episode folder `dir`.
pub fn frame_path(dir: &Path, key: TimeKey) -> PathBuf {
    dir.join("frames").join(key.frame_name())
}

/// Step keys for a label stop time, with the reference's loop condition
/// `float(a) + float(b) / 10.0 < T_stop + (1 / FPS) * 2`. Label validation refuses stop
/// times past [`MAX_SECONDS`]; a later one is treated as that bound here all the same, so
/// the list never grows past about 18 000 keys whoever the caller is.
pub fn step_keys(stop_time: f64) -> Vec<TimeKey> {
    // Not `f64::min`, which would turn a NaN stop into the bound.
    let stop = if stop_time > MAX_SECONDS {
        MAX_SECONDS
    } else {
        stop_time
    };
    let max = stop + STEPS_PAST_STOP_SECONDS;
    let mut keys = Vec::new();
    let mut k = Some(TimeKey::ZERO);
    while let Some(key) = k.filter(|k| k.seconds() < max) {
        keys.push(key);
        k = key.checked_next_step();
    }
    keys
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_run_two_past_the_stop() {
        let keys: Vec<String> = step_keys(1.0).iter().map(ToString::to_string).collect();
        assert_eq!(keys, ["0'0", "0'2", "0'4", "0'6", "0'8", "1'0", "1'2"]);
        // A stop between grid points: 1.1 + 0.4 = 1.5 → 1'4 is the last.
        assert_eq!(step_keys(1.1).last().unwrap().to_string(), "1'4");
        assert_eq!(step_keys(0.0).len(), 2);
    }

    #[test]
    fn loading_refuses_frames_that_are_no_plain_file() {
        let d = tempfile::tempdir().unwrap();
        let dir = d.path().join("farm_1");
        std::fs::create_dir_all(dir.join("frames")).unwrap();
        std::fs::write(
            dir.join("info.json"),
            r#"{"instruction": "go", "length": 3}"#,
        )
        .unwrap();
        std::fs::write(
            dir.join("label.json"),
            r#"[{"action": "[FORWARD]", "time_range": [0, 1]}, {"action": "[STOP]", "time_range": [1, 2]}]"#,
        )
        .unwrap();
        let id = "farm_1".parse().unwrap();
        // Absent frames are not this check's business.
        assert!(Episode::load(id, &dir).is_ok());
        std::os::unix::fs::symlink("/dev/zero", dir.join("frames/frame_0'4.jpg")).unwrap();
        let e = Episode::load(id, &dir).unwrap_err();
        assert!(e.path.ends_with("frames/frame_0'4.jpg"), "{e}");
        assert!(e.what.contains("is a device, not a regular file"), "{e}");
        std::fs::remove_file(dir.join("frames/frame_0'4.jpg")).unwrap();
        std::fs::create_dir(dir.join("frames/frame_1'2.jpg")).unwrap();
        let e = Episode::load(id, &dir).unwrap_err();
        assert!(e.what.contains("is a folder"), "{e}");
    }

    #[test]
    fn steps_stop_at_the_bound_whatever_the_stop_time() {
        // 0'0 … 3600'2: 3600.4 s of steps.
        let n = (MAX_SECONDS / 0.2) as usize + 2;
        for stop in [MAX_SECONDS, 1e9, 1e300, f64::INFINITY] {
            let keys = step_keys(stop);
            assert_eq!(keys.len(), n, "{stop}");
            assert_eq!(keys.last().unwrap().to_string(), "3600'2");
        }
        assert!(step_keys(f64::NAN).is_empty());
        assert!(step_keys(-5.0).is_empty());
    }
}
