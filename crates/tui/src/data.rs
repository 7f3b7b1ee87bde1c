//! What the viewer shows: the dataset's episodes, each run's scores (through
//! `eval::score_episode`, never re-implemented), and where depth lives. A run's files are
//! read in full only for the episode in view; the browser needs only the verdicts, which a
//! background scorer ([`spawn_scorer`]) fills in after the browser is up, so a benchmark-sized
//! tree opens at once and stays small in memory.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use agrivln_core::episode::{Dataset, Episode, EpisodeId, TimeKey};
use agrivln_core::fsio::FileError;
use agrivln_core::run::{EpisodeRun, EvalRun, RunDir, RunStatus, Writer};
use agrivln_depth::cache::DepthStore;
use agrivln_eval::{EpisodeScore, Params, Protocol, score_episode};

use super::depth_adapter::Units;

/// One run's files for one episode.
#[derive(Debug, Clone)]
pub enum RunEpisode {
    /// Files read and scored (the episode in view, or a live run's).
    Loaded {
        /// The files.
        run: Box<EpisodeRun>,
        /// The evaluator's verdict.
        score: Box<EpisodeScore>,
    },
    /// Scored; the files are read again when the episode is opened.
    Scored(Box<EpisodeScore>),
    /// Not scored yet: the background scorer is on its way.
    Pending,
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
    /// Who wrote each episode read in full (host, job, endpoint, from its run_status.json);
    /// why not, when that file cannot be read.
    pub written_by: BTreeMap<EpisodeId, Result<Vec<Writer>, String>>,
}

impl RunData {
    /// Lists the episode folders of `root` that `episodes` holds, each waiting for its
    /// score (nothing is read beyond the folder listing).
    pub fn open(root: &Path, episodes: &[Episode]) -> Result<RunData, FileError> {
        let dir = RunDir::open(root)?;
        let (ids, _) = dir.episodes();
        let known: std::collections::HashSet<EpisodeId> = episodes.iter().map(|e| e.id).collect();
        let mut out = BTreeMap::new();
        let mut unknown = Vec::new();
        for id in ids {
            if known.contains(&id) {
                out.insert(id, RunEpisode::Pending);
            } else {
                unknown.push(id);
            }
        }
        Ok(RunData {
            name: dir.name,
            root: root.to_path_buf(),
            episodes: out,
            unknown,
            written_by: BTreeMap::new(),
        })
    }

    /// [`RunData::open`], then every episode scored now (a live run's folder).
    pub fn load(root: &Path, episodes: &[Episode]) -> Result<RunData, FileError> {
        let mut r = RunData::open(root, episodes)?;
        for ep in episodes {
            if r.episodes.contains_key(&ep.id) {
                let s = score_folder(ep, &r.root.join(ep.id.to_string()));
                r.set_score(ep.id, s);
            }
        }
        Ok(r)
    }

    /// Keeps a score from the scorer (an entry read in full meanwhile is left alone).
    pub(crate) fn set_score(&mut self, id: EpisodeId, s: Result<EpisodeScore, String>) {
        if let Some(e) = self.episodes.get_mut(&id)
            && matches!(e, RunEpisode::Pending)
        {
            *e = match s {
                Ok(s) => RunEpisode::Scored(Box::new(s)),
                Err(why) => RunEpisode::Broken(why),
            };
        }
    }

    /// Reads the files of `ep` in full (the episode being opened) and scores them.
    pub(crate) fn read_episode(&mut self, ep: &Episode) {
        let Some(e) = self.episodes.get_mut(&ep.id) else {
            return;
        };
        if matches!(e, RunEpisode::Loaded { .. }) {
            return;
        }
        let dir = self.root.join(ep.id.to_string());
        self.written_by.insert(ep.id, writers(&dir));
        *e = match EpisodeRun::load(&dir) {
            Ok(run) => {
                let s = score(ep, &run);
                RunEpisode::Loaded {
                    run: Box::new(run),
                    score: Box::new(s),
                }
            }
            Err(err) => RunEpisode::Broken(err.to_string()),
        };
    }

    /// Drops the files of an episode read in full, keeping its score.
    pub(crate) fn forget_files(&mut self, id: EpisodeId) {
        if let Some(e) = self.episodes.get_mut(&id)
            && let RunEpisode::Loaded { score, .. } = e
        {
            *e = RunEpisode::Scored(score.clone());
        }
        self.written_by.remove(&id);
    }

    /// The loaded files and score of an episode, if the run has them read.
    pub fn get(&self, id: EpisodeId) -> Option<(&EpisodeRun, &EpisodeScore)> {
        match self.episodes.get(&id)? {
            RunEpisode::Loaded { run, score } => Some((run, score)),
            _ => None,
        }
    }

    /// The score of an episode, once known.
    pub fn score(&self, id: EpisodeId) -> Option<&EpisodeScore> {
        match self.episodes.get(&id)? {
            RunEpisode::Loaded { score, .. } | RunEpisode::Scored(score) => Some(score),
            _ => None,
        }
    }

    /// Episodes still waiting for their score.
    pub fn pending(&self) -> usize {
        self.episodes
            .values()
            .filter(|e| matches!(e, RunEpisode::Pending))
            .count()
    }
}

/// The writers an episode folder's run_status.json names (none without the file).
pub(crate) fn writers(dir: &Path) -> Result<Vec<Writer>, String> {
    RunStatus::load(dir)
        .map(|s| s.map(|s| s.written_by).unwrap_or_default())
        .map_err(|e| format!("{e:#}"))
}

/// Scores an episode's run folder from what evaluation reads (no thoughts).
pub(crate) fn score_folder(ep: &Episode, dir: &Path) -> Result<EpisodeScore, String> {
    let run = EvalRun::load(dir).map_err(|e| e.to_string())?;
    Ok(score_episode(
        ep,
        Some(&run),
        &Params::default(),
        Protocol::A2a,
    ))
}

/// A score computed by the background scorer: run index, episode, verdict.
pub type Scored = (usize, EpisodeId, Result<EpisodeScore, String>);

/// Scores every pending episode of `runs` on a background thread (both cores through
/// rayon), handing each verdict to `sink` as it is made; stops when `sink` returns false.
pub fn spawn_scorer(
    runs: Vec<(usize, PathBuf, Vec<EpisodeId>)>,
    episodes: Vec<Episode>,
    sink: impl Fn(Scored) -> bool + Send + Sync + 'static,
) {
    use rayon::prelude::*;
    let by_id: std::collections::HashMap<EpisodeId, Episode> =
        episodes.into_iter().map(|e| (e.id, e)).collect();
    let _ = std::thread::Builder::new()
        .name("agrivln-scores".into())
        .spawn(move || {
            // Episode by episode across the runs, so a row's cells fill in together.
            let jobs: Vec<(usize, &PathBuf, EpisodeId)> = {
                let mut v: Vec<_> = runs
                    .iter()
                    .flat_map(|(i, root, ids)| ids.iter().map(move |id| (*i, root, *id)))
                    .collect();
                v.sort_by_key(|(i, _, id)| (*id, *i));
                v
            };
            let _ = jobs.par_iter().try_for_each(|(i, root, id)| {
                let Some(ep) = by_id.get(id) else {
                    return Ok(());
                };
                let s = score_folder(ep, &root.join(id.to_string()));
                if sink((*i, *id, s)) { Ok(()) } else { Err(()) }
            });
        });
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
    pub(crate) fn cache_path(&self) -> PathBuf {
        match self {
            DepthRef::Npz(p) => p.clone(),
            DepthRef::Synthetic { dir, key } => {
                dir.join("ground-truth").join(format!("frame_{key}.npz"))
            }
        }
    }
}

/// Where depth arrays come from: `--depth-dir DIR` (either layout, found once by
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
    /// The source for `--depth-dir DIR [--estimator NAME] [--units U]`, its layout and units
    /// found now (a folder without depth episodes, or one whose units nothing states, is an
    /// error); without a folder, ground truth only.
    pub fn open(
        dir: Option<&Path>,
        estimator: Option<&str>,
        units: Option<Units>,
    ) -> anyhow::Result<DepthSource> {
        if estimator.is_some() && dir.is_none() {
            anyhow::bail!(
                "--estimator needs --depth-dir DIR: the viewer shows cached depth from DIR/{{estimator}}/output/{{place}}_{{id}}/ and does not run estimators itself"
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
    pub(crate) fn locate(&self, ep: &Episode, key: TimeKey) -> Option<DepthRef> {
        if let Some(p) = self.path(ep.id, key) {
            return Some(DepthRef::Npz(p));
        }
        (self.synthetic && ep.is_synthetic()).then(|| DepthRef::Synthetic {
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
        let meta = agrivln_depth::cache::DepthMeta {
            estimator: "onnx".into(),
            model: None,
            preset: Some("custom".into()),
            backend: Some("tract".into()),
            execution_providers: Vec::new(),
            input_size: None,
            output_size: [360, 640],
            units: agrivln_depth::Units::Relative,
            frames_estimated: 1,
            frames_cached: 0,
            mean_ms_per_frame: None,
        };
        agrivln_core::fsio::write_json(&dir.join("meta.json"), &meta, 2).unwrap();
        assert_eq!(
            DepthSource::open(Some(&dir), None, None).unwrap().units,
            Units::Relative
        );
        assert!(DepthSource::open(Some(&dir), None, Some(Units::Metres)).is_err());
        assert_eq!(DepthSource::default().units, Units::Metres);
    }
}
