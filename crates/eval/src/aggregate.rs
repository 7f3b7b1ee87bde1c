//! Means over episodes, split by complexity and by scene.

use serde::Serialize;

use super::episode::EpisodeScore;
use agrivln_core::episode::{Complexity, Place};
use agrivln_core::numeric::tukey_mean;
use agrivln_core::run::StopType;

/// Means over a set of episodes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Aggregate {
    /// Number of episodes.
    pub episodes: usize,
    /// Mean success rate.
    #[serde(rename = "SR")]
    pub sr: f64,
    /// Mean navigation error in metres (no_stop zeros included under the reference protocol).
    #[serde(rename = "NE")]
    pub ne: f64,
    /// Mean independent success rate.
    #[serde(rename = "ISR")]
    pub isr: f64,
    /// Mean prompt tokens per step after Tukey trimming; `None` without token files.
    #[serde(rename = "TU_p")]
    pub tu_p: Option<f64>,
    /// Mean completion tokens per step after Tukey trimming.
    #[serde(rename = "TU_c")]
    pub tu_c: Option<f64>,
    /// Episodes per verdict.
    pub valid_stop: usize,
    /// Episodes that deviated.
    pub deviation: usize,
    /// Episodes that never stopped.
    pub no_stop: usize,
    /// Episodes the run has no folder for.
    pub missing: usize,
    /// Episodes with at least one failed step (a prediction with no action).
    pub failed_episodes: usize,
    /// Failed steps over all the episodes.
    pub failed_steps: usize,
}

/// Aggregates the given scores; `None` for an empty set.
pub fn aggregate<'a>(scores: impl IntoIterator<Item = &'a EpisodeScore>) -> Option<Aggregate> {
    let scores: Vec<&EpisodeScore> = scores.into_iter().collect();
    if scores.is_empty() {
        return None;
    }
    let n = scores.len() as f64;
    let pooled = |f: fn(&EpisodeScore) -> Option<&Vec<f64>>| {
        let mut any = false;
        let mut all = Vec::new();
        for s in &scores {
            if let Some(v) = f(s) {
                any = true;
                all.extend_from_slice(v);
            }
        }
        any.then(|| tukey_mean(&mut all)).flatten()
    };
    let count = |k: StopType| scores.iter().filter(|s| s.kind == k).count();
    Some(Aggregate {
        episodes: scores.len(),
        sr: scores.iter().map(|s| s.sr as f64).sum::<f64>() / n,
        ne: scores.iter().map(|s| s.ne).sum::<f64>() / n,
        isr: scores.iter().map(|s| s.isr_fraction()).sum::<f64>() / n,
        tu_p: pooled(|s| s.tokens_prompt.as_ref()),
        tu_c: pooled(|s| s.tokens_completion.as_ref()),
        valid_stop: count(StopType::ValidStop),
        deviation: count(StopType::Deviation),
        no_stop: count(StopType::NoStop),
        missing: scores.iter().filter(|s| s.missing).count(),
        failed_episodes: scores.iter().filter(|s| s.failed_steps > 0).count(),
        failed_steps: scores.iter().map(|s| s.failed_steps).sum(),
    })
}

/// The paper's splits: low complexity, high complexity, all, and each scene.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Splits {
    /// Subtask count 2 (or fewer).
    pub low: Option<Aggregate>,
    /// Subtask count ≥ 3.
    pub high: Option<Aggregate>,
    /// Every episode.
    pub all: Option<Aggregate>,
    /// Per scene, in the standard scene order, only scenes present.
    pub scenes: Vec<(Place, Aggregate)>,
}

impl Splits {
    /// Computes all splits.
    pub fn of(scores: &[EpisodeScore]) -> Splits {
        Splits {
            low: aggregate(scores.iter().filter(|s| s.complexity == Complexity::Low)),
            high: aggregate(scores.iter().filter(|s| s.complexity == Complexity::High)),
            all: aggregate(scores),
            scenes: Place::ALL
                .into_iter()
                .filter_map(|p| aggregate(scores.iter().filter(|s| s.place() == p)).map(|a| (p, a)))
                .collect(),
        }
    }

    /// The aggregate of one scene.
    pub fn scene(&self, p: Place) -> Option<&Aggregate> {
        self.scenes.iter().find(|(q, _)| *q == p).map(|(_, a)| a)
    }
}
