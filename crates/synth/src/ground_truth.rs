//! Ground-truth depth for synthetic episodes, on demand: the exact depth of a frame comes
//! from a cache if it is there, otherwise it is rendered from the episode's recipe (the
//! `"synth"` field of info.json), written to the cache atomically, and returned.
//!
//! Cache root: `$AGRIVLN_CACHE`, else `$XDG_CACHE_HOME/agrivln`, else `~/.cache/agrivln`.
//! Layout: `{root}/ground-truth/{scene}-{complexity}-s{seed}-v{version}/{place}_{id}/frame_{a}'{b}.npz`
//! (the reference depth-cache layout below the recipe's folder). The folder has a size
//! budget, least recently used files going first (see `cache_budget`). The first write
//! makes the root with its marker (`cache_tag`). A cache that cannot be written (a full
//! disk) is a warning, once per process, never a failure: the depth is in memory already.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, Ordering};

use ndarray::Array2;

use super::spec::{SynthEpisode, SynthSpec};
use super::writer::depth_path;
use super::{cache_budget, cache_tag};
use agrivln_core::episode::dataset::dir_name;
use agrivln_core::episode::{EpisodeId, Info, TimeKey};
use agrivln_core::fsio::{self, FileError};
use agrivln_depth::npz::{encode_depth, read_depth};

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
    spec: SynthSpec,
    /// Generated at the first depth, label map or scene asked for: a reader that finds
    /// everything it needs in the cache (the finder's episode summary) never lays out the
    /// scene.
    episode: OnceLock<SynthEpisode>,
    /// The cache root, and whether it is marked as the cache (made on the first write).
    root: PathBuf,
    marked: OnceLock<bool>,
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
        // The one way generation fails, checked now so that it is said where the episode
        // is opened, not at its first frame.
        SynthEpisode::check_version(&spec)
            .map_err(|e| FileError::new(episode_dir.join("info.json"), e))?;
        let budgeted = root.join(ESTIMATOR);
        let cache_dir = budgeted.join(spec.cache_key()).join(id.to_string());
        Ok(GroundTruth {
            root: root.to_path_buf(),
            marked: OnceLock::new(),
            cache_dir,
            budgeted,
            // A bad AGRIVLN_CACHE_MAX is refused when the command starts; here, where
            // the library is used alone, it falls back to the default.
            budget: cache_budget::budget().unwrap_or(cache_budget::DEFAULT_BUDGET),
            spec,
            episode: OnceLock::new(),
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
    /// 80 m. Read from the cache, or rendered (`benches/synth.rs`, `synth_depth_640x360`) and
    /// cached.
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
        let d = self.episode().depth(key);
        self.store(&path, &encode_depth(&d));
        Ok(d)
    }

    /// Writes one cache entry. The value is in memory already, so a cache that cannot take
    /// it (a full disk, a file or folder in the way) costs a render next time, not the
    /// caller's work: the failure is a warning, once per process.
    fn store(&self, path: &Path, bytes: &[u8]) {
        let marked = *self.marked.get_or_init(|| {
            // What a killed render left in the folder this one writes into; swept before
            // the first write, not at every open (a reader that finds everything in the
            // cache never lists the folder).
            agrivln_core::fsio::sweep_stale_temps(&self.cache_dir);
            let marked = cache_tag::prepare(&self.root);
            // A root that is no folder at all fails every write: that warning says it.
            if !marked
                && self.root.is_dir()
                && !WARNED_UNMARKED.swap(true, Ordering::Relaxed)
                && let cache_tag::Standing::Foreign(what) = cache_tag::standing(&self.root)
            {
                agrivln_core::notice::warn(format!(
                    "warning: {} is not marked as agrivln's cache (no {} of agrivln's, and it {what}), so its ground-truth depth is not trimmed to the budget; see `agrivln cache info`",
                    self.root.display(),
                    cache_tag::MARKER
                ));
            }
            marked
        });
        match write_entry(path, bytes) {
            Ok(()) if marked => {
                let size = std::fs::metadata(path).map_or(0, |m| m.len());
                cache_budget::after_write(&self.budgeted, size, self.budget);
            }
            Ok(()) => {}
            Err(e) => warn_unwritable(&self.root, &e),
        }
    }

    /// The label map at `key` (what each depth pixel shows, see `synth::labels`), 360×640:
    /// read from the cache beside the depth, or rendered and cached under the same budget.
    pub fn labels(&self, key: TimeKey) -> Result<Array2<u8>, FileError> {
        let path = super::labels::labels_path(&self.cache_dir, key);
        if path.is_file()
            && let Ok(l) = super::labels::read(&path, super::spec::DEPTH_SHAPE)
        {
            cache_budget::touch(&path);
            return Ok(l);
        }
        let l = self.episode().labels(key);
        self.store(&path, &super::labels::encode(&l));
        Ok(l)
    }

    /// A small file a reader of this episode derives from several of its frames and keeps
    /// in the episode's cache folder (`{what}`, e.g. the misalignment finder's episode
    /// summary), under the same budget; `None` when absent or unreadable.
    pub fn derived(&self, what: &str) -> Option<Vec<u8>> {
        let path = self.cache_dir.join(what);
        let bytes = fsio::read_optional_bytes(&path, fsio::FileKind::Json).ok()??;
        cache_budget::touch(&path);
        Some(bytes)
    }

    /// Keeps `bytes` as [`GroundTruth::derived`] `what`, replacing it whole.
    pub fn keep_derived(&self, what: &str, bytes: &[u8]) {
        self.store(&self.cache_dir.join(what), bytes);
    }

    /// The generated episode (route, scene, instruction), generated at the first call.
    pub fn episode(&self) -> &SynthEpisode {
        self.episode.get_or_init(|| {
            SynthEpisode::generate(self.spec).expect("the version was checked when opened")
        })
    }
}

/// Writes a cache entry, replacing it whole; its folder may be removed meanwhile by
/// `agrivln cache clear` or another process's eviction, and is then made again.
fn write_entry(path: &Path, bytes: &[u8]) -> Result<(), FileError> {
    if let Some(what) = fsio::not_a_plain_file(path) {
        return Err(FileError::new(
            path,
            format!(
                "is {what} where the cache keeps a file of its own (a cache entry): `agrivln cache clear` removes it"
            ),
        ));
    }
    fsio::write_atomic_retrying(path, bytes)
}

/// Whether this process has said that its cache root is not marked.
static WARNED_UNMARKED: AtomicBool = AtomicBool::new(false);

/// Whether this process has said that its cache cannot be written.
static WARNED_UNWRITABLE: AtomicBool = AtomicBool::new(false);

fn warn_unwritable(root: &Path, e: &FileError) {
    if WARNED_UNWRITABLE.swap(true, Ordering::Relaxed) {
        return;
    }
    agrivln_core::notice::warn(format!(
        "warning: the depth cache {} cannot be written ({e}); going on without caching (the results are the same; depth is rendered again where it is needed)",
        root.display()
    ));
}

/// One-shot form of [`GroundTruth::depth`]: opens the episode and returns the depth at
/// `key`. Prefer [`GroundTruth`] for many frames (it builds the scene once).
pub fn ground_truth_depth(episode_dir: &Path, key: TimeKey) -> Result<Array2<f32>, FileError> {
    GroundTruth::open(episode_dir)?.depth(key)
}
