//! Steps 3 and 4 of docs/a2a-format.md, "Evaluation protocol": navigation error, success and
//! the independent success rate.

use super::params::{Params, Protocol};
use agrivln_core::episode::{Action, Labels};
use agrivln_core::run::LogEntry;

fn overlap(a_start: f64, a_end: f64, b_start: f64, b_end: f64) -> f64 {
    f64::max(0.0, f64::min(a_end, b_end) - f64::max(a_start, b_start))
}

/// Forward seconds of the labels inside `[from, to]`.
pub fn forward_seconds(labels: &Labels, from: f64, to: f64) -> f64 {
    labels
        .segments
        .iter()
        .filter(|s| s.action == Action::Forward)
        .map(|s| overlap(s.start, s.end, from, to))
        .sum()
}

/// The reference's NE: `t1` = forward time between the stop and the label stop, `t2` =
/// forward time before the label stop, `rel = t1 / t2` (0 when t2 = 0); NE = rel × length
/// when the length is known (> 0), else t1 × speed. Returns (rel, NE), unrounded.
pub(crate) fn navigation_error(
    labels: &Labels,
    stop_t: f64,
    t_stop: f64,
    length: Option<f64>,
    params: &Params,
) -> (f64, f64) {
    let t1 = forward_seconds(labels, stop_t, t_stop);
    let t2 = forward_seconds(labels, 0.0, t_stop);
    let rel = if t2 > 0.0 { t1 / t2 } else { 0.0 };
    let ne = match length {
        Some(l) if l > 0.0 => rel * l,
        _ => t1 * params.speed,
    };
    (rel, ne)
}

/// Metres per second of label forward motion: length / forward time when both are known,
/// else the nominal speed. Used to turn overshoot steps into metres (strict protocol).
pub(crate) fn effective_speed(
    labels: &Labels,
    t_stop: f64,
    length: Option<f64>,
    params: &Params,
) -> f64 {
    let t2 = forward_seconds(labels, 0.0, t_stop);
    match length {
        Some(l) if l > 0.0 && t2 > 0.0 => l / t2,
        _ => params.speed,
    }
}

/// The done count of the last log entry at or before `stop_t` (the first of equal times),
/// or 0 when there is none.
pub(crate) fn done_at(log: &[LogEntry], stop_t: f64) -> usize {
    let mut best: Option<(f64, &LogEntry)> = None;
    for e in log {
        let Some(t) = agrivln_core::episode::timekey::reference_seconds(&e.time) else {
            continue;
        };
        if t <= stop_t && best.is_none_or(|(bt, _)| t > bt) {
            best = Some((t, e));
        }
    }
    best.map(|(_, e)| e.done_count()).unwrap_or(0)
}

/// ISR `[done, total]` with the reference's overrides: `no_stop` → total − 1, success →
/// total. With an empty STL.json a `no_stop` is `[-1, 0]` under [`Protocol::A2a`], as the
/// reference writes it; [`Protocol::Strict`] does not count below 0. The fraction is 0
/// either way.
pub fn isr(
    done: usize,
    total: usize,
    no_stop: bool,
    success: bool,
    protocol: Protocol,
) -> (i64, usize) {
    let n = |x: usize| i64::try_from(x).unwrap_or(i64::MAX);
    if no_stop {
        match protocol {
            Protocol::A2a => (n(total) - 1, total),
            Protocol::Strict => (n(total.saturating_sub(1)), total),
        }
    } else if success {
        (n(total), total)
    } else {
        (n(done), total)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use agrivln_core::episode::Segment;
    use agrivln_core::run::{StepState, SubtaskState};

    fn seg(action: Action, start: f64, end: f64) -> Segment {
        Segment { action, start, end }
    }

    fn labels() -> Labels {
        // 4 s forward, 1 s rotate, 3 s forward, stop at 8.0.
        Labels::new(vec![
            seg(Action::Forward, 0.0, 4.0),
            seg(Action::LeftRotate, 4.0, 5.0),
            seg(Action::Forward, 5.0, 8.0),
            seg(Action::Stop, 8.0, 9.0),
        ])
    }

    #[test]
    fn ne_is_the_share_of_forward_path_left() {
        let p = Params::default();
        // Stop at 6.0: 2 s of 7 s forward left; length 14 m → 4 m.
        let (rel, ne) = navigation_error(&labels(), 6.0, 8.0, Some(14.0), &p);
        assert_eq!(rel, 2.0 / 7.0);
        assert!((ne - 4.0).abs() < 1e-12);
        // Stopping during the rotation leaves the second forward stretch: 3 s.
        let (_, ne) = navigation_error(&labels(), 4.5, 8.0, Some(14.0), &p);
        assert!((ne - 6.0).abs() < 1e-12);
    }

    #[test]
    fn unknown_length_uses_speed() {
        let p = Params::default();
        for l in [None, Some(0.0), Some(-1.0)] {
            let (_, ne) = navigation_error(&labels(), 6.0, 8.0, l, &p);
            assert!((ne - 2.6).abs() < 1e-12, "{l:?}");
        }
    }

    #[test]
    fn no_forward_motion_gives_zero() {
        let l = Labels::new(vec![
            seg(Action::LeftRotate, 0.0, 3.0),
            seg(Action::Stop, 3.0, 4.0),
        ]);
        let (rel, ne) = navigation_error(&l, 2.0, 3.0, Some(10.0), &Params::default());
        assert_eq!((rel, ne), (0.0, 0.0));
    }

    #[test]
    fn stop_after_label_stop_has_no_error() {
        let (_, ne) = navigation_error(&labels(), 8.4, 8.0, Some(14.0), &Params::default());
        assert_eq!(ne, 0.0);
    }

    #[test]
    fn overshoot_speed_is_length_over_forward_time_when_both_are_known() {
        let p = Params::default();
        // 7 s of forward labels before the stop at 8.0 over 14 m: 2 m/s, not the nominal 1.3.
        assert_eq!(effective_speed(&labels(), 8.0, Some(14.0), &p), 2.0);
        // Forward time counts up to the label stop only.
        assert_eq!(effective_speed(&labels(), 4.0, Some(14.0), &p), 3.5);
        // An unknown, zero or negative length, or no forward labels: the nominal speed.
        for l in [None, Some(0.0), Some(-1.0)] {
            assert_eq!(effective_speed(&labels(), 8.0, l, &p), p.speed, "{l:?}");
        }
        let turning = Labels::new(vec![
            seg(Action::LeftRotate, 0.0, 3.0),
            seg(Action::Stop, 3.0, 4.0),
        ]);
        assert_eq!(effective_speed(&turning, 3.0, Some(10.0), &p), p.speed);
    }

    fn entry(time: &str, states: &[SubtaskState]) -> LogEntry {
        LogEntry {
            time: time.into(),
            subtask_list: states
                .iter()
                .enumerate()
                .map(|(i, &s)| StepState::new(i as u64 + 1, s))
                .collect(),
            extra: Default::default(),
        }
    }

    #[test]
    fn isr_reads_the_log_at_the_stop() {
        use SubtaskState::*;
        let log = vec![
            entry("0'0", &[Pending, Pending, Pending]),
            entry("2'0", &[Done, Doing, Pending]),
            entry("4'0", &[Done, Done, Doing]),
            entry("4'0", &[Done, Done, Done]),
        ];
        assert_eq!(done_at(&log, 3.8), 1);
        assert_eq!(done_at(&log, 4.0), 2, "first of equal times wins");
        assert_eq!(done_at(&[], 4.0), 0);
        for p in [Protocol::A2a, Protocol::Strict] {
            assert_eq!(isr(1, 3, false, false, p), (1, 3));
            assert_eq!(isr(1, 3, true, false, p), (2, 3));
            assert_eq!(isr(1, 3, false, true, p), (3, 3));
            assert_eq!(isr(0, 0, false, false, p), (0, 0));
        }
        // An empty STL.json on a no_stop: total − 1 as the reference writes it.
        assert_eq!(isr(0, 0, true, false, Protocol::A2a), (-1, 0));
        assert_eq!(isr(0, 0, true, false, Protocol::Strict), (0, 0));
    }
}
