//! Where a run's depth comes from: `--estimator`, `--depth-dir`, `--units` and, for an ONNX
//! preset, the estimate made ahead into a cache folder.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{Context, bail};

use super::RunArgs;
use agrivln_agent::inputs::DepthInputs;
use agrivln_core::episode::{Dataset, EpisodeDir};

/// The depth the arguments name, checked before the method is chosen; an ONNX preset is
/// only named here and estimated by [`DepthChoice::finish`], once everything else is known
/// to be usable.
pub(super) struct DepthChoice {
    /// Depth readable now (ground truth, a cache folder).
    inputs: Option<Arc<dyn DepthInputs>>,
    /// The ONNX preset to estimate with (`--estimator PRESET --model PATH`).
    onnx: Option<String>,
}

impl DepthChoice {
    /// Checks `--units` and opens the depth source (no estimating yet).
    pub(super) fn resolve(a: &RunArgs, dataset: Option<&Dataset>) -> anyhow::Result<DepthChoice> {
        let onnx = a
            .estimator
            .as_deref()
            .filter(|e| !matches!(*e, "ground-truth" | "cache") && a.model.is_some());
        if a.units.is_some() && a.estimator.as_deref() != Some("cache") {
            bail!(
                "--units labels an npz folder that has no meta.json: it goes with --estimator cache --depth-dir DIR (ground truth is metres; an ONNX preset knows its units)"
            );
        }
        let inputs = match onnx {
            // Estimated once the episodes are chosen, in `finish`.
            Some(_) => None,
            None => depth_inputs(
                dataset,
                a.estimator.as_deref(),
                a.depth_dir.as_deref(),
                a.units,
            )?,
        };
        Ok(DepthChoice {
            inputs,
            onnx: onnx.map(str::to_string),
        })
    }

    /// Whether the steps will have depth.
    pub(super) fn available(&self) -> bool {
        self.inputs.is_some() || self.onnx.is_some()
    }

    /// The steps' depth and the npz folder it is read from: an ONNX preset's estimate is
    /// made now, into its cache folder, for the chosen episodes only.
    pub(super) fn finish(
        self,
        a: &RunArgs,
        chosen: &[EpisodeDir],
        watch: Option<&crate::cli::signals::Watch>,
    ) -> anyhow::Result<(Arc<dyn DepthInputs>, Option<PathBuf>)> {
        let mut depth = self.inputs;
        let mut depth_dir = a.depth_dir.clone();
        if let Some(name) = &self.onnx {
            let dir = estimate_ahead(a, name, chosen, watch)?;
            depth = depth_inputs(None, Some("cache"), Some(&dir), None)?;
            depth_dir = Some(dir);
        }
        let depth = depth.unwrap_or_else(|| Arc::new(agrivln_agent::inputs::NoDepth));
        Ok((depth, depth_dir))
    }
}

/// The depth source for `--estimator`: the one place the MDE module is wired in. A name is
/// `ground-truth` (synthetic episodes' exact depth), `cache` (npz files in the reference
/// layout) or an ONNX preset; `Ok(None)` means no depth is available in this build.
/// `dataset` is the plan's discovery of the dataset (`None` when it failed: that error is
/// reported later, after the method checks, as it always was).
fn depth_inputs(
    dataset: Option<&Dataset>,
    estimator: Option<&str>,
    depth_dir: Option<&Path>,
    units: Option<agrivln_depth::Units>,
) -> anyhow::Result<Option<Arc<dyn DepthInputs>>> {
    use agrivln_agent::mde::EstimatorInputs;
    use agrivln_depth::{Estimator, NpzEstimator, Units, ground_truth_source};
    use agrivln_synth::SyntheticEstimator;
    let synthetic = || -> Arc<dyn DepthInputs> {
        Arc::new(EstimatorInputs::new(
            SyntheticEstimator::new().preparer(),
            Units::Metres,
        ))
    };
    let Some(name) = estimator else {
        // Synthetic episodes carry exact depth: the offline default needs no flag for them.
        let is_synthetic = dataset
            .and_then(|d| d.episodes.first())
            .is_some_and(|e| agrivln_synth::ground_truth::read_spec(&e.dir).is_ok());
        return Ok(is_synthetic.then(synthetic));
    };
    match (name, depth_dir) {
        ("ground-truth", None) => Ok(Some(synthetic())),
        ("ground-truth", Some(dir)) => {
            let est = ground_truth_source(dir)?;
            Ok(Some(Arc::new(EstimatorInputs::new(
                est.preparer(),
                Units::Metres,
            ))))
        }
        ("cache", Some(dir)) => {
            let est = NpzEstimator::cache(dir, None, units)?;
            let units = est.info().units;
            Ok(Some(Arc::new(EstimatorInputs::new(est.preparer(), units))))
        }
        ("cache", None) => bail!("--estimator cache reads npz files: pass --depth-dir DIR"),
        (other, _)
            if other != "custom" && !agrivln_depth::preset::PRESET_NAMES.contains(&other) =>
        {
            bail!(
                "unknown estimator {other:?}: expected ground-truth, cache, custom or one of {}",
                agrivln_depth::preset::PRESET_NAMES.join(", ")
            )
        }
        (other, _) => bail!(
            "--estimator {other} runs an ONNX model: pass --model PATH/TO/model.onnx (or --estimator cache --depth-dir DIR for depth estimated before)"
        ),
    }
}

/// `--estimator PRESET --model PATH`: the depth of the chosen episodes is estimated ahead
/// (frames already in the folder are skipped, so this resumes) and then read as a cache.
/// Returns the folder.
fn estimate_ahead(
    a: &RunArgs,
    name: &str,
    chosen: &[EpisodeDir],
    watch: Option<&crate::cli::signals::Watch>,
) -> anyhow::Result<PathBuf> {
    let model = a.model.clone().context("no --model")?;
    let in_cache = a.depth_dir.is_none();
    let dir = match &a.depth_dir {
        Some(d) => d.clone(),
        None => {
            // Named after the model file and its size, so another model never reuses it.
            use std::hash::{Hash, Hasher};
            let len = std::fs::metadata(&model)
                .map_err(|e| anyhow::anyhow!("{}: cannot read the model ({e})", model.display()))?
                .len();
            let stem = model
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            // What changes the output: the model (by size), a custom preset, the backend.
            let mut h = std::hash::DefaultHasher::new();
            len.hash(&mut h);
            format!("{:?}", a.onnx.backend).hash(&mut h);
            if let Some(p) = &a.preset_file {
                std::fs::read(p).unwrap_or_default().hash(&mut h);
            }
            let root = agrivln_synth::cache_root();
            // Made (and marked) as the cache, so `cache clear --all` may remove it later.
            agrivln_synth::cache_tag::prepare(&root);
            root.join(agrivln_synth::cache_tag::ESTIMATES_DIR)
                .join(format!("{name}-{stem}-{:016x}", h.finish()))
        }
    };
    let mut est = crate::cli::depth::onnx_estimator(
        name,
        model,
        &a.onnx,
        a.providers.clone(),
        a.preset_file.clone(),
    )?;
    let subset = Dataset {
        root: a.dataset.clone(),
        episodes: chosen.to_vec(),
    };
    if let Some(w) = watch {
        w.on_stop(|what, _| {
            agrivln_core::say!(
                "\n{what}: stopping the estimate ahead after the frame in flight (a second signal quits at once)"
            )
        });
    }
    if !a.quiet {
        agrivln_core::say!("estimating depth ahead with {name} into {}", dir.display());
    }
    let summary = agrivln_depth::run::run_depth(
        &subset,
        est.as_mut(),
        &agrivln_depth::run::RunOptions {
            out: dir.clone(),
            maps: false,
            colormap: Default::default(),
            progress: !a.quiet,
            stop: watch.map(|w| w.flag()),
        },
    )
    .map_err(|e| {
        // The folder is the cache's, not a path the user gave: say so, and how to clear
        // it, rather than "give another output path".
        if in_cache {
            e.context(format!(
                "writing ONNX estimates into agrivln's cache ({}); free space there or point AGRIVLN_CACHE elsewhere, and `agrivln cache clear --all` removes what stands in the way",
                dir.display()
            ))
        } else {
            e
        }
    })?;
    if let Some(code) = watch.and_then(|w| w.stopped_by()) {
        return Err(super::Stopped {
            code,
            why: format!(
                "stopped estimating depth ahead with {} frames left; the estimates written are kept in {}, and the same command goes on from there",
                summary.left,
                dir.display()
            ),
        }
        .into());
    }
    Ok(dir)
}
