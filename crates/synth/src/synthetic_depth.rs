//! `ground-truth` for synthetic episodes without a depth folder: the exact depth of each
//! frame comes from the synth module (rendered the first time, then read from its cache).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use ndarray::Array2;

use crate::GroundTruth;
use agrivln_core::episode::{EpisodeId, TimeKey};
use agrivln_core::fsio::FileError;
use agrivln_depth::estimator::{
    DepthFrame, Estimator, EstimatorInfo, FrameRef, Prepare, Prepared, Units,
};

/// Exact depth of synthetic episodes, one rebuilt scene per episode folder, shared by threads.
#[derive(Default)]
pub struct SyntheticTruth {
    scenes: Mutex<HashMap<PathBuf, Arc<GroundTruth>>>,
}

impl SyntheticTruth {
    /// An empty set; scenes are rebuilt on first use.
    pub fn new() -> Self {
        Self::default()
    }

    /// The ground truth of the synthetic episode in `dir` (an error for other episodes).
    pub fn episode(&self, dir: &Path) -> Result<Arc<GroundTruth>, FileError> {
        let mut scenes = self.scenes.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(g) = scenes.get(dir) {
            return Ok(g.clone());
        }
        let g = Arc::new(GroundTruth::open(dir)?);
        scenes.insert(dir.to_path_buf(), g.clone());
        Ok(g)
    }

    /// The exact depth of one frame, metres, 360×640.
    pub fn depth(&self, dir: &Path, key: TimeKey) -> Result<Array2<f32>, FileError> {
        self.episode(dir)?.depth(key)
    }
}

/// The episode folder of a frame path `{episode}/frames/frame_{a}'{b}.jpg`.
fn episode_dir(frame: &FrameRef) -> PathBuf {
    frame
        .image
        .parent()
        .and_then(Path::parent)
        .map(Path::to_path_buf)
        .unwrap_or_default()
}

impl Prepare for SyntheticTruth {
    fn prepare(&self, frame: &FrameRef) -> anyhow::Result<Prepared> {
        Ok(Prepared::Depth(DepthFrame {
            data: self.depth(&episode_dir(frame), frame.key)?,
            float64: None,
            units: Units::Metres,
        }))
    }
}

/// The `ground-truth` estimator for synthetic episodes.
pub struct SyntheticEstimator {
    truth: Arc<SyntheticTruth>,
}

impl SyntheticEstimator {
    /// A new estimator with an empty scene cache.
    pub fn new() -> Self {
        SyntheticEstimator {
            truth: Arc::new(SyntheticTruth::new()),
        }
    }
}

impl Default for SyntheticEstimator {
    fn default() -> Self {
        Self::new()
    }
}

impl Estimator for SyntheticEstimator {
    fn info(&self) -> EstimatorInfo {
        EstimatorInfo {
            kind: "ground-truth".into(),
            model: None,
            preset: None,
            backend: None,
            execution_providers: Vec::new(),
            input_size: None,
            units: Units::Metres,
        }
    }

    fn preparer(&self) -> Arc<dyn Prepare> {
        self.truth.clone()
    }

    fn estimate(&mut self, prepared: Prepared) -> anyhow::Result<DepthFrame> {
        match prepared {
            Prepared::Depth(d) => Ok(d),
            Prepared::Tensor(_) => anyhow::bail!("ground truth needs no model input"),
        }
    }
}

/// Ground truth for the synthetic episodes of a dataset, addressed by episode id (for
/// `depth score` without `--truth`).
pub struct SyntheticTruthSet {
    dirs: HashMap<EpisodeId, PathBuf>,
    truth: SyntheticTruth,
}

impl SyntheticTruthSet {
    /// The synthetic episodes among `episodes` (id, folder); others are left out.
    pub fn new(episodes: impl IntoIterator<Item = (EpisodeId, PathBuf)>) -> Self {
        let dirs = episodes
            .into_iter()
            .filter(|(_, d)| crate::ground_truth::read_spec(d).is_ok())
            .collect();
        SyntheticTruthSet {
            dirs,
            truth: SyntheticTruth::new(),
        }
    }

    /// Number of synthetic episodes.
    pub fn len(&self) -> usize {
        self.dirs.len()
    }

    /// True when the dataset has no synthetic episode.
    pub fn is_empty(&self) -> bool {
        self.dirs.is_empty()
    }
}

impl agrivln_depth::score::TruthSource for SyntheticTruthSet {
    fn contains(&self, id: EpisodeId, _key: TimeKey) -> bool {
        self.dirs.contains_key(&id)
    }

    fn read(&self, id: EpisodeId, key: TimeKey) -> anyhow::Result<Array2<f32>> {
        let dir = self
            .dirs
            .get(&id)
            .ok_or_else(|| anyhow::anyhow!("{id} is not a synthetic episode"))?;
        Ok(self.truth.depth(dir, key)?)
    }

    fn describe(&self) -> String {
        "the synthetic episodes' exact depth".into()
    }
}
