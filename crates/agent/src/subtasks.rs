//! The subtask state machine (docs/a2a-format.md, "Run folders"), as the reference
//! `decide.py` applies it.
//!
//! A state sentence containing `change` is searched for `NO.k changes from X to Y`; subtask
//! `k` (the first whose `step` equals `k` as a number, as Python's `==` compares an int with
//! the JSON value) moves to `Y` only if its current state is exactly `X`. Any other sentence
//! (`keeps state of X`, no sentence, no match) leaves the list alone. `Y` is stored as
//! written (any word), because the reference does so and later sentences compare against it.

use std::sync::LazyLock;

use regex::Regex;
use serde_json::{Map, Value};

use agrivln_core::episode::TimeKey;
use agrivln_core::run::{LogEntry, StepState, Subtask, SubtaskState};

static CHANGE: LazyLock<Regex> = LazyLock::new(|| {
    Regex::new(r"NO\.(\d+)\s+changes from (\w+)\s+to (\w+)").expect("static state pattern")
});

/// The current state of every subtask, in STL order.
#[derive(Debug, Clone, PartialEq)]
pub struct SubtaskStates {
    /// `(step, state)` pairs; values kept as JSON so odd steps and states survive.
    pub items: Vec<(Value, Value)>,
}

/// A parsed `changes from X to Y` sentence.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Change {
    /// Subtask number `k`.
    pub step: u64,
    /// The state the model says the subtask is in.
    pub from: String,
    /// The new state.
    pub to: String,
}

/// Parses the change in a state sentence, if it announces one.
pub(crate) fn parse_change(state: &str) -> Option<Change> {
    if !state.contains("change") {
        return None;
    }
    let c = CHANGE.captures(state)?;
    Some(Change {
        step: c[1].parse().ok()?,
        from: c[2].to_string(),
        to: c[3].to_string(),
    })
}

/// Python's `a == b` for two JSON values: numbers (and booleans) by value, so `1 == 1.0 ==
/// true`, while the string `"1"` equals only itself. The state update compares a step
/// with the int of `NO.k`, the merged list looks a step up as a dict key.
fn py_key_eq(a: &Value, b: &Value) -> bool {
    let num = |v: &Value| match v {
        Value::Number(n) => n.as_f64(),
        Value::Bool(b) => Some(f64::from(u8::from(*b))),
        _ => None,
    };
    match (num(a), num(b)) {
        (Some(x), Some(y)) => x == y,
        _ => a == b,
    }
}

impl SubtaskStates {
    /// Every subtask of `stl` pending (the initial state).
    pub(crate) fn initial(stl: &[Subtask]) -> Self {
        SubtaskStates {
            items: stl
                .iter()
                .map(|s| (s.step.clone(), Value::from(SubtaskState::Pending.as_str())))
                .collect(),
        }
    }

    /// The states of a log entry.
    pub(crate) fn from_log(entry: &LogEntry) -> Self {
        SubtaskStates {
            items: entry
                .subtask_list
                .iter()
                .map(|s| (s.step.clone(), s.state.clone()))
                .collect(),
        }
    }

    /// Applies a state sentence; returns whether a subtask changed.
    pub fn apply(&mut self, state: Option<&str>) -> bool {
        let Some(change) = state.and_then(parse_change) else {
            return false;
        };
        // Only the first subtask with that number is considered, as in the reference.
        let Some((_, current)) = self
            .items
            .iter_mut()
            .find(|(s, _)| py_key_eq(s, &Value::from(change.step)))
        else {
            return false;
        };
        if current.as_str() == Some(change.from.as_str()) {
            *current = Value::from(change.to);
            true
        } else {
            false
        }
    }

    /// The log entry holding these states from `time` on.
    pub(crate) fn log_entry(&self, time: TimeKey) -> LogEntry {
        LogEntry {
            time: time.to_string(),
            subtask_list: self
                .items
                .iter()
                .map(|(step, state)| {
                    let mut s = StepState::new(0, SubtaskState::Pending);
                    s.step = step.clone();
                    s.state = state.clone();
                    s
                })
                .collect(),
            extra: Map::new(),
        }
    }

    /// Number of subtasks in state `done`.
    pub fn done(&self) -> usize {
        self.items
            .iter()
            .filter(|(_, s)| s.as_str() == Some("done"))
            .count()
    }

    /// The subtask list the model sees: every STL field plus `state` (the reference's
    /// `merge_stl_and_state`; a subtask missing from the states is `unknown`).
    pub fn merged(&self, stl: &[Subtask]) -> Vec<Value> {
        stl.iter()
            .map(|s| {
                let mut v = Value::Object(s.object());
                // A Python dict keyed by step: the last entry of a repeated step wins, and
                // 1 and 1.0 are one key while "1" is another.
                let state = self
                    .items
                    .iter()
                    .rev()
                    .find(|(step, _)| py_key_eq(step, &s.step))
                    .map_or_else(|| Value::from("unknown"), |(_, st)| st.clone());
                if let Value::Object(m) = &mut v {
                    m.insert("state".into(), state);
                }
                v
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn stl(steps: &[Value]) -> Vec<Subtask> {
        steps
            .iter()
            .map(|s| serde_json::from_value(json!({"step": s, "subtask": "x", "start_condition": "always", "end_condition": "y"})).unwrap())
            .collect()
    }

    #[test]
    fn changes_only_from_the_stated_state() {
        let list = stl(&[json!(1), json!(2)]);
        let mut s = SubtaskStates::initial(&list);
        assert!(s.apply(Some("Subtask NO.1 changes from pending to doing.")));
        assert_eq!(s.items[0].1, "doing");
        // Wrong `from`: ignored.
        assert!(!s.apply(Some("Subtask NO.2 changes from doing to done.")));
        assert!(!s.apply(Some("Subtask NO.1 keeps state of doing.")));
        assert!(!s.apply(None));
        assert!(!s.apply(Some("Subtask NO.9 changes from pending to doing.")));
        // Skipping doing is applied as the reference does (the prompt forbids it, the
        // parser does not).
        assert!(s.apply(Some("Subtask NO.2 changes from pending to done")));
        assert_eq!(s.done(), 1);
        // Any word is stored.
        assert!(s.apply(Some("NO.1 changes from doing to Completed")));
        assert_eq!(s.items[0].1, "Completed");
    }

    #[test]
    fn string_steps_never_match_as_in_python() {
        let list = stl(&[json!("1")]);
        let mut s = SubtaskStates::initial(&list);
        assert!(!s.apply(Some("Subtask NO.1 changes from pending to doing.")));
        let list = stl(&[json!(1.0)]);
        let mut s = SubtaskStates::initial(&list);
        assert!(s.apply(Some("Subtask NO.1 changes from pending to doing.")));
    }

    #[test]
    fn needs_the_word_change_and_the_exact_spacing() {
        assert!(parse_change("NO.1 changes  from pending to doing").is_none());
        assert!(parse_change("no.1 changes from pending to doing").is_none());
        assert_eq!(
            parse_change("Subtask NO.03   changes from doing to done; keeps").unwrap(),
            Change {
                step: 3,
                from: "doing".into(),
                to: "done".into()
            }
        );
    }

    /// The merged list looks each step up as a Python dict keyed by step would: `1` and
    /// `1.0` are one key (the later state wins), `"1"` another.
    #[test]
    fn merged_states_follow_python_dict_keys() {
        let list = stl(&[json!(1), json!(1.0), json!("1")]);
        let states = SubtaskStates {
            items: vec![
                (json!(1), json!("done")),
                (json!(1.0), json!("doing")),
                (json!("1"), json!("pending")),
            ],
        };
        let m = states.merged(&list);
        let got: Vec<&Value> = m.iter().map(|s| &s["state"]).collect();
        assert_eq!(got, [&json!("doing"), &json!("doing"), &json!("pending")]);
    }

    #[test]
    fn merged_list_adds_state_after_the_fields() {
        let list = stl(&[json!(1)]);
        let s = SubtaskStates::initial(&list);
        let m = s.merged(&list);
        let keys: Vec<&String> = m[0].as_object().unwrap().keys().collect();
        assert_eq!(
            keys,
            [
                "step",
                "subtask",
                "start_condition",
                "end_condition",
                "state"
            ]
        );
        assert_eq!(s.log_entry(TimeKey::from_step(1)).time, "0'2");
    }
}
