//! Step 1 of docs/a2a-format.md, "Evaluation protocol": is a predicted action right at its
//! time?

use super::params::Protocol;
use agrivln_core::episode::{Action, Labels};
use agrivln_core::run::PredictionCore;

/// Judges one prediction against the labels, as the reference does: the first segment with
/// `start ≤ t < end`; none → false; a `[WAIT]` segment accepts the previous or the next
/// segment's action; otherwise the strings must be equal. Unknown actions and unparseable
/// times are false.
///
/// A null action (a failed step, a reply without an action) is false too, with one
/// exception under [`Protocol::A2a`]: in a `[WAIT]` segment with no segment before it (or
/// none after it) the reference compares the prediction's `None` with the missing
/// neighbour's `None` (`mde_agrivln/evaluate.py`, `judge_predictions`), and that is true.
/// [`Protocol::Strict`] judges a null action false everywhere.
pub fn judge(labels: &Labels, time: Option<f64>, action: Option<&str>, protocol: Protocol) -> bool {
    let Some(t) = time else {
        return false;
    };
    let Some(i) = labels.segment_index_at(t) else {
        return false;
    };
    if action.is_none() && protocol == Protocol::Strict {
        return false;
    }
    let segs = &labels.segments;
    if segs[i].action == Action::Wait {
        let prev = i.checked_sub(1).map(|j| segs[j].action.as_str());
        let next = segs.get(i + 1).map(|s| s.action.as_str());
        prev == action || next == action
    } else {
        Some(segs[i].action.as_str()) == action
    }
}

/// Judges every prediction in order.
pub(crate) fn judge_all(
    labels: &Labels,
    preds: &[PredictionCore],
    protocol: Protocol,
) -> Vec<bool> {
    preds
        .iter()
        .map(|p| judge(labels, p.seconds(), p.action.as_deref(), protocol))
        .collect()
}

/// The judge value the reference writes: `"True"` or `"False"`.
pub(crate) fn judge_str(ok: bool) -> &'static str {
    if ok { "True" } else { "False" }
}

#[cfg(test)]
mod tests {
    use super::*;
    use agrivln_core::episode::Segment;

    fn judge(labels: &Labels, time: Option<f64>, action: Option<&str>) -> bool {
        let a2a = super::judge(labels, time, action, Protocol::A2a);
        let strict = super::judge(labels, time, action, Protocol::Strict);
        // Outside a null action the protocols judge alike.
        if action.is_some() {
            assert_eq!(a2a, strict, "{time:?} {action:?}");
        }
        a2a
    }

    fn labels() -> Labels {
        Labels::new(vec![
            Segment {
                action: Action::Forward,
                start: 0.0,
                end: 2.0,
            },
            Segment {
                action: Action::Wait,
                start: 2.0,
                end: 3.0,
            },
            Segment {
                action: Action::LeftRotate,
                start: 3.0,
                end: 4.0,
            },
            Segment {
                action: Action::Stop,
                start: 4.0,
                end: 5.0,
            },
        ])
    }

    #[test]
    fn equal_strings_are_right() {
        let l = labels();
        assert!(judge(&l, Some(0.0), Some("[FORWARD]")));
        assert!(judge(&l, Some(1.8), Some("[FORWARD]")));
        assert!(!judge(&l, Some(1.8), Some("[LEFT ROTATE]")));
        assert!(judge(&l, Some(4.4), Some("[STOP]")));
    }

    #[test]
    fn segment_ends_are_exclusive() {
        let l = labels();
        // 2.0 belongs to the WAIT, 4.0 to the STOP.
        assert!(judge(&l, Some(4.0), Some("[STOP]")));
        assert!(!judge(&l, Some(4.0), Some("[LEFT ROTATE]")));
        // Past the last segment nothing matches.
        assert!(!judge(&l, Some(5.0), Some("[STOP]")));
    }

    #[test]
    fn wait_accepts_either_neighbour() {
        let l = labels();
        assert!(judge(&l, Some(2.4), Some("[FORWARD]")));
        assert!(judge(&l, Some(2.4), Some("[LEFT ROTATE]")));
        assert!(!judge(&l, Some(2.4), Some("[RIGHT ROTATE]")));
        assert!(!judge(&l, Some(2.4), Some("[WAIT]")));
        assert!(!judge(&l, Some(2.4), Some("[STOP]")));
    }

    #[test]
    fn wait_at_the_edges_has_one_neighbour() {
        let l = Labels::new(vec![
            Segment {
                action: Action::Wait,
                start: 0.0,
                end: 1.0,
            },
            Segment {
                action: Action::Forward,
                start: 1.0,
                end: 2.0,
            },
            Segment {
                action: Action::Wait,
                start: 2.0,
                end: 3.0,
            },
        ]);
        assert!(judge(&l, Some(0.2), Some("[FORWARD]")));
        assert!(!judge(&l, Some(0.2), Some("[STOP]")));
        assert!(judge(&l, Some(2.2), Some("[FORWARD]")));
    }

    #[test]
    fn a_null_action_in_a_wait_without_a_neighbour_is_right_as_the_reference_compares_it() {
        // The reference's neighbour of an edge segment is None, and None == None.
        let l = Labels::new(vec![
            Segment {
                action: Action::Wait,
                start: 0.0,
                end: 1.0,
            },
            Segment {
                action: Action::Forward,
                start: 1.0,
                end: 2.0,
            },
            Segment {
                action: Action::Wait,
                start: 2.0,
                end: 3.0,
            },
            Segment {
                action: Action::Forward,
                start: 3.0,
                end: 4.0,
            },
            Segment {
                action: Action::Stop,
                start: 4.0,
                end: 5.0,
            },
            Segment {
                action: Action::Wait,
                start: 5.0,
                end: 6.0,
            },
        ]);
        assert!(super::judge(&l, Some(0.2), None, Protocol::A2a));
        assert!(super::judge(&l, Some(5.4), None, Protocol::A2a));
        // A wait between two segments has both neighbours: null matches neither.
        assert!(!super::judge(&l, Some(2.4), None, Protocol::A2a));
        // Outside a wait, and past every segment, null stays wrong.
        assert!(!super::judge(&l, Some(1.2), None, Protocol::A2a));
        assert!(!super::judge(&l, Some(6.0), None, Protocol::A2a));
        for t in [0.2, 5.4, 2.4, 1.2] {
            assert!(!super::judge(&l, Some(t), None, Protocol::Strict), "{t}");
        }
    }

    #[test]
    fn null_and_unknown_actions_are_wrong() {
        let l = labels();
        assert!(!judge(&l, Some(0.0), None));
        assert!(!judge(&l, Some(0.0), Some("FORWARD")));
        assert!(!judge(&l, Some(0.0), Some("")));
        assert!(!judge(&l, None, Some("[FORWARD]")));
    }

    #[test]
    fn judges_are_written_as_python_prints_a_bool() {
        // The reference stores `str(pred == label)` in predict.json; a reader of either
        // evaluator's files compares these strings.
        assert_eq!([judge_str(true), judge_str(false)], ["True", "False"]);
    }
}
