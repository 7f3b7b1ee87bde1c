//! The matrix the model was sent at a step, rebuilt from the run's depth source: run.json
//! names the estimator, the folder it read and the matrix size; the depth is read through
//! the same preparers the runner used (crates/depth: the synthetic ground truth, npz caches in
//! either layout, resized as the runner resizes) and sampled and rounded by
//! `depth::matrix`, so the values are those the prompt printed.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{Context, bail};

use agrivln_core::episode::{Episode, TimeKey};
use agrivln_core::run::RunManifest;
use agrivln_depth::cache::{DepthStore, NpzEstimator};
use agrivln_depth::{
    DepthFrame, DepthMatrix, Estimator, FrameRef, MatrixSize, Prepare, Prepared, Units,
};
use agrivln_synth::GroundTruth;

/// Where a run's depth comes from, and the matrix size it printed.
#[derive(Clone)]
pub struct MatrixSource {
    /// `None`: the synthetic ground truth, read through the episode's [`GroundTruth`].
    prepare: Option<Arc<dyn Prepare>>,
    /// The npz folder, for reading only the sampled rows (`claims::sparse`).
    store: Option<DepthStore>,
    /// The matrix size of the prompts.
    pub size: MatrixSize,
    /// What it is, for messages (`ground-truth`, `cache from depth/m`).
    pub describe: String,
}

/// What the command line may say instead of run.json (runs made by the reference tools
/// have none; an ONNX run's estimates live in a folder run.json does not name).
#[derive(Debug, Clone, Default)]
pub struct Override {
    /// The npz folder the run's depth was read from.
    pub depth_dir: Option<PathBuf>,
    /// The matrix size.
    pub matrix: Option<MatrixSize>,
}

/// The matrix size the run at `root` recorded in its run.json (`manifest`, read by the
/// caller), if it recorded one: the grid its prompts printed.
pub fn recorded_matrix(
    root: &Path,
    manifest: Option<&RunManifest>,
) -> anyhow::Result<Option<MatrixSize>> {
    manifest
        .and_then(|m| m.matrix.as_deref())
        .map(|s| {
            s.parse().map_err(|e: String| {
                anyhow::anyhow!(
                    "{}: entry \"matrix\": {e}; pass --matrix COLSxROWS to choose the grid",
                    RunManifest::path(root).display()
                )
            })
        })
        .transpose()
}

impl MatrixSource {
    /// The ground truth of synthetic episodes, rendered or read from the cache (the
    /// runner's `ground-truth` without a folder: `depth::SyntheticTruth` reads the same).
    pub fn synthetic(size: MatrixSize) -> MatrixSource {
        MatrixSource {
            prepare: None,
            store: None,
            size,
            describe: "ground-truth".into(),
        }
    }

    /// npz files in `dir` (flat or reference layout), as `--estimator cache` reads them.
    pub fn npz(dir: &Path, size: MatrixSize) -> anyhow::Result<MatrixSource> {
        if !dir.is_dir() {
            bail!(
                "{}: the depth folder does not exist; pass --depth-dir with the folder the run read its depth from",
                dir.display()
            );
        }
        let store = DepthStore::detect(dir, None)?;
        // Units do not change the printed values; meta.json's are kept for messages.
        let units = store.meta()?.map_or(Units::Metres, |m| m.units);
        Ok(MatrixSource {
            prepare: Some(NpzEstimator::new("cache", store.clone(), units).preparer()),
            store: Some(store),
            size,
            describe: format!("npz from {}", dir.display()),
        })
    }

    /// The source of the run at `root`: run.json's estimator and depth folder, unless the
    /// override names a folder. `synthetic` says whether the dataset's episodes carry
    /// ground truth (a run without run.json on them read it by default).
    pub fn for_run(root: &Path, over: &Override, synthetic: bool) -> anyhow::Result<MatrixSource> {
        let manifest_path = RunManifest::path(root);
        let manifest = RunManifest::load(root)?;
        let size = match over.matrix {
            Some(s) => s,
            None => recorded_matrix(root, manifest.as_ref())?.unwrap_or(MatrixSize::DEFAULT),
        };
        if let Some(dir) = &over.depth_dir {
            return MatrixSource::npz(dir, size);
        }
        let Some(m) = manifest else {
            if synthetic {
                return Ok(MatrixSource::synthetic(size));
            }
            bail!(
                "{}: not found, so the depth this run's model was sent is unknown; pass --depth-dir DIR (the npz folder the run read) and --matrix if it was not 16x9",
                manifest_path.display()
            );
        };
        if matches!(m.representation.as_deref(), Some("map" | "none"))
            || m.representation.is_none() && m.estimator.is_none()
        {
            bail!(
                "{}: the run's model was sent no depth matrix (representation {}), so its depth claims cannot be checked against one; use a mde-matrix or mde-hybrid run",
                manifest_path.display(),
                m.representation.as_deref().unwrap_or("none")
            );
        }
        let estimator = m.estimator.as_deref().unwrap_or("ground-truth");
        match (estimator, m.depth_source.as_deref()) {
            ("ground-truth", None) => Ok(MatrixSource::synthetic(size)),
            ("ground-truth" | "cache", Some(dir)) => {
                let dir = resolve_recorded(root, Path::new(dir));
                if !dir.is_dir() {
                    bail!(
                        "{}: entry \"depth_source\" names {}, which does not exist here (the path is as the run was started); run from that folder or pass --depth-dir DIR",
                        manifest_path.display(),
                        dir.display()
                    );
                }
                MatrixSource::npz(&dir, size)
            }
            (other, _) => bail!(
                "{}: the run estimated its depth with {other} into a folder run.json does not name; pass --depth-dir DIR (the folder `agrivln run` printed, under $AGRIVLN_CACHE/depth/ unless --depth-dir was given)",
                manifest_path.display()
            ),
        }
    }

    /// True when the depth is the synthetic ground truth (read through [`GroundTruth`]).
    pub fn is_synthetic(&self) -> bool {
        self.prepare.is_none()
    }

    /// The depth frame of `ep` at `key` as the runner read it; `gt` is the episode's ground
    /// truth, needed when [`MatrixSource::is_synthetic`].
    pub fn depth(
        &self,
        ep: &Episode,
        key: TimeKey,
        gt: Option<&GroundTruth>,
    ) -> anyhow::Result<DepthFrame> {
        let Some(prepare) = &self.prepare else {
            let gt = gt.context("synthetic depth needs the episode's ground truth")?;
            return Ok(DepthFrame {
                data: gt.depth(key)?,
                float64: None,
                units: Units::Metres,
            });
        };
        let frame = FrameRef {
            episode: ep.id,
            key,
            image: ep.frame_path(key),
        };
        match prepare.prepare(&frame)? {
            Prepared::Depth(d) => Ok(d),
            Prepared::Tensor(_) => bail!("this depth source needs a model run"),
        }
    }

    /// The matrix of `ep` at `key` as the prompt printed it, with the whole depth frame
    /// when it had to be read (synthetic depth, or an npz file the row reader does not
    /// take, see `claims::sparse`).
    pub fn printed(
        &self,
        ep: &Episode,
        key: TimeKey,
        gt: Option<&GroundTruth>,
    ) -> anyhow::Result<(DepthMatrix, Option<DepthFrame>)> {
        if let Some(store) = &self.store
            && let Some(m) = super::sparse::matrix(&store.npz_path(ep.id, key), self.size)
        {
            return Ok((m, None));
        }
        let d = self.depth(ep, key, gt)?;
        Ok((self.matrix(&d)?, Some(d)))
    }

    /// The matrix of a depth frame at this source's size, as the prompt printed it.
    pub fn matrix(&self, d: &DepthFrame) -> anyhow::Result<DepthMatrix> {
        Ok(sample(d, self.size)?)
    }
}

/// The matrix of a frame, from its float64 values when the file held float64 (as
/// `agent::mde` samples it).
fn sample(d: &DepthFrame, size: MatrixSize) -> Result<DepthMatrix, agrivln_depth::MatrixError> {
    match &d.float64 {
        Some(exact) => DepthMatrix::sample_size(&**exact, size),
        None => DepthMatrix::sample_size(&d.data, size),
    }
}

/// A recorded path as given when the run started: relative to the working folder then,
/// which is most often this one; else tried beside the run folder.
fn resolve_recorded(run_root: &Path, p: &Path) -> PathBuf {
    if p.is_absolute() || p.is_dir() {
        return p.to_path_buf();
    }
    run_root
        .parent()
        .map(|up| up.join(p))
        .filter(|q| q.is_dir())
        .unwrap_or_else(|| p.to_path_buf())
}
