//! Depth caches on disk: npz files per frame in the flat layout `DIR/{place}_{id}/frame_{a}'{b}.npz`
//! or the reference layout `DIR/{estimator}/output/{place}_{id}/frame_{a}'{b}.npz`, with maps
//! beside them as `frame_{a}'{b}.png`, and the npz-backed estimators (`ground-truth`, `cache`).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{anyhow, bail};
use ndarray::Array2;

use super::estimator::{
    DEPTH_HEIGHT, DEPTH_WIDTH, DepthFrame, Estimator, EstimatorInfo, FrameRef, Prepare, Prepared,
    Units,
};
use super::npz;
use super::preprocess::resize_depth;
use crate::episode::{EpisodeId, TimeKey};
use crate::fsio::{self, FileError};

/// The file describing a depth folder written by `agrivln depth run`.
pub const META_FILE: &str = "meta.json";

/// A folder of per-frame depth npz files, `root/{place}_{id}/frame_{a}'{b}.npz`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DepthStore {
    /// The folder holding the episode folders.
    pub root: PathBuf,
}

impl DepthStore {
    /// The flat layout rooted at `root`.
    pub fn flat(root: impl Into<PathBuf>) -> DepthStore {
        DepthStore { root: root.into() }
    }

    /// The reference layout `base/{estimator}/output`.
    pub fn reference(base: &Path, estimator: &str) -> DepthStore {
        DepthStore::flat(base.join(estimator).join("output"))
    }

    /// Finds the layout of `dir`: `dir/{estimator}/output` when `estimator` is given or when
    /// `dir` holds exactly one `*/output` folder of episodes; else `dir` itself when it holds
    /// episode folders, or `dir/output` (`dir` is one estimator's folder).
    pub fn detect(dir: &Path, estimator: Option<&str>) -> anyhow::Result<DepthStore> {
        if !dir.is_dir() {
            bail!(
                "{}: depth folder not found; expected DIR/{{place}}_{{id}}/frame_{{a}}'{{b}}.npz or DIR/{{estimator}}/output/{{place}}_{{id}}/…",
                dir.display()
            );
        }
        if let Some(est) = estimator {
            let s = DepthStore::reference(dir, est);
            if s.root.is_dir() {
                return Ok(s);
            }
            bail!(
                "{}: no {est}/output folder here (the reference layout {{estimator}}/output/{{place}}_{{id}}/)",
                dir.display()
            );
        }
        if !episode_dirs(dir).is_empty() {
            return Ok(DepthStore::flat(dir));
        }
        if !episode_dirs(&dir.join("output")).is_empty() {
            return Ok(DepthStore::flat(dir.join("output")));
        }
        let mut nested: Vec<String> = std::fs::read_dir(dir)
            .map_err(|e| anyhow!("{}: cannot list folder ({e})", dir.display()))?
            .flatten()
            .filter(|e| !episode_dirs(&e.path().join("output")).is_empty())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        nested.sort();
        match nested.len() {
            1 => Ok(DepthStore::reference(dir, &nested[0])),
            0 => bail!(
                "{}: no depth episodes here; expected DIR/{{place}}_{{id}}/frame_{{a}}'{{b}}.npz or DIR/{{estimator}}/output/{{place}}_{{id}}/…",
                dir.display()
            ),
            _ => bail!(
                "{}: holds several estimators ({}); name one with --cache-name",
                dir.display(),
                nested.join(", ")
            ),
        }
    }

    /// The folder of one episode.
    pub fn episode_dir(&self, id: EpisodeId) -> PathBuf {
        self.root.join(id.to_string())
    }

    /// `…/{place}_{id}/frame_{a}'{b}.npz`.
    pub fn npz_path(&self, id: EpisodeId, key: TimeKey) -> PathBuf {
        self.episode_dir(id).join(format!("frame_{key}.npz"))
    }

    /// `…/{place}_{id}/frame_{a}'{b}.png`, where the reference saves its depth maps.
    pub fn png_path(&self, id: EpisodeId, key: TimeKey) -> PathBuf {
        self.episode_dir(id).join(format!("frame_{key}.png"))
    }

    /// Whether the frame's npz exists.
    pub fn contains(&self, id: EpisodeId, key: TimeKey) -> bool {
        self.npz_path(id, key).is_file()
    }

    /// Reads one frame.
    pub fn read(&self, id: EpisodeId, key: TimeKey) -> Result<Array2<f32>, FileError> {
        npz::read_depth(&self.npz_path(id, key))
    }

    /// Writes one frame atomically.
    pub fn write(&self, id: EpisodeId, key: TimeKey, depth: &Array2<f32>) -> Result<(), FileError> {
        npz::write_depth(&self.npz_path(id, key), depth)
    }

    /// The episodes present, sorted.
    pub fn episodes(&self) -> Vec<EpisodeId> {
        episode_dirs(&self.root)
    }

    /// The frame keys present for one episode, sorted.
    pub fn keys(&self, id: EpisodeId) -> Vec<TimeKey> {
        let mut keys: Vec<TimeKey> = std::fs::read_dir(self.episode_dir(id))
            .into_iter()
            .flatten()
            .flatten()
            .filter_map(|e| {
                let name = e.file_name().to_string_lossy().into_owned();
                name.strip_prefix("frame_")?
                    .strip_suffix(".npz")?
                    .parse()
                    .ok()
            })
            .collect();
        keys.sort();
        keys
    }

    /// The folder's meta.json, when `depth run` wrote one.
    pub fn meta(&self) -> Option<DepthMeta> {
        let p = self.root.join(META_FILE);
        p.is_file().then(|| fsio::read_json(&p).ok()).flatten()
    }
}

fn episode_dirs(dir: &Path) -> Vec<EpisodeId> {
    let mut ids: Vec<EpisodeId> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| e.path().is_dir())
        .filter_map(|e| e.file_name().to_str()?.parse().ok())
        .collect();
    ids.sort();
    ids
}

/// `meta.json` of a depth folder: what produced it and how fast.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DepthMeta {
    /// `onnx`, `ground-truth` or `cache`.
    pub estimator: String,
    /// The model file.
    pub model: Option<PathBuf>,
    /// The preset.
    pub preset: Option<String>,
    /// `tract` or `onnxruntime`.
    pub backend: Option<String>,
    /// Execution providers asked for.
    #[serde(default)]
    pub execution_providers: Vec<String>,
    /// Network input `[height, width]`.
    pub input_size: Option<[usize; 2]>,
    /// Stored depth `[height, width]`.
    pub output_size: [usize; 2],
    /// `metres` or `relative`.
    pub units: Units,
    /// Frames estimated by the last run (cached ones not counted).
    pub frames_estimated: usize,
    /// Frames found already cached by the last run.
    pub frames_cached: usize,
    /// Mean milliseconds per estimated frame (preparation — decoding, resizing or rendering
    /// — plus inference), last run; `null` if none.
    pub mean_ms_per_frame: Option<f64>,
}

/// The estimator for `ground-truth` from a folder: exact depth in metres in the flat layout
/// `DIR/{place}_{id}/frame_{a}'{b}.npz` (e.g. written by `agrivln synth --depth DIR`).
/// Without a folder, [`crate::depth::SyntheticEstimator`] renders it on demand.
pub fn ground_truth_source(depth_dir: &Path) -> anyhow::Result<NpzEstimator> {
    let store = DepthStore::detect(depth_dir, None)?;
    Ok(NpzEstimator::new("ground-truth", store, Units::Metres))
}

/// An estimator that reads finished depth from npz files (ground truth or a cache).
pub struct NpzEstimator {
    kind: String,
    preparer: Arc<NpzPreparer>,
}

impl NpzEstimator {
    /// Reads frames of `store`, labelled with `units`.
    pub fn new(kind: &str, store: DepthStore, units: Units) -> NpzEstimator {
        NpzEstimator {
            kind: kind.into(),
            preparer: Arc::new(NpzPreparer { store, units }),
        }
    }

    /// The `cache` estimator: `dir` in either layout; units from its meta.json, else `units`.
    pub fn cache(
        dir: &Path,
        name: Option<&str>,
        units: Option<Units>,
    ) -> anyhow::Result<NpzEstimator> {
        let store = DepthStore::detect(dir, name)?;
        let units = match (store.meta().map(|m| m.units), units) {
            (Some(m), Some(u)) if m != u => bail!(
                "{}: meta.json says the depth is {m}, not {u}; drop --units",
                store.root.display()
            ),
            (Some(m), _) => m,
            (None, Some(u)) => u,
            (None, None) => bail!(
                "{}: no meta.json says what units this depth is in; pass --units metres or --units relative",
                store.root.display()
            ),
        };
        Ok(NpzEstimator::new("cache", store, units))
    }

    /// Where the frames are read from.
    pub fn store(&self) -> &DepthStore {
        &self.preparer.store
    }
}

struct NpzPreparer {
    store: DepthStore,
    units: Units,
}

impl Prepare for NpzPreparer {
    fn prepare(&self, frame: &FrameRef) -> anyhow::Result<Prepared> {
        let d = self.store.read(frame.episode, frame.key)?;
        Ok(Prepared::Depth(DepthFrame {
            data: resize_depth(d.view(), DEPTH_HEIGHT, DEPTH_WIDTH),
            units: self.units,
        }))
    }
}

impl Estimator for NpzEstimator {
    fn info(&self) -> EstimatorInfo {
        EstimatorInfo {
            kind: self.kind.clone(),
            model: Some(self.preparer.store.root.clone()),
            preset: None,
            backend: None,
            execution_providers: Vec::new(),
            input_size: None,
            units: self.preparer.units,
        }
    }

    fn preparer(&self) -> Arc<dyn Prepare> {
        self.preparer.clone()
    }

    fn estimate(&mut self, prepared: Prepared) -> anyhow::Result<DepthFrame> {
        match prepared {
            Prepared::Depth(d) => Ok(d),
            Prepared::Tensor(_) => bail!("npz estimators take depth, not image tensors"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_both_layouts() {
        let dir = tempfile::tempdir().unwrap();
        let id: EpisodeId = "farm_1".parse().unwrap();
        let key: TimeKey = "1'2".parse().unwrap();
        let nested = DepthStore::reference(dir.path(), "depth_pro");
        let d = Array2::from_elem((360, 640), 4.0f32);
        nested.write(id, key, &d).unwrap();
        assert!(
            nested
                .npz_path(id, key)
                .ends_with("depth_pro/output/farm_1/frame_1'2.npz")
        );
        let found = DepthStore::detect(dir.path(), None).unwrap();
        assert_eq!(found, nested);
        assert_eq!(found.keys(id), [key]);
        assert_eq!(found.episodes(), [id]);
        let flat = DepthStore::detect(&dir.path().join("depth_pro/output"), None).unwrap();
        assert_eq!(flat.read(id, key).unwrap(), d);
        // One estimator's folder, given itself.
        let own = DepthStore::detect(&dir.path().join("depth_pro"), None).unwrap();
        assert_eq!(own, nested);
        DepthStore::reference(dir.path(), "da_v2")
            .write(id, key, &d)
            .unwrap();
        let e = DepthStore::detect(dir.path(), None)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("da_v2, depth_pro") && e.contains("--cache-name"),
            "{e}"
        );
        assert!(DepthStore::detect(dir.path(), Some("da_v2")).is_ok());
    }

    #[test]
    fn cache_needs_units() {
        let dir = tempfile::tempdir().unwrap();
        let id: EpisodeId = "farm_1".parse().unwrap();
        DepthStore::flat(dir.path())
            .write(id, TimeKey::ZERO, &Array2::from_elem((36, 64), 1.0f32))
            .unwrap();
        let e = NpzEstimator::cache(dir.path(), None, None)
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("--units"), "{e}");
        let mut est = NpzEstimator::cache(dir.path(), None, Some(Units::Relative)).unwrap();
        let f = est
            .estimate_frame(&FrameRef {
                episode: id,
                key: TimeKey::ZERO,
                image: PathBuf::new(),
            })
            .unwrap();
        assert_eq!((f.data.dim(), f.units), ((360, 640), Units::Relative));
    }
}
