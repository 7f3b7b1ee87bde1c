//! One episode scored: judge, stop scan, NE/SR, ISR and its token counts.

use serde_json::Value;

use super::metrics::{done_at, effective_speed, isr, navigation_error};
use super::params::{Params, Protocol};
use super::scan::{judged_steps, scan};
use agrivln_core::episode::{Action, Complexity, Episode, EpisodeId, Place};
use agrivln_core::pyfloat;
use agrivln_core::run::{EvalRun, EvaluateFile, PredictionCore, StopType};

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
    /// `(done, total)`. `done` is -1 for a `no_stop` with an empty STL.json under the A2A
    /// protocol, as the reference writes it.
    pub isr: (i64, usize),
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
    /// Predictions with no action: steps the model failed (an error from the server, or a
    /// reply with no action in it).
    pub failed_steps: usize,
    /// Why the reference evaluator raises an exception on this episode, which agrivln
    /// scores all the same (docs/a2a-format.md, "Reference quirks"); `None` when it scores
    /// it too.
    pub reference_fails: Option<&'static str>,
}

impl EpisodeScore {
    /// The scene.
    pub fn place(&self) -> Place {
        self.id.place
    }

    /// ISR as a fraction (0 when there are no subtasks).
    pub(crate) fn isr_fraction(&self) -> f64 {
        let (d, t) = self.isr;
        if t > 0 { d as f64 / t as f64 } else { 0.0 }
    }

    /// Mean prompt / completion tokens of this episode, untrimmed.
    pub fn mean_tokens(&self) -> (Option<f64>, Option<f64>) {
        let m = |v: &Option<Vec<f64>>| v.as_deref().and_then(agrivln_core::numeric::mean);
        (m(&self.tokens_prompt), m(&self.tokens_completion))
    }
}

/// The score of `predictions` alone on `ep`, as the reference scores them (no subtask
/// list, log or tokens, default parameters): what a reader of a run's actions, not of its
/// whole folder, asks (the misalignment finder ranks its cases by it).
pub fn score_actions(ep: &Episode, predictions: Vec<PredictionCore>) -> EpisodeScore {
    score_episode(
        ep,
        Some(&EvalRun {
            predictions,
            has_predictions: true,
            subtasks: None,
            log: None,
            tokens: None,
        }),
        &Params::default(),
        Protocol::A2a,
    )
}

/// Scores one episode. `run` is `None` when the run has no folder for it: that counts as a
/// run with no predictions, and is flagged `missing`.
pub fn score_episode(
    ep: &Episode,
    run: Option<&EvalRun>,
    params: &Params,
    protocol: Protocol,
) -> EpisodeScore {
    let preds: &[PredictionCore] = run.map_or(&[], |r| &r.predictions);
    let (judges, steps) = judged_steps(&ep.labels, preds, protocol);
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
    let total = run.and_then(|r| r.subtasks).unwrap_or(0);
    let done = run
        .and_then(|r| r.log.as_deref())
        .map_or(0, |log| done_at(log, verdict.stop_t));
    let isr = isr(
        done,
        total,
        verdict.kind == StopType::NoStop,
        sr == 1,
        protocol,
    );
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
        failed_steps: preds.iter().filter(|p| p.action.is_none()).count(),
        reference_fails: reference_failure(ep, run, &steps, params, verdict.kind, protocol),
    }
}

/// The first exception the reference's `evaluate()` (`mde_agrivln/evaluate.py`) raises on
/// this episode, in the order it reads the files, as one phrase; `None` when it scores it.
fn reference_failure(
    ep: &Episode,
    run: Option<&EvalRun>,
    steps: &[super::scan::Step],
    params: &Params,
    kind: StopType,
    protocol: Protocol,
) -> Option<&'static str> {
    let Some(run) = run else {
        return Some("its run folder is missing");
    };
    if !run.has_predictions {
        return Some("predict.json is missing");
    }
    if steps.iter().any(|s| s.time.is_none()) {
        return Some("a predict.json time is not two int() halves");
    }
    // The length is only read for an episode that stopped or deviated (`path_length > 0`).
    if ep.info.length.is_none() {
        let kind = match protocol {
            Protocol::A2a => kind,
            Protocol::Strict => scan(steps, ep.stop_time(), params, Protocol::A2a).kind,
        };
        if kind != StopType::NoStop {
            return Some("info.json has no numeric length");
        }
    }
    if run.log.is_none() {
        return Some("log.json is missing");
    }
    if run.subtasks.is_none() {
        return Some("STL.json is missing");
    }
    let log = run.log.as_deref().unwrap_or_default();
    if log
        .iter()
        .any(|e| agrivln_core::episode::timekey::reference_seconds(&e.time).is_none())
    {
        return Some("a log.json time is not two int() halves");
    }
    None
}

/// Strict protocol: metres walked past the label stop, from FORWARD predictions at or after
/// `T_stop` (up to the stop for valid_stop, all of them for no_stop), one step each.
fn overshoot(
    ep: &Episode,
    preds: &[PredictionCore],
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
        .filter_map(PredictionCore::seconds)
        .filter(|&t| t >= t_stop && t < until)
        .count();
    steps as f64 * params.interval * effective_speed(&ep.labels, t_stop, ep.info.length, params)
}

/// The evaluate.json the reference would write for this score.
pub(crate) fn evaluate_file(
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
    // The label stop as label.json wrote it (an integer stays one); a2a's no_stop settles
    // on it, so its stop_t is written the same way.
    let label_stop_time = ep
        .labels
        .stop_time_value()
        .unwrap_or_else(|| Value::from(score.label_stop_time));
    let stop_t = if score.kind == StopType::NoStop && protocol == Protocol::A2a {
        label_stop_time.clone()
    } else {
        Value::from(score.stop_t)
    };
    EvaluateFile {
        exp: exp.to_string(),
        episode_id: ep.id.to_string(),
        sr: Value::from(score.sr),
        ne,
        isr: [score.isr.0, i64::try_from(score.isr.1).unwrap_or(i64::MAX)],
        stop_t,
        kind: score.kind,
        path_length: ep.info.length_value(),
        label_stop_time,
        extra: Default::default(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use agrivln_core::episode::{Info, Labels, Segment, TimeKey};
    use agrivln_core::run::{EpisodeRun, LogEntry, Prediction, StepState, Subtask, SubtaskState};
    use proptest::prelude::*;
    use serde_json::json;

    fn episode(length: f64, segs: &[(Action, f64, f64)]) -> Episode {
        let (info, _) = Info::from_value(
            std::path::Path::new("info.json"),
            json!({"instruction": "go", "length": length}),
        );
        Episode {
            id: "farm_1".parse().unwrap(),
            dir: "farm_1".into(),
            info,
            labels: Labels::new(
                segs.iter()
                    .map(|&(action, start, end)| Segment { action, start, end })
                    .collect(),
            ),
        }
    }

    fn run_with(actions: &[Option<&str>]) -> EpisodeRun {
        EpisodeRun {
            predictions: Some(
                actions
                    .iter()
                    .enumerate()
                    .map(|(i, a)| Prediction::new(TimeKey::from_step(i), *a))
                    .collect(),
            ),
            ..Default::default()
        }
    }

    const F: Option<&str> = Some("[FORWARD]");
    const S: Option<&str> = Some("[STOP]");

    #[test]
    fn empty_predictions_never_stop() {
        let ep = episode(
            10.0,
            &[(Action::Forward, 0.0, 6.0), (Action::Stop, 6.0, 7.0)],
        );
        let s = score_episode(
            &ep,
            Some(&EvalRun::from(&run_with(&[]))),
            &Params::default(),
            Protocol::A2a,
        );
        assert_eq!(
            (s.kind, s.sr, s.ne, s.stop_t),
            (StopType::NoStop, 0, 0.0, 6.0)
        );
        let s = score_episode(
            &ep,
            Some(&EvalRun::from(&run_with(&[]))),
            &Params::default(),
            Protocol::Strict,
        );
        // Strict: the whole path is still ahead.
        assert_eq!(
            (s.kind, s.sr, s.ne, s.stop_t),
            (StopType::NoStop, 0, 10.0, 0.0)
        );
    }

    #[test]
    fn ne_is_rounded_to_three_decimals_after_the_success_test() {
        // Stop at 4.0 of 6 s forward, 10 m: NE = 10/3 = 3.333…
        let ep = episode(
            10.0,
            &[(Action::Forward, 0.0, 6.0), (Action::Stop, 6.0, 7.0)],
        );
        let mut a = vec![F; 20];
        a.push(S);
        let s = score_episode(
            &ep,
            Some(&EvalRun::from(&run_with(&a))),
            &Params::default(),
            Protocol::A2a,
        );
        assert_eq!(
            (s.kind, s.stop_t, s.ne, s.sr),
            (StopType::ValidStop, 4.0, 3.333, 0)
        );
        // Stop at 5.0: NE = 10/6 = 1.667 → success.
        let mut a = vec![F; 25];
        a.push(S);
        let s = score_episode(
            &ep,
            Some(&EvalRun::from(&run_with(&a))),
            &Params::default(),
            Protocol::A2a,
        );
        assert_eq!((s.ne, s.sr), (1.667, 1));
    }

    #[test]
    fn success_sets_isr_to_full_and_uses_the_log_otherwise() {
        let ep = episode(
            13.0,
            &[(Action::Forward, 0.0, 10.0), (Action::Stop, 10.0, 11.0)],
        );
        let mut run = run_with(&[vec![F; 15], vec![S]].concat()); // stop at 3.0: NE 9.1
        run.stl = Some((1..=3).map(|i| Subtask::new(i, "", "", "")).collect());
        run.log = Some(vec![LogEntry {
            time: "2'0".into(),
            subtask_list: vec![
                StepState::new(1, SubtaskState::Done),
                StepState::new(2, SubtaskState::Doing),
                StepState::new(3, SubtaskState::Pending),
            ],
            extra: Default::default(),
        }]);
        let s = score_episode(
            &ep,
            Some(&EvalRun::from(&run)),
            &Params::default(),
            Protocol::A2a,
        );
        assert_eq!((s.sr, s.ne, s.isr), (0, 9.1, (1, 3)));
        // Stopping at 9.0 succeeds (NE 1.3) and counts every subtask.
        let mut run2 = run.clone();
        run2.predictions = run_with(&[vec![F; 45], vec![S]].concat()).predictions;
        let s = score_episode(
            &ep,
            Some(&EvalRun::from(&run2)),
            &Params::default(),
            Protocol::A2a,
        );
        assert_eq!((s.sr, s.ne, s.isr), (1, 1.3, (3, 3)));
    }

    #[test]
    fn strict_counts_overshoot_after_the_label_stop() {
        // 6 s forward over 7.8 m (1.3 m/s); the model walks two steps past and stops at 6.4.
        let ep = episode(
            7.8,
            &[(Action::Forward, 0.0, 6.0), (Action::Stop, 6.0, 7.0)],
        );
        let mut a = vec![F; 32];
        a.push(S);
        let s = score_episode(
            &ep,
            Some(&EvalRun::from(&run_with(&a))),
            &Params::default(),
            Protocol::A2a,
        );
        assert_eq!(s.kind, StopType::NoStop);
        let s = score_episode(
            &ep,
            Some(&EvalRun::from(&run_with(&a))),
            &Params::default(),
            Protocol::Strict,
        );
        assert_eq!(
            (s.kind, s.stop_t, s.ne, s.sr),
            (StopType::ValidStop, 6.4, 0.52, 1)
        );
    }

    #[test]
    fn evaluate_file_writes_reference_types() {
        let ep = episode(
            7.8,
            &[(Action::Forward, 0.0, 6.0), (Action::Stop, 6.0, 7.0)],
        );
        let s = score_episode(
            &ep,
            Some(&EvalRun::from(&run_with(&[]))),
            &Params::default(),
            Protocol::A2a,
        );
        let f = evaluate_file(&s, "exp", &ep, Protocol::A2a);
        let v = serde_json::to_value(&f).unwrap();
        assert_eq!(
            v,
            // No STL.json: total 0, and no_stop's total − 1 is -1, as the reference writes.
            json!({"exp": "exp", "episode_id": "farm_1", "SR": 0, "NE": 0, "ISR": [-1, 0],
                   "stop_t": 6.0, "type": "no_stop", "path_length": 7.8, "label_stop_time": 6.0})
        );
        assert!(
            v["NE"].is_u64(),
            "no_stop NE is the integer 0, as the reference writes it"
        );
    }

    fn arb_action() -> impl Strategy<Value = Option<String>> {
        prop_oneof![
            Just(None),
            prop::sample::select(vec![
                "[FORWARD]",
                "[LEFT ROTATE]",
                "[RIGHT ROTATE]",
                "[STOP]",
                "[WAIT]"
            ])
            .prop_map(|s| Some(s.to_string())),
            ".{0,8}".prop_map(Some),
        ]
    }

    fn arb_time() -> impl Strategy<Value = String> {
        prop_oneof![
            (0u32..200).prop_map(|i| TimeKey::from_step(i as usize).to_string()),
            (0u32..400).prop_map(|t| TimeKey::from_tenths(t).to_string()),
            ".{0,6}",
        ]
    }

    fn arb_labels() -> impl Strategy<Value = Vec<(Action, f64, f64)>> {
        prop::collection::vec(
            (prop::sample::select(Action::ALL.to_vec()), 0.05f64..8.0),
            0..6,
        )
        .prop_map(|v| {
            let mut t = 0.0;
            let mut out = Vec::new();
            for (a, d) in v {
                out.push((a, t, t + d));
                t += d;
            }
            out.push((Action::Stop, t, t + 1.0));
            out
        })
    }

    proptest! {
        #[test]
        fn scoring_never_panics_and_stays_in_range(
            labels in arb_labels(),
            length in prop_oneof![Just(-1.0), 0.0f64..50.0],
            preds in prop::collection::vec((arb_time(), arb_action()), 0..80),
            strict in any::<bool>(),
        ) {
            let ep = episode(length, &labels);
            let run = EpisodeRun {
                predictions: Some(preds.iter().map(|(t, a)| Prediction {
                    time: t.clone(),
                    action: a.clone(),
                    thought: None,
                    state: None,
                    judge: json!("null"),
                    extra: Default::default(),
                }).collect()),
                ..Default::default()
            };
            let protocol = if strict { Protocol::Strict } else { Protocol::A2a };
            let s = score_episode(&ep, Some(&EvalRun::from(&run)), &Params::default(), protocol);
            prop_assert!(s.sr <= 1);
            prop_assert!(s.ne >= 0.0 && s.ne.is_finite());
            prop_assert!(s.isr.0 <= s.isr.1 as i64);
            prop_assert_eq!(s.judges.len(), preds.len());
            if s.sr == 1 { prop_assert!(s.ne <= 2.0); }
            if !strict && s.kind == StopType::NoStop { prop_assert_eq!(s.ne, 0.0); }
            if !strict && s.kind == StopType::ValidStop {
                prop_assert!(s.stop_t >= 2.0 && s.stop_t <= ep.stop_time());
            }
        }
    }
}
