//! What the viewer shows, loaded once at start: the dataset's episodes, each run's files and
//! scores (through `eval::score_episode`, never re-implemented), and where depth lives.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::depth::cache::DepthStore;
use crate::episode::{Dataset, Episode, EpisodeId, TimeKey};
use crate::eval::{EpisodeScore, Params, Protocol, score_episode};
use crate::fsio::FileError;
use crate::run::{EpisodeRun, EvalRun, RunDir};

use super::depth_adapter::Units;

/// One run's files for one episode.
#[derive(Debug, Clone)]
pub enum RunEpisode {
    /// Files read and scored.
    Loaded {
        /// The files.
        run: Box<EpisodeRun>,
        /// The evaluator's verdict.
        score: Box<EpisodeScore>,
    },
    /// A file in the episode's run folder could not be read.
    Broken(String),
}

/// A run folder given with `--run`.
#[derive(Debug, Clone)]
pub struct RunData {
    /// The experiment name (folder name).
    pub name: String,
    /// The folder.
    pub root: PathBuf,
    /// Its episodes that the dataset has.
    pub episodes: BTreeMap<EpisodeId, RunEpisode>,
    /// Its episode folders the dataset lacks.
    pub unknown: Vec<EpisodeId>,
}

impl RunData {
    /// Reads every episode of `root` that `episodes` holds, and scores it.
    pub fn load(root: &Path, episodes: &[Episode]) -> Result<RunData, FileError> {
        let dir = RunDir::open(root)?;
        let (ids, _) = dir.episodes();
        let mut out = BTreeMap::new();
        let mut unknown = Vec::new();
        for id in ids {
            let Some(ep) = episodes.iter().find(|e| e.id == id) else {
                unknown.push(id);
                continue;
            };
            let entry = match EpisodeRun::load(&dir.episode_dir(id)) {
                Ok(run) => {
                    let score = score(ep, &run);
                    RunEpisode::Loaded {
                        run: Box::new(run),
                        score: Box::new(score),
                    }
                }
                Err(e) => RunEpisode::Broken(e.to_string()),
            };
            out.insert(id, entry);
        }
        Ok(RunData {
            name: dir.name,
            root: root.to_path_buf(),
            episodes: out,
            unknown,
        })
    }

    /// The loaded files and score of an episode, if the run has them.
    pub fn get(&self, id: EpisodeId) -> Option<(&EpisodeRun, &EpisodeScore)> {
        match self.episodes.get(&id)? {
            RunEpisode::Loaded { run, score } => Some((run, score)),
            RunEpisode::Broken(_) => None,
        }
    }
}

/// Scores an episode's run files with the A2A protocol.
pub fn score(ep: &Episode, run: &EpisodeRun) -> EpisodeScore {
    score_episode(
        ep,
        Some(&EvalRun::from(run)),
        &Params::default(),
        Protocol::A2a,
    )
}

/// The dataset's episodes: the loaded ones and those whose files are unusable.
#[derive(Debug, Clone, Default)]
pub struct Episodes {
    /// Loaded, in dataset order.
    pub loaded: Vec<Episode>,
    /// Episodes that could not be loaded, with why.
    pub broken: Vec<(EpisodeId, String)>,
}

impl Episodes {
    /// Loads every episode of a dataset.
    pub fn load(dataset: &Dataset) -> Episodes {
        let mut e = Episodes::default();
        for (dir, r) in dataset.episodes.iter().zip(dataset.load_all()) {
            match r {
                Ok((ep, _)) => e.loaded.push(ep),
                Err(err) => e.broken.push((dir.id, err.to_string())),
            }
        }
        e
    }
}

/// Where one step's depth comes from.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum DepthRef {
    /// An npz file (`key` "depth").
    Npz(PathBuf),
    /// The exact depth of a synthetic episode, rendered (then cached) by the synth module.
    Synthetic {
        /// The episode folder.
        dir: PathBuf,
        /// The step.
        key: TimeKey,
    },
}

impl DepthRef {
    /// A path naming this depth uniquely (the npz itself, or a name beside the frame), for
    /// caches and messages.
    pub fn cache_path(&self) -> PathBuf {
        match self {
            DepthRef::Npz(p) => p.clone(),
            DepthRef::Synthetic { dir, key } => {
                dir.join("ground-truth").join(format!("frame_{key}.npz"))
            }
        }
    }
}

/// Where depth arrays come from: `--depth DIR` (either layout, found once by
/// [`DepthStore::detect`]); without a folder, synthetic episodes still show their exact
/// depth.
#[derive(Debug, Clone)]
pub struct DepthSource {
    /// The npz folder.
    pub store: Option<DepthStore>,
    /// Without a folder, use the synthetic episodes' ground truth.
    pub synthetic: bool,
    /// The units of the values, by the runner's rule ([`DepthStore::units`]); ground truth
    /// is metres.
    pub units: Units,
}

impl Default for DepthSource {
    fn default() -> Self {
        DepthSource {
            store: None,
            synthetic: true,
            units: Units::Metres,
        }
    }
}

impl DepthSource {
    /// The source for `--depth DIR [--estimator NAME] [--units U]`, its layout and units
    /// found now (a folder without depth episodes, or one whose units nothing states, is an
    /// error); without a folder, ground truth only.
    pub fn open(
        dir: Option<&Path>,
        estimator: Option<&str>,
        units: Option<Units>,
    ) -> anyhow::Result<DepthSource> {
        if estimator.is_some() && dir.is_none() {
            anyhow::bail!(
                "--estimator needs --depth DIR: the viewer shows cached depth from DIR/{{estimator}}/output/{{place}}_{{id}}/ and does not run estimators itself"
            );
        }
        let store = dir.map(|d| DepthStore::detect(d, estimator)).transpose()?;
        let units = match &store {
            Some(s) => s.units(units)?,
            None => Units::Metres,
        };
        Ok(DepthSource {
            store,
            synthetic: true,
            units,
        })
    }

    /// The npz of a step, or `None` without a depth folder.
    pub fn path(&self, id: EpisodeId, key: TimeKey) -> Option<PathBuf> {
        Some(self.store.as_ref()?.npz_path(id, key))
    }

    /// The depth of a step of `ep`: from the folder, or the ground truth of a synthetic
    /// episode; `None` when neither applies.
    pub fn locate(&self, ep: &Episode, key: TimeKey) -> Option<DepthRef> {
        if let Some(p) = self.path(ep.id, key) {
            return Some(DepthRef::Npz(p));
        }
        (self.synthetic && ep.info.raw.get("synth").is_some()).then(|| DepthRef::Synthetic {
            dir: ep.dir.clone(),
            key,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_follow_the_runners_rule() {
        let d = tempfile::tempdir().unwrap();
        // A name that used to be guessed as metres: without meta.json or --units, refused.
        let dir = d.path().join("my-model");
        std::fs::create_dir_all(dir.join("farm_1")).unwrap();
        let e = DepthSource::open(Some(&dir), None, None).unwrap_err();
        assert!(format!("{e}").contains("pass --units metres"), "{e}");
        let src = DepthSource::open(Some(&dir), None, Some(Units::Relative)).unwrap();
        assert_eq!(src.units, Units::Relative);
        let meta = crate::depth::cache::DepthMeta {
            estimator: "onnx".into(),
            model: None,
            preset: Some("custom".into()),
            backend: Some("tract".into()),
            execution_providers: Vec::new(),
            input_size: None,
            output_size: [360, 640],
            units: crate::depth::Units::Relative,
            frames_estimated: 1,
            frames_cached: 0,
            mean_ms_per_frame: None,
        };
        crate::fsio::write_json(&dir.join("meta.json"), &meta, 2).unwrap();
        assert_eq!(
            DepthSource::open(Some(&dir), None, None).unwrap().units,
            Units::Relative
        );
        assert!(DepthSource::open(Some(&dir), None, Some(Units::Metres)).is_err());
        assert_eq!(DepthSource::default().units, Units::Metres);
    }
}
