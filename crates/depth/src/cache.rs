//! Depth caches on disk: npz files per frame in the flat layout `DIR/{place}_{id}/frame_{a}'{b}.npz`
//! or the reference layout `DIR/{estimator}/output/{place}_{id}/frame_{a}'{b}.npz`, with maps
//! beside them as `frame_{a}'{b}.png`, and the npz-backed estimators (`ground-truth`, `cache`).

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use anyhow::{anyhow, bail};
use ndarray::Array2;

use super::estimator::{
    DEPTH_HEIGHT, DEPTH_WIDTH, DepthFrame, Estimator, EstimatorInfo, FrameRef, Prepare, Prepared,
    Units,
};
use super::npz::{self, DepthArray};
use agrivln_core::episode::{EpisodeId, TimeKey};
use agrivln_core::fsio::{self, FileError};

/// The file describing a depth folder written by `agrivln depth run`.
pub(crate) const META_FILE: &str = "meta.json";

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
    /// The units of the folder's values, by the one rule every reader uses: its meta.json
    /// says, else `given` (`--units`), else it is refused (a relative map read as metres
    /// would mislead every reader of the numbers).
    pub fn units(&self, given: Option<Units>) -> anyhow::Result<Units> {
        Ok(match (self.meta()?.map(|m| m.units), given) {
            (Some(m), Some(u)) if m != u => bail!(
                "{}: meta.json says the depth is {m}, not {u}; drop --units",
                self.root.display()
            ),
            (Some(m), _) => m,
            (None, Some(u)) => u,
            (None, None) => bail!(
                "{}: no meta.json says what units this depth is in; pass --units metres or --units relative (or write {{\"units\": \"metres\"}} into {})",
                self.root.display(),
                self.root.join(META_FILE).display()
            ),
        })
    }

    /// The folder's meta.json (written by `depth run`, or by hand with at least `units`);
    /// `None` when there is none. One that cannot be read is an error: silently ignoring it
    /// would label the depth with whatever `--units` says.
    pub fn meta(&self) -> Result<Option<DepthMeta>, FileError> {
        let p = self.root.join(META_FILE);
        if fsio::read_optional_bytes(&p, fsio::FileKind::Json)?.is_none() {
            return Ok(None);
        }
        fsio::read_json(&p).map(Some).map_err(|e| {
            FileError::new(
                e.path,
                format!(
                    "{}; a hand-written meta.json needs only {{\"units\": \"metres\"}} or {{\"units\": \"relative\"}}",
                    e.what
                ),
            )
        })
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

/// `meta.json` of a depth folder: what produced it and how fast. Only `units` is required,
/// so a reference cache can be labelled by hand.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DepthMeta {
    /// `onnx`, `ground-truth` or `cache` (`unknown` when a hand-written file omits it).
    #[serde(default = "unknown_estimator")]
    pub estimator: String,
    /// The model file.
    pub model: Option<PathBuf>,
    pub preset: Option<String>,
    /// `tract` or `onnxruntime`.
    pub backend: Option<String>,
    /// Execution providers asked for.
    #[serde(default)]
    pub execution_providers: Vec<String>,
    /// Network input `[height, width]`.
    pub input_size: Option<[usize; 2]>,
    /// Stored depth `[height, width]`.
    #[serde(default = "frame_size")]
    pub output_size: [usize; 2],
    /// `metres` or `relative`.
    pub units: Units,
    /// Frames estimated by the last run (cached ones not counted).
    #[serde(default)]
    pub frames_estimated: usize,
    /// Frames found already cached by the last run.
    #[serde(default)]
    pub frames_cached: usize,
    /// Mean milliseconds per estimated frame (preparation — decoding, resizing or rendering
    /// — plus inference), last run; `null` if none.
    #[serde(default)]
    pub mean_ms_per_frame: Option<f64>,
}

impl DepthMeta {
    /// The description of a folder of `info`'s depth, with the counts of a run that wrote
    /// it; `mean_ms_per_frame` is left out by writers whose output must be the same bytes
    /// every time (`agrivln synth --depth`).
    pub fn from_info(
        info: EstimatorInfo,
        frames_estimated: usize,
        frames_cached: usize,
        mean_ms_per_frame: Option<f64>,
    ) -> DepthMeta {
        DepthMeta {
            estimator: info.kind,
            model: info.model,
            preset: info.preset,
            backend: info.backend,
            execution_providers: info.execution_providers,
            input_size: info.input_size,
            output_size: [DEPTH_HEIGHT, DEPTH_WIDTH],
            units: info.units,
            frames_estimated,
            frames_cached,
            mean_ms_per_frame,
        }
    }
}

impl DepthStore {
    /// Replaces the folder's meta.json atomically.
    pub fn write_meta(&self, meta: &DepthMeta) -> Result<(), FileError> {
        fsio::write_json(&self.root.join(META_FILE), meta, 2)
    }

    /// Refuses to add `info`'s depth to a folder whose meta.json names another source
    /// (mixed sources would be read as one); `flag` is the option that chose the folder.
    pub fn check_same_source(&self, info: &EstimatorInfo, flag: &str) -> anyhow::Result<()> {
        let Some(old) = self.meta()? else {
            return Ok(());
        };
        let same = old.estimator == info.kind
            && old.preset == info.preset
            && old.units == info.units
            && file_name(old.model.as_deref()) == file_name(info.model.as_deref());
        if !same {
            bail!(
                "{}: holds depth from {} ({}, {}); this run uses {} ({}, {}): choose another {flag} so the two are not mixed",
                self.root.join(META_FILE).display(),
                old.preset.as_deref().unwrap_or(&old.estimator),
                file_name(old.model.as_deref()),
                old.units,
                info.preset.as_deref().unwrap_or(&info.kind),
                file_name(info.model.as_deref()),
                info.units
            );
        }
        Ok(())
    }
}

fn file_name(p: Option<&Path>) -> String {
    p.and_then(|p| p.file_name())
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
}

fn unknown_estimator() -> String {
    "unknown".into()
}

fn frame_size() -> [usize; 2] {
    [DEPTH_HEIGHT, DEPTH_WIDTH]
}

/// The estimator for `ground-truth` from a folder: exact depth in metres in the flat layout
/// `DIR/{place}_{id}/frame_{a}'{b}.npz` (e.g. written by `agrivln synth --depth DIR`).
/// Without a folder, [`agrivln_synth::SyntheticEstimator`] renders it on demand.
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
            preparer: Arc::new(NpzPreparer {
                store,
                units,
                warned: Mutex::new(HashSet::new()),
            }),
        }
    }

    /// The `cache` estimator: `dir` in either layout; units from its meta.json, else `units`.
    pub fn cache(
        dir: &Path,
        name: Option<&str>,
        units: Option<Units>,
    ) -> anyhow::Result<NpzEstimator> {
        let store = DepthStore::detect(dir, name)?;
        let units = store.units(units)?;
        Ok(NpzEstimator::new("cache", store, units))
    }

    /// Where the frames are read from.
    pub fn store(&self) -> &DepthStore {
        &self.preparer.store
    }
}

/// The smallest depth array the runner takes: the finest matrix (64×36) needs one pixel per
/// cell; a smaller array would give cells with no pixel of their own.
pub(crate) const MIN_PROMPT_SIZE: (usize, usize) = (36, 64);

/// How far the height/width ratio may be from the frames' 9/16 (518×924 model outputs are
/// 0.3 % off): the matrix and the map are laid over the frame.
const ASPECT_TOLERANCE: f64 = 0.02;

/// Refuses a depth array that cannot stand for a 16:9 frame in a prompt (any size from
/// 36×64 up is sent as stored).
pub(crate) fn check_prompt_shape(path: &Path, (h, w): (usize, usize)) -> Result<(), FileError> {
    let (min_h, min_w) = MIN_PROMPT_SIZE;
    let aspect = h as f64 / w as f64 / (DEPTH_HEIGHT as f64 / DEPTH_WIDTH as f64);
    if h >= min_h && w >= min_w && (aspect - 1.0).abs() <= ASPECT_TOLERANCE {
        return Ok(());
    }
    Err(FileError::new(
        path,
        format!(
            "holds a {h}×{w} depth array; the runner needs H×W of at least {min_h}×{min_w} at the frames' 16:9 aspect (such as {DEPTH_HEIGHT}×{DEPTH_WIDTH}, as `agrivln depth run` writes, or 720×1280): write this frame's depth at one of those sizes"
        ),
    ))
}

/// Counts of values a depth frame should not hold.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct InvalidValues {
    /// Below zero (only counted for metres: relative values may be shifted).
    pub negative: usize,
    /// ±inf.
    pub infinite: usize,
    pub nan: usize,
    /// The first one, `(row, column)`.
    pub first: Option<(usize, usize)>,
}

impl InvalidValues {
    /// Scans a frame.
    pub fn scan(depth: &Array2<f32>, units: Units) -> InvalidValues {
        let mut n = InvalidValues::default();
        for ((y, x), &v) in depth.indexed_iter() {
            let bad = if v.is_nan() {
                n.nan += 1;
                true
            } else if v.is_infinite() {
                n.infinite += 1;
                true
            } else if v < 0.0 && units == Units::Metres {
                n.negative += 1;
                true
            } else {
                false
            };
            if bad && n.first.is_none() {
                n.first = Some((y, x));
            }
        }
        n
    }

    /// `3 negative and 1 infinite values (first at row 0, column 2)`; `None` when clean.
    pub fn describe(&self) -> Option<String> {
        let (y, x) = self.first?;
        let parts: Vec<String> = [
            (self.negative, "negative"),
            (self.infinite, "infinite"),
            (self.nan, "NaN"),
        ]
        .iter()
        .filter(|(n, _)| *n > 0)
        .map(|(n, what)| format!("{n} {what}"))
        .collect();
        Some(format!(
            "{} values (first at row {y}, column {x})",
            parts.join(" and ")
        ))
    }
}

struct NpzPreparer {
    store: DepthStore,
    units: Units,
    /// Episodes already warned about invalid values: one warning per episode is enough.
    warned: Mutex<HashSet<EpisodeId>>,
}

impl NpzPreparer {
    fn warn_invalid(&self, episode: EpisodeId, path: &Path, depth: &Array2<f32>) {
        let Some(what) = InvalidValues::scan(depth, self.units).describe() else {
            return;
        };
        if !self
            .warned
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .insert(episode)
        {
            return;
        }
        agrivln_core::notice::warn(format!(
            "warning: {}: {what} reach the prompt as they are (matrix as Python prints them, white or clipped in the map); check the estimator that wrote it (later frames of {episode} are not reported)",
            path.display()
        ));
    }
}

impl Prepare for NpzPreparer {
    fn prepare(&self, frame: &FrameRef) -> anyhow::Result<Prepared> {
        let path = self.store.npz_path(frame.episode, frame.key);
        let d = npz::read_depth_array(&path)?;
        check_prompt_shape(&path, d.dim())?;
        // The file's own size goes on, as the reference's `read_depth` and `render` take
        // it: its grid samples a 720×1280 array at every 80th pixel, and its map is drawn
        // at 1280×720. Resizing to 360×640 first gave other values and another map.
        // float64 goes on as stored, for the matrix.
        let (data, float64) = match d {
            DepthArray::F64(a) => (a.mapv(|v| v as f32), Some(Arc::new(a))),
            d => (d.into_f32(), None),
        };
        self.warn_invalid(frame.episode, &path, &data);
        Ok(Prepared::Depth(DepthFrame {
            data,
            float64,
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
    fn float64_frames_keep_their_values_for_the_matrix() {
        let dir = tempfile::tempdir().unwrap();
        let id: EpisodeId = "farm_1".parse().unwrap();
        let store = DepthStore::flat(dir.path());
        let d = Array2::from_elem((360, 640), 0.125000001f64);
        let mut buf = std::io::Cursor::new(Vec::new());
        let mut w = ndarray_npy::NpzWriter::new(&mut buf);
        w.add_array("depth", &d).unwrap();
        w.finish().unwrap();
        let p = store.npz_path(id, TimeKey::ZERO);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(&p, buf.into_inner()).unwrap();
        let est = NpzEstimator::new("cache", store, Units::Metres);
        let frame = FrameRef {
            episode: id,
            key: TimeKey::ZERO,
            image: PathBuf::new(),
        };
        let Prepared::Depth(f) = est.preparer().prepare(&frame).unwrap() else {
            panic!("depth")
        };
        let exact = f.float64.expect("float64 kept");
        // As float64 it rounds to 0.13; narrowed to float32 (0.125) it would give 0.12.
        let m = crate::DepthMatrix::sample(&*exact, 16, 9).unwrap();
        assert_eq!(m.values[0][0], 0.13);
        assert_eq!(f.data[[0, 0]], 0.125);
    }

    #[test]
    fn prompt_shapes() {
        let p = Path::new("f.npz");
        for ok in [(360, 640), (36, 64), (720, 1280), (518, 924)] {
            assert!(check_prompt_shape(p, ok).is_ok(), "{ok:?}");
        }
        for bad in [(9, 16), (1, 1), (360, 100), (640, 360), (35, 64)] {
            let e = check_prompt_shape(p, bad).unwrap_err().to_string();
            assert!(e.contains(&format!("{}×{}", bad.0, bad.1)), "{e}");
        }
    }

    #[test]
    fn hand_written_meta_needs_only_units() {
        let dir = tempfile::tempdir().unwrap();
        let store = DepthStore::flat(dir.path());
        assert_eq!(store.meta().unwrap(), None);
        std::fs::write(dir.path().join(META_FILE), r#"{"units": "meters"}"#).unwrap();
        let m = store.meta().unwrap().unwrap();
        assert_eq!((m.units, m.output_size), (Units::Metres, [360, 640]));
        std::fs::write(dir.path().join(META_FILE), "{}").unwrap();
        let e = store.meta().unwrap_err().to_string();
        assert!(
            e.contains("meta.json") && e.contains("\"units\": \"metres\""),
            "{e}"
        );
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
        // The file's own size: the prompt samples and renders it as the reference does.
        assert_eq!((f.data.dim(), f.units), ((36, 64), Units::Relative));
    }
}
