//! One episode scored: judge, stop scan, NE/SR, ISR and its token counts.

use serde_json::Value;

use super::judge::judge_all;
use super::metrics::{done_at, effective_speed, isr, navigation_error};
use super::params::{Params, Protocol};
use super::scan::{Step, scan};
use crate::episode::{Action, Complexity, Episode, EpisodeId, Place};
use crate::pyfloat;
use crate::run::{EpisodeRun, EvaluateFile, Prediction, StopType};

/// Everything evaluation knows about one episode of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeScore {
    /// The episode.
    pub id: EpisodeId,
    /// Low or high.
    pub complexity: Complexity,
    /// The subtask count behind the complexity split.
    pub subtask_count: usize,
    /// The verdict.
    pub kind: StopType,
    /// Where the scan settled.
    pub stop_t: f64,
    /// 1 on success.
    pub sr: u8,
    /// Navigation error, rounded to 3 decimals as stored.
    pub ne: f64,
    /// `(done, total)`.
    pub isr: (usize, usize),
    /// The label stop time.
    pub label_stop_time: f64,
    /// Number of predictions.
    pub steps: usize,
    /// The judge of each prediction, in file order.
    pub judges: Vec<bool>,
    /// Prompt token counts per step; `None` when the run has no token.json.
    pub tokens_prompt: Option<Vec<f64>>,
    /// Completion token counts per step.
    pub tokens_completion: Option<Vec<f64>>,
    /// The run had no folder for this episode (scored as a failure).
    pub missing: bool,
}

impl EpisodeScore {
    /// The scene.
    pub fn place(&self) -> Place {
        self.id.place
    }

    /// ISR as a fraction (0 when there are no subtasks).
    pub fn isr_fraction(&self) -> f64 {
        let (d, t) = self.isr;
        if t > 0 { d as f64 / t as f64 } else { 0.0 }
    }

    /// Mean prompt / completion tokens of this episode, untrimmed.
    pub fn mean_tokens(&self) -> (Option<f64>, Option<f64>) {
        let m = |v: &Option<Vec<f64>>| v.as_deref().and_then(crate::numeric::mean);
        (m(&self.tokens_prompt), m(&self.tokens_completion))
    }
}

/// Scores one episode. `run` is `None` when the run has no folder for it: that counts as a
/// run with no predictions, and is flagged `missing`.
pub fn score_episode(
    ep: &Episode,
    run: Option<&EpisodeRun>,
    params: &Params,
    protocol: Protocol,
) -> EpisodeScore {
    let preds: &[Prediction] = run.map(EpisodeRun::predictions).unwrap_or(&[]);
    let judges = judge_all(&ep.labels, preds);
    let steps: Vec<Step> = preds
        .iter()
        .zip(&judges)
        .map(|(p, &right)| Step {
            time: p.seconds(),
            stop: p.is_stop(),
            right,
        })
        .collect();
    let t_stop = ep.stop_time();
    let verdict = scan(&steps, t_stop, params, protocol);
    let length = ep.info.length;
    let (ne_raw, sr) = match (verdict.kind, protocol) {
        (StopType::NoStop, Protocol::A2a) => (0.0, 0),
        (kind, _) => {
            let (_, mut ne) = navigation_error(&ep.labels, verdict.stop_t, t_stop, length, params);
            if protocol == Protocol::Strict {
                ne += overshoot(ep, preds, verdict.stop_t, kind, params);
            }
            let success = kind != StopType::NoStop && ne < params.success_radius;
            (ne, success as u8)
        }
    };
    let total = run.and_then(|r| r.stl.as_ref()).map_or(0, Vec::len);
    let done = run
        .and_then(|r| r.log.as_deref())
        .map_or(0, |log| done_at(log, verdict.stop_t));
    let isr = isr(done, total, verdict.kind == StopType::NoStop, sr == 1);
    let tokens = run.and_then(|r| r.tokens.as_ref());
    EpisodeScore {
        id: ep.id,
        complexity: ep.complexity(),
        subtask_count: ep.subtask_count(),
        kind: verdict.kind,
        stop_t: verdict.stop_t,
        sr,
        ne: pyfloat::round(ne_raw, 3),
        isr,
        label_stop_time: t_stop,
        steps: preds.len(),
        judges,
        tokens_prompt: tokens.map(|t| {
            t.iter()
                .filter_map(|e| e.token_prompt)
                .map(|v| v as f64)
                .collect()
        }),
        tokens_completion: tokens.map(|t| {
            t.iter()
                .filter_map(|e| e.token_completion)
                .map(|v| v as f64)
                .collect()
        }),
        missing: run.is_none(),
    }
}

/// Strict protocol: metres walked past the label stop, from FORWARD predictions at or after
/// `T_stop` (up to the stop for valid_stop, all of them for no_stop), one step each.
fn overshoot(
    ep: &Episode,
    preds: &[Prediction],
    stop_t: f64,
    kind: StopType,
    params: &Params,
) -> f64 {
    let t_stop = ep.stop_time();
    let until = if kind == StopType::NoStop {
        f64::INFINITY
    } else {
        stop_t
    };
    let steps = preds
        .iter()
        .filter(|p| p.action.as_deref() == Some(Action::Forward.as_str()))
        .filter_map(Prediction::seconds)
        .filter(|&t| t >= t_stop && t < until)
        .count();
    steps as f64 * params.interval * effective_speed(&ep.labels, t_stop, ep.info.length, params)
}

/// The evaluate.json the reference would write for this score.
pub fn evaluate_file(
    score: &EpisodeScore,
    exp: &str,
    ep: &Episode,
    protocol: Protocol,
) -> EvaluateFile {
    // The reference stores NE as the integer 0 for no_stop (round(0, 3) of an int).
    let ne = if score.kind == StopType::NoStop && protocol == Protocol::A2a {
        Value::from(0)
    } else {
        Value::from(score.ne)
    };
    EvaluateFile {
        exp: exp.to_string(),
        episode_id: ep.id.to_string(),
        sr: Value::from(score.sr),
        ne,
        isr: [score.isr.0 as u64, score.isr.1 as u64],
        stop_t: Value::from(score.stop_t),
        kind: score.kind,
        path_length: ep.info.length_value(),
        label_stop_time: Value::from(score.label_stop_time),
        extra: Default::default(),
    }
}
