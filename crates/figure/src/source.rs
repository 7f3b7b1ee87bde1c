//! What a figure draws, loaded from disk: one episode, the runs that have it (scored by the
//! evaluator, never re-judged here) and where its depth comes from. The inspector, which has
//! these loaded already, builds [`EpisodeData`] directly with [`EpisodeData::new`].

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{Context as _, bail};
use ndarray::Array2;

use agrivln_core::episode::{Dataset, Episode, EpisodeId, TimeKey};
use agrivln_core::fsio::{self, FileKind};
use agrivln_core::run::{EpisodeRun, EvalRun, Prediction, RunDir};
use agrivln_depth::{DepthStore, Units};
use agrivln_eval::{EpisodeScore, Params, Protocol, score_episode};
use agrivln_synth::SyntheticTruth;

/// One run's files for the episode (docs/a2a-format.md, "Run folders"), with the
/// evaluator's verdict ("Evaluation protocol"), never re-judged here.
#[derive(Debug, Clone)]
pub struct FigureRun {
    /// The run's name (its folder name) as legends show it.
    pub name: String,
    /// The files.
    pub run: EpisodeRun,
    /// The evaluator's verdict on the episode.
    pub score: EpisodeScore,
}

impl FigureRun {
    /// The run's prediction at `key`, with its judge (the evaluator's, in file order).
    pub fn at(&self, key: TimeKey) -> Option<(&Prediction, bool)> {
        let preds = self.run.predictions();
        let i = preds.iter().position(|p| p.key() == Some(key))?;
        Some((
            &preds[i],
            self.score.judges.get(i).copied().unwrap_or(false),
        ))
    }
}

/// Where the depth of the episode's frames comes from (both layouts: docs/a2a-format.md,
/// "Depth folders").
#[derive(Clone)]
pub enum DepthChoice {
    /// npz files (`agrivln depth run` output or a reference cache), in these units.
    Store {
        /// The folder.
        store: DepthStore,
        /// What the values are.
        units: Units,
    },
    /// The exact depth of a synthetic episode (rendered once, then cached).
    Synthetic(Arc<SyntheticTruth>),
    /// No depth: depth panels say so.
    None,
}

impl std::fmt::Debug for DepthChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DepthChoice::Store { store, units } => {
                write!(f, "Store({}, {units})", store.root.display())
            }
            DepthChoice::Synthetic(_) => f.write_str("Synthetic"),
            DepthChoice::None => f.write_str("None"),
        }
    }
}

impl DepthChoice {
    /// `--depth-dir DIR [--estimator NAME]`, else the ground truth of a synthetic episode.
    pub fn open(
        dir: Option<&Path>,
        estimator: Option<&str>,
        units: Option<Units>,
        ep: &Episode,
    ) -> anyhow::Result<Self> {
        if estimator.is_some() && dir.is_none() {
            bail!(
                "--estimator needs --depth-dir DIR: figures draw cached depth and do not run estimators"
            );
        }
        if let Some(d) = dir {
            let store = DepthStore::detect(d, estimator)?;
            // The runner's and the viewer's rule: meta.json, else --units, else an error.
            let units = store.units(units)?;
            return Ok(DepthChoice::Store { store, units });
        }
        if ep.is_synthetic() {
            return Ok(DepthChoice::Synthetic(Arc::new(SyntheticTruth::new())));
        }
        Ok(DepthChoice::None)
    }

    /// The units of the values.
    pub fn units(&self) -> Units {
        match self {
            DepthChoice::Store { units, .. } => *units,
            _ => Units::Metres,
        }
    }

    /// The depth of one frame; `Err` says why there is none (shown in the panel).
    pub fn depth(&self, ep: &Episode, key: TimeKey) -> Result<Array2<f32>, String> {
        match self {
            DepthChoice::Store { store, .. } => {
                let p = store.npz_path(ep.id, key);
                if !p.exists() {
                    return Err(format!("no depth file for {key}: {}", p.display()));
                }
                store.read(ep.id, key).map_err(|e| e.to_string())
            }
            DepthChoice::Synthetic(t) => t
                .depth(&ep.dir, key)
                .map_err(|e| format!("no ground-truth depth: {e}")),
            DepthChoice::None => Err("no depth: pass --depth-dir DIR".into()),
        }
    }
}

/// One episode with its runs and depth: everything a step figure, strip or animation needs.
#[derive(Debug, Clone)]
pub struct EpisodeData {
    pub episode: Episode,
    /// The runs, in the order given.
    pub runs: Vec<FigureRun>,
    pub depth: DepthChoice,
    /// The evaluation protocol the verdicts follow (named in captions).
    pub protocol: Protocol,
}

/// One step's pictures, read from disk.
#[derive(Debug, Clone)]
pub struct StepInputs {
    /// The step.
    pub key: TimeKey,
    /// The frame's JPEG bytes as stored (embedded unchanged).
    pub frame_jpeg: Vec<u8>,
    /// The frame's size in pixels.
    pub frame_size: (u32, u32),
    /// The depth, or why there is none.
    pub depth: Result<Array2<f32>, String>,
}

impl EpisodeData {
    /// From parts already loaded (the inspector's).
    pub fn new(episode: Episode, runs: Vec<FigureRun>, depth: DepthChoice) -> EpisodeData {
        EpisodeData {
            episode,
            runs,
            depth,
            protocol: Protocol::A2a,
        }
    }

    /// Loads episode `id` of `dataset` and the runs; every run must have the episode.
    pub fn load(
        dataset: &Path,
        runs: &[PathBuf],
        id: &str,
        depth_dir: Option<&Path>,
        estimator: Option<&str>,
        units: Option<Units>,
    ) -> anyhow::Result<EpisodeData> {
        let (ds, _) = Dataset::discover(dataset)?;
        let parsed: EpisodeId = id
            .parse()
            .map_err(|e: String| anyhow::anyhow!("--episode {id}: {e}"))?;
        let dir = ds.find(parsed).with_context(|| {
            let names: Vec<String> = ds
                .episodes
                .iter()
                .take(8)
                .map(|e| e.id.to_string())
                .collect();
            format!(
                "--episode {id}: {} has no such episode; it has {}{}",
                dataset.display(),
                names.join(", "),
                if ds.episodes.len() > 8 { ", …" } else { "" }
            )
        })?;
        let (episode, _) = Episode::load(dir.id, &dir.dir)?;
        let mut loaded = Vec::new();
        for root in runs {
            let rd = RunDir::open(root)?;
            let (ids, _) = rd.episodes();
            if !ids.contains(&parsed) {
                bail!(
                    "--run {}: the run has no folder for {id}; pass a run made on this episode, or leave it out",
                    root.display()
                );
            }
            let run = EpisodeRun::load(&rd.episode_dir(parsed))?;
            let score = score_episode(
                &episode,
                Some(&EvalRun::from(&run)),
                &Params::default(),
                Protocol::A2a,
            );
            loaded.push(FigureRun {
                name: rd.name.clone(),
                run,
                score,
            });
        }
        let depth = DepthChoice::open(depth_dir, estimator, units, &episode)?;
        Ok(EpisodeData::new(episode, loaded, depth))
    }

    /// Checks that `key` is one of the episode's steps.
    pub(crate) fn check_key(&self, key: TimeKey) -> anyhow::Result<()> {
        let keys = self.episode.step_keys();
        if !keys.contains(&key) {
            bail!(
                "--at {key}: {} has no step at that time; its steps are {} to {} every 0.2 s",
                self.episode.id,
                keys.first().map_or("0'0".into(), |k| k.to_string()),
                keys.last().map_or("0'0".into(), |k| k.to_string()),
            );
        }
        Ok(())
    }

    /// Reads the frame and depth of a step.
    pub fn inputs(&self, key: TimeKey) -> anyhow::Result<StepInputs> {
        self.check_key(key)?;
        let path = self.episode.frame_path(key);
        let frame_jpeg = fsio::read_bytes(&path, FileKind::Jpeg)?;
        let h = agrivln_core::jpeg::probe(&frame_jpeg)
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        let frame_size = (h.width as u32, h.height as u32);
        Ok(StepInputs {
            key,
            frame_jpeg,
            frame_size,
            depth: self.depth.depth(&self.episode, key),
        })
    }
}
