//! Scoring estimated depth against ground truth: AbsRel, RMSE and δ<1.25, per scene and
//! overall.
//!
//! Protocol (ours; the reference publishes none): a pixel counts when the truth is finite,
//! `> 0` and below the sky cap (`max_depth`, 80 m by default — synthetic sky is stored at
//! the cap) and the estimate is finite. Each frame gets its metrics over its valid pixels;
//! a scene's numbers are the mean over its frames, overall the mean over all frames.
//! Relative estimates are first aligned per frame by least squares (scale and shift), by
//! default in disparity space (1/depth, which is what relative models predict), and the
//! aligned depth is clamped to [1e-3, max_depth] before the metrics.

use std::collections::BTreeMap;
use std::fmt;
use std::str::FromStr;

use anyhow::bail;
use ndarray::Array2;
use rayon::prelude::*;

use super::cache::DepthStore;
use super::estimator::Units;
use super::preprocess::resize_depth;
use agrivln_core::episode::{EpisodeId, TimeKey};

/// How estimates are aligned to the truth before scoring.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Alignment {
    /// Compared as they are (metric estimates).
    None,
    /// Least-squares `s·e + t ≈ truth` per frame.
    Depth,
    /// Least-squares `s·e + t ≈ 1/truth` per frame; depth = 1/(s·e + t).
    Disparity,
}

impl Alignment {
    /// The default for estimates in `units`: none for metres, disparity for relative.
    pub fn default_for(units: Units) -> Alignment {
        match units {
            Units::Metres => Alignment::None,
            Units::Relative => Alignment::Disparity,
        }
    }

    /// One sentence for the report.
    pub fn describe(self) -> &'static str {
        match self {
            Alignment::None => "none: estimates compared directly as metres",
            Alignment::Depth => {
                "per-frame least-squares scale and shift in depth space (s·estimate + t ≈ truth)"
            }
            Alignment::Disparity => {
                "per-frame least-squares scale and shift in disparity space (s·estimate + t ≈ 1/truth, depth = 1/(s·estimate + t))"
            }
        }
    }
}

impl FromStr for Alignment {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "none" => Ok(Alignment::None),
            "depth" => Ok(Alignment::Depth),
            "disparity" => Ok(Alignment::Disparity),
            _ => Err(format!(
                "unknown alignment {s:?}: expected none, depth or disparity"
            )),
        }
    }
}

/// Scoring parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScoreOptions {
    /// Alignment of estimates.
    pub alignment: Alignment,
    /// Truth at or above this (metres) is sky / out of range and ignored.
    pub max_depth: f32,
}

/// Metrics of one frame or the mean over frames.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Metrics {
    /// Mean |e − t| / t.
    pub abs_rel: f64,
    /// √mean (e − t)², metres.
    pub rmse: f64,
    /// Share of pixels with max(e/t, t/e) < 1.25.
    pub delta1: f64,
}

/// One line of the report.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ScoreRow {
    /// Scene name, or `overall`.
    pub scene: String,
    /// Frames scored.
    pub frames: usize,
    /// Mean metrics over those frames.
    pub metrics: Metrics,
}

/// The whole report.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ScoreReport {
    /// Alignment used.
    pub alignment: Alignment,
    /// Sky cap used.
    pub max_depth: f32,
    /// Frames in the estimate folder without ground truth (skipped).
    pub(crate) frames_without_truth: usize,
    /// Per scene, in scene order.
    pub scenes: Vec<ScoreRow>,
    /// All frames.
    pub overall: ScoreRow,
}

/// Metrics of one frame; `None` when no pixel is valid.
pub(crate) fn frame_metrics(
    est: &Array2<f32>,
    truth: &Array2<f32>,
    opts: ScoreOptions,
) -> Option<Metrics> {
    let est = if est.dim() == truth.dim() {
        est.clone()
    } else {
        resize_depth(est.view(), truth.nrows(), truth.ncols())
    };
    let pairs: Vec<(f64, f64)> = est
        .iter()
        .zip(truth.iter())
        .filter(|(e, t)| e.is_finite() && t.is_finite() && **t > 0.0 && **t < opts.max_depth)
        .map(|(&e, &t)| (f64::from(e), f64::from(t)))
        .collect();
    if pairs.is_empty() {
        return None;
    }
    let cap = f64::from(opts.max_depth);
    let aligned: Vec<(f64, f64)> = match opts.alignment {
        Alignment::None => pairs,
        Alignment::Depth => {
            let (s, t) = least_squares(pairs.iter().map(|&(e, g)| (e, g)));
            pairs
                .iter()
                .map(|&(e, g)| ((s * e + t).clamp(1e-3, cap), g))
                .collect()
        }
        Alignment::Disparity => {
            let (s, t) = least_squares(pairs.iter().map(|&(e, g)| (e, 1.0 / g)));
            pairs
                .iter()
                .map(|&(e, g)| ((1.0 / (s * e + t).max(1.0 / cap)).clamp(1e-3, cap), g))
                .collect()
        }
    };
    let n = aligned.len() as f64;
    let (mut rel, mut sq, mut good) = (0.0, 0.0, 0usize);
    for &(e, g) in &aligned {
        rel += (e - g).abs() / g;
        sq += (e - g) * (e - g);
        if e > 0.0 && (e / g).max(g / e) < 1.25 {
            good += 1;
        }
    }
    Some(Metrics {
        abs_rel: rel / n,
        rmse: (sq / n).sqrt(),
        delta1: good as f64 / n,
    })
}

/// Least-squares `(s, t)` minimising Σ (s·x + t − y)²; a constant x gives s = 0, t = mean y.
pub(crate) fn least_squares(points: impl Iterator<Item = (f64, f64)>) -> (f64, f64) {
    let (mut n, mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (x, y) in points {
        n += 1.0;
        sx += x;
        sy += y;
        sxx += x * x;
        sxy += x * y;
    }
    if n == 0.0 {
        return (1.0, 0.0);
    }
    let den = n * sxx - sx * sx;
    if den.abs() <= f64::EPSILON * n * sxx.abs().max(1.0) {
        return (0.0, sy / n);
    }
    let s = (n * sxy - sx * sy) / den;
    (s, (sy - s * sx) / n)
}

fn mean(ms: &[Metrics]) -> Metrics {
    let n = ms.len().max(1) as f64;
    Metrics {
        abs_rel: ms.iter().map(|m| m.abs_rel).sum::<f64>() / n,
        rmse: ms.iter().map(|m| m.rmse).sum::<f64>() / n,
        delta1: ms.iter().map(|m| m.delta1).sum::<f64>() / n,
    }
}

/// Scores every frame of `estimates` that has ground truth in `truth` (only the episodes in
/// `only`, when given).
/// Where ground truth comes from: a depth folder, or the synthetic episodes themselves.
pub trait TruthSource: Sync {
    /// Whether there is ground truth for this frame.
    fn contains(&self, id: EpisodeId, key: TimeKey) -> bool;
    /// The ground truth of one frame, metres.
    fn read(&self, id: EpisodeId, key: TimeKey) -> anyhow::Result<Array2<f32>>;
    /// Where it comes from, for messages.
    fn describe(&self) -> String;
}

impl TruthSource for DepthStore {
    fn contains(&self, id: EpisodeId, key: TimeKey) -> bool {
        DepthStore::contains(self, id, key)
    }
    fn read(&self, id: EpisodeId, key: TimeKey) -> anyhow::Result<Array2<f32>> {
        Ok(DepthStore::read(self, id, key)?)
    }
    fn describe(&self) -> String {
        self.root.display().to_string()
    }
}

pub fn score(
    estimates: &DepthStore,
    truth: &dyn TruthSource,
    only: Option<&[EpisodeId]>,
    opts: ScoreOptions,
) -> anyhow::Result<ScoreReport> {
    let mut frames: Vec<(EpisodeId, TimeKey)> = Vec::new();
    let mut without = 0;
    let episodes = estimates
        .episodes()
        .into_iter()
        .filter(|id| only.is_none_or(|o| o.contains(id)));
    for id in episodes {
        for key in estimates.keys(id) {
            if truth.contains(id, key) {
                frames.push((id, key));
            } else {
                without += 1;
            }
        }
    }
    if frames.is_empty() {
        bail!(
            "{}: no estimated frame has ground truth in {}; expected matching {{place}}_{{id}}/frame_{{a}}'{{b}}.npz files (synthetic episodes carry exact depth)",
            estimates.root.display(),
            truth.describe()
        );
    }
    let results: Vec<anyhow::Result<(EpisodeId, Option<Metrics>)>> = frames
        .par_iter()
        .map(|&(id, key)| {
            let e = estimates.read(id, key)?;
            let t = truth.read(id, key)?;
            Ok((id, frame_metrics(&e, &t, opts)))
        })
        .collect();
    let mut by_scene: BTreeMap<_, Vec<Metrics>> = BTreeMap::new();
    let mut all = Vec::new();
    for r in results {
        let (id, m) = r?;
        if let Some(m) = m {
            by_scene.entry(id.place).or_default().push(m);
            all.push(m);
        }
    }
    if all.is_empty() {
        bail!(
            "no frame has valid ground-truth pixels (truth > 0 and below {} m)",
            opts.max_depth
        );
    }
    Ok(ScoreReport {
        alignment: opts.alignment,
        max_depth: opts.max_depth,
        frames_without_truth: without,
        scenes: by_scene
            .into_iter()
            .map(|(place, ms)| ScoreRow {
                scene: place.to_string(),
                frames: ms.len(),
                metrics: mean(&ms),
            })
            .collect(),
        overall: ScoreRow {
            scene: "overall".into(),
            frames: all.len(),
            metrics: mean(&all),
        },
    })
}

impl fmt::Display for ScoreReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "alignment: {}", self.alignment.describe())?;
        writeln!(
            f,
            "pixels: truth > 0 and < {} m (sky cap), estimate finite; metrics per frame, then averaged",
            self.max_depth
        )?;
        writeln!(
            f,
            "{:<12} {:>7} {:>8} {:>8} {:>8}",
            "scene", "frames", "AbsRel", "RMSE", "δ<1.25"
        )?;
        for r in self.scenes.iter().chain(std::iter::once(&self.overall)) {
            writeln!(
                f,
                "{:<12} {:>7} {:>8.4} {:>8.3} {:>8.4}",
                r.scene, r.frames, r.metrics.abs_rel, r.metrics.rmse, r.metrics.delta1
            )?;
        }
        if self.frames_without_truth > 0 {
            writeln!(
                f,
                "({} estimated frames have no ground truth and were skipped)",
                self.frames_without_truth
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const OPTS: ScoreOptions = ScoreOptions {
        alignment: Alignment::None,
        max_depth: 80.0,
    };

    #[test]
    fn metrics_by_hand() {
        // truth 1, 2, 4 and sky (80, ignored); estimate 1, 3, 4.
        let t = Array2::from_shape_vec((1, 4), vec![1.0f32, 2.0, 4.0, 80.0]).unwrap();
        let e = Array2::from_shape_vec((1, 4), vec![1.0f32, 3.0, 4.0, 1.0]).unwrap();
        let m = frame_metrics(&e, &t, OPTS).unwrap();
        assert!((m.abs_rel - 0.5 / 3.0).abs() < 1e-12); // (0 + 1/2 + 0) / 3
        assert!((m.rmse - (1.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert!((m.delta1 - 2.0 / 3.0).abs() < 1e-12); // 3/2 = 1.5 fails
    }

    #[test]
    fn alignment_recovers_affine_estimates() {
        let t = Array2::from_shape_fn((4, 8), |(y, x)| 1.0 + (y * 8 + x) as f32 * 0.25);
        // relative disparity: 3/depth + 0.2
        let e = t.mapv(|d| 3.0 / d + 0.2);
        let m = frame_metrics(
            &e,
            &t,
            ScoreOptions {
                alignment: Alignment::Disparity,
                ..OPTS
            },
        )
        .unwrap();
        assert!(m.abs_rel < 1e-5 && m.delta1 == 1.0, "{m:?}");
        let e = t.mapv(|d| 0.5 * d - 0.1);
        let m = frame_metrics(
            &e,
            &t,
            ScoreOptions {
                alignment: Alignment::Depth,
                ..OPTS
            },
        )
        .unwrap();
        assert!(m.abs_rel < 1e-5, "{m:?}");
        assert_eq!(
            least_squares([(1.0, 3.0), (2.0, 5.0)].into_iter()),
            (2.0, 1.0)
        );
    }
}
