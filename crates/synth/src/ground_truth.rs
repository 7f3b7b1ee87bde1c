//! Ground-truth depth for synthetic episodes, on demand: the exact depth of a frame comes
//! from a cache if it is there, otherwise it is rendered from the episode's recipe (the
//! `"synth"` field of info.json), written to the cache atomically, and returned.
//!
//! Cache root: `$AGRIVLN_CACHE`, else `$XDG_CACHE_HOME/agrivln`, else `~/.cache/agrivln`.
//! Layout: `{root}/ground-truth/{scene}-{complexity}-s{seed}-v{version}/{place}_{id}/frame_{a}'{b}.npz`
//! (the reference depth-cache layout below the recipe's folder). The folder has a size
//! budget, least recently used files going first (see `cache_budget`).

use std::path::{Path, PathBuf};

use ndarray::Array2;

use super::cache_budget;
use super::spec::{SynthEpisode, SynthSpec};
use super::writer::depth_path;
use agrivln_core::episode::dataset::dir_name;
use agrivln_core::episode::{EpisodeId, Info, TimeKey};
use agrivln_core::fsio::FileError;
use agrivln_depth::npz::{read_depth, write_depth};

/// The estimator name later issues use for this depth.
pub(crate) const ESTIMATOR: &str = "ground-truth";

/// The agrivln cache root (see the module docs).
pub fn cache_root() -> PathBuf {
    let var = |k: &str| {
        std::env::var_os(k)
            .filter(|v| !v.is_empty())
            .map(PathBuf::from)
    };
    if let Some(p) = var("AGRIVLN_CACHE") {
        return p;
    }
    if let Some(p) = var("XDG_CACHE_HOME") {
        return p.join("agrivln");
    }
    var("HOME")
        .map(|h| h.join(".cache").join("agrivln"))
        .unwrap_or_else(|| std::env::temp_dir().join("agrivln-cache"))
}

/// Reads the recipe of the synthetic episode in `episode_dir`.
pub fn read_spec(episode_dir: &Path) -> Result<SynthSpec, FileError> {
    let path = episode_dir.join("info.json");
    let (info, _) = Info::load(&path)?;
    let v = info.raw.get("synth").ok_or_else(|| {
        FileError::new(
            &path,
            "has no \"synth\" field, so this is not a synthetic episode and has no ground-truth depth: use a depth model instead",
        )
    })?;
    SynthSpec::from_json(v).map_err(|e| FileError::new(&path, e))
}

/// Exact depth for the frames of one synthetic episode, cached on disk.
#[derive(Debug)]
pub struct GroundTruth {
    episode: SynthEpisode,
    cache_dir: PathBuf,
    /// The budgeted folder (`{root}/ground-truth`) and its budget in bytes.
    budgeted: PathBuf,
    budget: u64,
}

impl GroundTruth {
    /// Opens the synthetic episode folder `episode_dir` (named `{place}_{id}`), caching
    /// under [`cache_root`].
    pub fn open(episode_dir: &Path) -> Result<GroundTruth, FileError> {
        GroundTruth::open_with_cache(episode_dir, &cache_root())
    }

    /// Like [`GroundTruth::open`] with an explicit cache root.
    pub fn open_with_cache(episode_dir: &Path, root: &Path) -> Result<GroundTruth, FileError> {
        let spec = read_spec(episode_dir)?;
        let name = dir_name(episode_dir);
        let id: EpisodeId = name
            .parse()
            .map_err(|e: String| FileError::new(episode_dir, e))?;
        let episode = SynthEpisode::generate(spec)
            .map_err(|e| FileError::new(episode_dir.join("info.json"), e))?;
        let budgeted = root.join(ESTIMATOR);
        let cache_dir = budgeted.join(spec.cache_key()).join(id.to_string());
        // What a killed render left in the folder this one writes into.
        agrivln_core::fsio::sweep_stale_temps(&cache_dir);
        Ok(GroundTruth {
            cache_dir,
            budgeted,
            // A bad AGRIVLN_CACHE_MAX is refused when the command starts; here, where
            // the library is used alone, it falls back to the default.
            budget: cache_budget::budget().unwrap_or(cache_budget::DEFAULT_BUDGET),
            episode,
        })
    }

    /// Caps the cache at `bytes` instead of the process's budget.
    pub fn with_budget(mut self, bytes: u64) -> Self {
        self.budget = bytes;
        self
    }

    /// The folder holding this episode's cached depth files.
    pub fn cache_dir(&self) -> &Path {
        &self.cache_dir
    }

    /// The depth at `key`: 360×640 float32 metres along the optical axis, sky capped at
    /// 80 m. Read from the cache, or rendered (~50 ms) and cached.
    pub fn depth(&self, key: TimeKey) -> Result<Array2<f32>, FileError> {
        let path = depth_path(&self.cache_dir, key);
        if path.is_file()
            && let Ok(d) = read_depth(&path)
            && d.dim() == super::spec::DEPTH_SHAPE
        {
            cache_budget::touch(&path);
            return Ok(d);
        }
        // Missing (never rendered, or evicted, even between the check and the read) or
        // unreadable (e.g. a partial copy): render again and replace it.
        let d = self.episode.depth(key);
        write_depth(&path, &d)?;
        let size = std::fs::metadata(&path).map_or(0, |m| m.len());
        cache_budget::after_write(&self.budgeted, size, self.budget);
        Ok(d)
    }

    /// The label map at `key` (what each depth pixel shows, see `synth::labels`), 360×640:
    /// read from the cache beside the depth, or rendered (~50 ms) and cached under the same
    /// budget.
    pub fn labels(&self, key: TimeKey) -> Result<Array2<u8>, FileError> {
        let path = super::labels::labels_path(&self.cache_dir, key);
        if path.is_file()
            && let Ok(l) = super::labels::read(&path, super::spec::DEPTH_SHAPE)
        {
            cache_budget::touch(&path);
            return Ok(l);
        }
        let l = self.episode.labels(key);
        super::labels::write(&path, &l)?;
        let size = std::fs::metadata(&path).map_or(0, |m| m.len());
        cache_budget::after_write(&self.budgeted, size, self.budget);
        Ok(l)
    }

    /// The generated episode (route, scene, instruction).
    pub fn episode(&self) -> &SynthEpisode {
        &self.episode
    }
}

/// One-shot form of [`GroundTruth::depth`]: opens the episode and returns the depth at
/// `key`. Prefer [`GroundTruth`] for many frames (it builds the scene once).
pub fn ground_truth_depth(episode_dir: &Path, key: TimeKey) -> Result<Array2<f32>, FileError> {
    GroundTruth::open(episode_dir)?.depth(key)
}
