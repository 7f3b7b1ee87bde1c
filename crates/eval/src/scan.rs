//! Step 2 of docs/a2a-format.md, "Evaluation protocol": where did the robot stop, and why?

use super::params::{Params, Protocol};
use agrivln_core::episode::episode::STEPS_PAST_STOP_SECONDS;
use agrivln_core::episode::timekey::MAX_SECONDS;
use agrivln_core::pyfloat::round1;
use agrivln_core::run::StopType;

/// A prediction reduced to what the scan needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// Time in seconds (reference arithmetic); `None` for an unparseable key.
    pub time: Option<f64>,
    /// The action is exactly `[STOP]`.
    pub stop: bool,
    /// The judge said true.
    pub right: bool,
}

/// Judges the predictions and reduces them to scan steps (the judges come back too, in file
/// order), so the evaluator and the runner's early exit build the same input.
pub fn judged_steps(
    labels: &agrivln_core::episode::Labels,
    preds: &[agrivln_core::run::PredictionCore],
    protocol: Protocol,
) -> (Vec<bool>, Vec<Step>) {
    let judges = super::judge::judge_all(labels, preds, protocol);
    let steps = preds
        .iter()
        .zip(&judges)
        .map(|(p, &right)| Step {
            time: p.seconds(),
            stop: p.is_stop(),
            right,
        })
        .collect();
    (judges, steps)
}

/// The scan's verdict.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Verdict {
    /// valid_stop, deviation or no_stop.
    pub kind: StopType,
    /// When the robot stopped; for no_stop under the reference protocol, the label stop.
    pub stop_t: f64,
}

/// Runs the stop scan of the chosen protocol.
pub fn scan(steps: &[Step], t_stop: f64, params: &Params, protocol: Protocol) -> Verdict {
    match protocol {
        Protocol::A2a => scan_a2a(steps, t_stop, params),
        Protocol::Strict => scan_strict(steps, t_stop, params),
    }
}

fn stop_at(steps: &[Step], t: f64) -> bool {
    let key = round1(t);
    steps.iter().any(|s| s.stop && s.time == Some(key))
}

/// The window check: true when the predictions in `[round(max(0, t − τ), 1), round(t, 1)]`
/// exist and fewer than the threshold share of them are right.
fn deviates(steps: &[Step], t: f64, params: &Params) -> bool {
    let start = round1(f64::max(0.0, t - params.window));
    let end = round1(t);
    let (mut n, mut right) = (0usize, 0usize);
    for s in steps {
        if let Some(time) = s.time
            && start <= time
            && time <= end
        {
            n += 1;
            right += s.right as usize;
        }
    }
    n > 0 && (right as f64 / n as f64) < params.accuracy
}

/// The latest time any prediction holds, or `None` when none has a time.
fn last_time(steps: &[Step]) -> Option<f64> {
    steps
        .iter()
        .filter_map(|s| s.time)
        .fold(None, |m, t| Some(m.map_or(t, |m: f64| m.max(t))))
}

/// Whether the scan can stop at grid time `t` and still give the verdict the full loop gives:
/// once the window's start is past the last prediction neither a stop nor a deviation can be
/// found at `t` or later (both need a prediction at or after the window's start, which only
/// grows). Ending here keeps a wrong `T_stop` such as 1e9 s from costing billions of rounds
/// whatever the caller validated; a grid that no longer advances (`round(t + interval, 1) ==
/// t`) ends it too.
/// The scan never looks past [`SCAN_END`] either: no episode that validation accepts lasts
/// longer, and a prediction time such as `99999999999'0` must not cost 5·10^11 rounds.
fn past_every_prediction(t: f64, last: Option<f64>, params: &Params) -> bool {
    t > SCAN_END || last.is_none_or(|last| round1(f64::max(0.0, t - params.window)) > last)
}

/// The longest episode label validation accepts, plus the two steps a method runs past it.
const SCAN_END: f64 = MAX_SECONDS + STEPS_PAST_STOP_SECONDS;

fn next_grid_time(t: f64, params: &Params) -> Option<f64> {
    let next = round1(t + params.interval);
    (next > t).then_some(next)
}

/// The accuracy window `[start, end]` a deviation verdict with `stop_t` was judged on: the
/// scan stood at `t = stop_t + window * 0.5` and looked back over `[t − window, t]`.
pub fn deviation_window(stop_t: f64, params: &Params) -> (f64, f64) {
    let t = round1(stop_t + params.window * 0.5);
    (round1(f64::max(0.0, t - params.window)), t)
}

/// The reference scan, float for float: `t = τ/2`, then `t = round(t + interval, 1)` while
/// `t ≤ T_stop`.
pub fn scan_a2a(steps: &[Step], t_stop: f64, params: &Params) -> Verdict {
    let last = last_time(steps);
    let mut t = params.window / 2.0;
    while t <= t_stop && !past_every_prediction(t, last, params) {
        if stop_at(steps, t) {
            return Verdict {
                kind: StopType::ValidStop,
                stop_t: t,
            };
        }
        if deviates(steps, t, params) {
            return Verdict {
                kind: StopType::Deviation,
                stop_t: round1(t - params.window * 0.5),
            };
        }
        match next_grid_time(t, params) {
            Some(next) => t = next,
            None => break,
        }
    }
    Verdict {
        kind: StopType::NoStop,
        stop_t: t_stop,
    }
}

/// The fixed scan: from 0 s to the last prediction, a `[STOP]` is seen at any step; the
/// deviation check runs over the same span as the reference (`τ/2 ≤ t ≤ T_stop`). A
/// `no_stop` settles at the last prediction at or before the label stop (0 when none), so
/// the forward path still ahead of the robot becomes its NE.
pub(crate) fn scan_strict(steps: &[Step], t_stop: f64, params: &Params) -> Verdict {
    let last = last_time(steps);
    let end = f64::max(t_stop, last.unwrap_or(f64::NEG_INFINITY));
    let mut t = 0.0;
    while t <= end && !past_every_prediction(t, last, params) {
        if stop_at(steps, t) {
            return Verdict {
                kind: StopType::ValidStop,
                stop_t: t,
            };
        }
        if t >= params.window / 2.0 && t <= t_stop && deviates(steps, t, params) {
            return Verdict {
                kind: StopType::Deviation,
                stop_t: round1(t - params.window * 0.5),
            };
        }
        match next_grid_time(t, params) {
            Some(next) => t = next,
            None => break,
        }
    }
    let reached = steps
        .iter()
        .filter_map(|s| s.time)
        .filter(|&time| time <= t_stop)
        .fold(0.0, f64::max);
    Verdict {
        kind: StopType::NoStop,
        stop_t: reached,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Steps at 0.0, 0.2, … with the given (stop, right) flags.
    fn steps(flags: &[(bool, bool)]) -> Vec<Step> {
        flags
            .iter()
            .enumerate()
            .map(|(i, &(stop, right))| Step {
                time: Some(round1(i as f64 * 0.2)),
                stop,
                right,
            })
            .collect()
    }

    fn all_right(n: usize) -> Vec<(bool, bool)> {
        vec![(false, true); n]
    }

    const P: Params = Params {
        interval: 0.2,
        window: 4.0,
        speed: 1.3,
        success_radius: 2.0,
        accuracy: 0.5,
    };

    #[test]
    fn stop_inside_the_window_is_valid() {
        let mut f = all_right(40);
        f[30] = (true, true); // 6.0 s
        let v = scan_a2a(&steps(&f), 7.0, &P);
        assert_eq!(
            v,
            Verdict {
                kind: StopType::ValidStop,
                stop_t: 6.0
            }
        );
    }

    #[test]
    fn stop_before_two_seconds_is_not_seen() {
        let mut f = all_right(40);
        f[9] = (true, true); // 1.8 s
        assert_eq!(scan_a2a(&steps(&f), 7.0, &P).kind, StopType::NoStop);
        // …but strict sees it.
        assert_eq!(
            scan_strict(&steps(&f), 7.0, &P),
            Verdict {
                kind: StopType::ValidStop,
                stop_t: 1.8
            }
        );
    }

    #[test]
    fn scan_edges_are_inclusive() {
        let mut f = all_right(40);
        f[10] = (true, true); // exactly 2.0 s
        assert_eq!(scan_a2a(&steps(&f), 7.0, &P).stop_t, 2.0);
        let mut f = all_right(40);
        f[35] = (true, true); // exactly T_stop = 7.0
        assert_eq!(scan_a2a(&steps(&f), 7.0, &P).stop_t, 7.0);
        let mut f = all_right(40);
        f[36] = (true, true); // 7.2 > T_stop
        assert_eq!(scan_a2a(&steps(&f), 7.0, &P).kind, StopType::NoStop);
        assert_eq!(scan_a2a(&steps(&f), 7.0, &P).stop_t, 7.0);
        assert_eq!(scan_strict(&steps(&f), 7.0, &P).stop_t, 7.2);
    }

    #[test]
    fn deviation_when_accuracy_drops_below_half() {
        // 0.0 … 1.8 right (10), 2.0 … wrong. At t = 2.0 the window [0, 2.0] holds 11
        // predictions, 10 right. At t = 3.8: window [0, 3.8] = 20 preds, 10 right → 0.5, not
        // below. At t = 4.0: window [0, 4.0] = 21 preds, 10 right → deviation at 4.0 - 2.0.
        let mut f = all_right(10);
        f.extend(vec![(false, false); 30]);
        let v = scan_a2a(&steps(&f), 7.0, &P);
        assert_eq!(
            v,
            Verdict {
                kind: StopType::Deviation,
                stop_t: 2.0
            }
        );
    }

    #[test]
    fn window_slides() {
        // Right until 5.8, then wrong: at t the window is [t-4, t] (21 steps); it turns
        // below half when 11 of 21 are wrong: wrong from 6.0 → t = 6.0 + 10·0.2 = 8.0.
        let mut f = all_right(30);
        f.extend(vec![(false, false); 20]);
        let v = scan_a2a(&steps(&f), 9.0, &P);
        assert_eq!(
            v,
            Verdict {
                kind: StopType::Deviation,
                stop_t: 6.0
            }
        );
    }

    #[test]
    fn no_predictions_is_no_stop() {
        assert_eq!(
            scan_a2a(&[], 5.0, &P),
            Verdict {
                kind: StopType::NoStop,
                stop_t: 5.0
            }
        );
        assert_eq!(
            scan_strict(&[], 5.0, &P),
            Verdict {
                kind: StopType::NoStop,
                stop_t: 0.0
            }
        );
    }

    #[test]
    fn label_stop_before_scan_start() {
        // T_stop = 1.0 < 2.0: the loop never runs.
        let f = vec![(true, true); 10];
        assert_eq!(scan_a2a(&steps(&f), 1.0, &P).kind, StopType::NoStop);
        assert_eq!(scan_strict(&steps(&f), 1.0, &P).stop_t, 0.0);
    }

    #[test]
    fn a_huge_label_stop_ends_with_the_predictions() {
        // Without the early end this is 5·10^9 rounds (minutes); with it, a few dozen.
        let started = std::time::Instant::now();
        let f = all_right(40);
        for t_stop in [1e9, 1e300, f64::INFINITY] {
            assert_eq!(
                scan_a2a(&steps(&f), t_stop, &P),
                Verdict {
                    kind: StopType::NoStop,
                    stop_t: t_stop
                }
            );
            assert_eq!(
                scan_strict(&steps(&f), t_stop, &P),
                Verdict {
                    kind: StopType::NoStop,
                    stop_t: 7.8
                }
            );
        }
        // A stop far past any accepted episode is not looked for: the scan ends at the bound
        // (and a grid that stops advancing, round(1e17 + 0.2, 1) == 1e17, would end it too).
        for time in [1e9, 1e17, 1e300] {
            let far = [Step {
                time: Some(time),
                stop: true,
                right: true,
            }];
            assert_eq!(scan_strict(&far, 1e300, &P).kind, StopType::NoStop);
            assert_eq!(scan_a2a(&far, 1e300, &P).kind, StopType::NoStop);
        }
        assert_eq!(next_grid_time(1e17, &P), None);
        assert!(started.elapsed() < std::time::Duration::from_secs(5));
    }

    #[test]
    fn deviation_window_is_the_window_the_scan_found_the_deviation_in() {
        // Right from 0.0 to 4.8 s, wrong from 5.0 s (forest_2 of tests/fixtures/a2a). At
        // t = 6.8 the window [2.8, 6.8] holds 11 right of 21; at t = 7.0, [3.0, 7.0] holds
        // 10 of 21: the deviation, back-dated to 5.0.
        let mut f = all_right(25);
        f.extend(vec![(false, false); 30]);
        let s = steps(&f);
        let v = scan_a2a(&s, 10.0, &P);
        assert_eq!((v.kind, v.stop_t), (StopType::Deviation, 5.0));
        assert_eq!(deviation_window(v.stop_t, &P), (3.0, 7.0));
        assert!(deviates(&s, 7.0, &P) && !deviates(&s, 6.8, &P));
        // Wrong from the start: found at the first scan time, 2.0, over [0, 2.0].
        let s = steps(&[(false, false); 30]);
        let v = scan_a2a(&s, 5.0, &P);
        assert_eq!((v.kind, v.stop_t), (StopType::Deviation, 0.0));
        assert_eq!(deviation_window(v.stop_t, &P), (0.0, 2.0));
    }

    #[test]
    fn a_stop_on_the_last_step_a_method_may_run_is_seen_and_one_past_it_is_not() {
        // The longest accepted episode's label stop at MAX_SECONDS, and the two steps a method
        // runs past it: a stop on the second of them is the last the scans look for.
        let at = |time: f64| {
            [Step {
                time: Some(round1(time)),
                stop: true,
                right: true,
            }]
        };
        let last = MAX_SECONDS + 2.0 * P.interval;
        type Scan = fn(&[Step], f64, &Params) -> Verdict;
        for scan in [scan_a2a as Scan, scan_strict] {
            assert_eq!(
                scan(&at(last), 1e9, &P),
                Verdict {
                    kind: StopType::ValidStop,
                    stop_t: round1(last)
                }
            );
            assert_eq!(scan(&at(last + P.interval), 1e9, &P).kind, StopType::NoStop);
        }
    }

    /// The scans as they were before the early end: the oracle.
    fn full_a2a(steps: &[Step], t_stop: f64, params: &Params) -> Verdict {
        let mut t = params.window / 2.0;
        while t <= t_stop {
            if stop_at(steps, t) {
                return Verdict {
                    kind: StopType::ValidStop,
                    stop_t: t,
                };
            }
            if deviates(steps, t, params) {
                return Verdict {
                    kind: StopType::Deviation,
                    stop_t: round1(t - params.window * 0.5),
                };
            }
            t = round1(t + params.interval);
        }
        Verdict {
            kind: StopType::NoStop,
            stop_t: t_stop,
        }
    }

    fn full_strict(steps: &[Step], t_stop: f64, params: &Params) -> Verdict {
        let last = steps
            .iter()
            .filter_map(|s| s.time)
            .fold(f64::NEG_INFINITY, f64::max);
        let end = f64::max(t_stop, last);
        let mut t = 0.0;
        while t <= end {
            if stop_at(steps, t) {
                return Verdict {
                    kind: StopType::ValidStop,
                    stop_t: t,
                };
            }
            if t >= params.window / 2.0 && t <= t_stop && deviates(steps, t, params) {
                return Verdict {
                    kind: StopType::Deviation,
                    stop_t: round1(t - params.window * 0.5),
                };
            }
            t = round1(t + params.interval);
        }
        let reached = steps
            .iter()
            .filter_map(|s| s.time)
            .filter(|&time| time <= t_stop)
            .fold(0.0, f64::max);
        Verdict {
            kind: StopType::NoStop,
            stop_t: reached,
        }
    }

    proptest::proptest! {
        #[test]
        fn the_early_end_gives_the_full_loops_verdicts(
            flags in proptest::collection::vec((proptest::bool::weighted(0.05), proptest::bool::ANY), 0..80),
            t_stop in 0.0f64..40.0,
        ) {
            let s = steps(&flags);
            proptest::prop_assert_eq!(scan_a2a(&s, t_stop, &P), full_a2a(&s, t_stop, &P));
            proptest::prop_assert_eq!(scan_strict(&s, t_stop, &P), full_strict(&s, t_stop, &P));
        }
    }

    #[test]
    fn unparseable_times_are_ignored() {
        let s = [Step {
            time: None,
            stop: true,
            right: false,
        }];
        assert_eq!(scan_a2a(&s, 5.0, &P).kind, StopType::NoStop);
    }
}
