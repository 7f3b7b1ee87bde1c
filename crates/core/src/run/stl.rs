//! `STL.json`: the subtask list an LLM wrote for the episode's instruction.
//!
//! A list read from a reply or a file is kept as it was written (key order, keys it lacks
//! stay absent, steps as strings stay strings) and written back that way: the reference
//! saves the LLM's list with `json.dump` and puts each subtask into the prompt as a copy of
//! that object, so reordering keys or adding `""` for a missing one changes the prompt, and
//! turning `"1"` into `1` makes states change where the reference's never do.

use serde::{Deserialize, Deserializer, Serialize, Serializer};
use serde_json::{Map, Value};

/// One subtask.
#[derive(Debug, Clone, PartialEq)]
pub struct Subtask {
    /// The subtask number, from 1 (kept as written).
    pub step: Value,
    /// What to do (`""` when the object has no such key).
    pub subtask: String,
    /// When it starts; `always` for the first.
    pub start_condition: String,
    /// When it is done.
    pub end_condition: String,
    /// Every other field.
    pub extra: Map<String, Value>,
    /// The object as it was read, written back unchanged; `None` for a subtask made here,
    /// written from the fields above.
    pub written: Option<Map<String, Value>>,
}

/// The typed view of a subtask object.
#[derive(Serialize, Deserialize)]
struct Fields {
    step: Value,
    #[serde(default)]
    subtask: String,
    #[serde(default)]
    start_condition: String,
    #[serde(default)]
    end_condition: String,
    #[serde(flatten)]
    extra: Map<String, Value>,
}

impl Subtask {
    /// A subtask made here (not read from a file or a reply).
    pub fn new(step: u64, subtask: &str, start_condition: &str, end_condition: &str) -> Subtask {
        Subtask {
            step: Value::from(step),
            subtask: subtask.into(),
            start_condition: start_condition.into(),
            end_condition: end_condition.into(),
            extra: Map::new(),
            written: None,
        }
    }

    /// The step number if it is a whole number (or a string holding one).
    pub fn step_no(&self) -> Option<u64> {
        step_number(&self.step)
    }

    /// The object as it is written to STL.json and shown to the model.
    pub fn object(&self) -> Map<String, Value> {
        if let Some(w) = &self.written {
            return w.clone();
        }
        let fields = Fields {
            step: self.step.clone(),
            subtask: self.subtask.clone(),
            start_condition: self.start_condition.clone(),
            end_condition: self.end_condition.clone(),
            extra: self.extra.clone(),
        };
        match serde_json::to_value(fields) {
            Ok(Value::Object(m)) => m,
            _ => Map::new(),
        }
    }
}

impl Serialize for Subtask {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.object().serialize(s)
    }
}

impl<'de> Deserialize<'de> for Subtask {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Subtask, D::Error> {
        let written = Map::<String, Value>::deserialize(d)?;
        let f: Fields = serde_json::from_value(Value::Object(written.clone()))
            .map_err(serde::de::Error::custom)?;
        Ok(Subtask {
            step: f.step,
            subtask: f.subtask,
            start_condition: f.start_condition,
            end_condition: f.end_condition,
            extra: f.extra,
            written: Some(written),
        })
    }
}

/// A step number written as `2` or `"2"`.
pub fn step_number(v: &Value) -> Option<u64> {
    match v {
        Value::Number(n) => n.as_u64(),
        Value::String(s) => s.trim().parse().ok(),
        _ => None,
    }
}

/// What the reference does wrong with `list`, in words, if anything: its state update
/// compares a subtask's `step` with an int, so a step that is not a JSON number (`"1"`)
/// never changes state; of two subtasks with one number only the first ever does. agrivln
/// follows the reference; the warning says why such a run's subtasks stand still.
pub fn reference_quirks(list: &[Subtask]) -> Option<String> {
    let not_numbers: Vec<String> = list
        .iter()
        .filter(|s| !s.step.is_number())
        .map(|s| s.step.to_string())
        .collect();
    let mut seen = std::collections::HashSet::new();
    let repeated: Vec<String> = list
        .iter()
        .filter(|s| s.step.is_number() && !seen.insert(s.step.to_string()))
        .map(|s| s.step.to_string())
        .collect();
    let mut parts = Vec::new();
    if !not_numbers.is_empty() {
        parts.push(format!(
            "steps {} are not numbers, so (as in the reference, whose state update compares them with numbers) those subtasks never change state",
            not_numbers.join(", ")
        ));
    }
    if !repeated.is_empty() {
        parts.push(format!(
            "steps {} appear twice, so only the first of each ever changes state",
            repeated.join(", ")
        ));
    }
    (!parts.is_empty()).then(|| parts.join("; "))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_list_is_written_back_as_it_was_read() {
        let text = r#"[{"subtask":"Go","step":"1","end_condition":"at gate"},{"step":2,"x":[1]}]"#;
        let list: Vec<Subtask> = serde_json::from_str(text).unwrap();
        assert_eq!(list[0].step, "1");
        assert_eq!(list[0].start_condition, "");
        assert_eq!(list[1].extra["x"], serde_json::json!([1]));
        assert_eq!(serde_json::to_string(&list).unwrap(), text);
        let made = Subtask::new(1, "Go", "always", "at gate");
        assert_eq!(
            serde_json::to_string(&made).unwrap(),
            r#"{"step":1,"subtask":"Go","start_condition":"always","end_condition":"at gate"}"#
        );
    }

    #[test]
    fn the_reference_quirks_are_named() {
        let list: Vec<Subtask> =
            serde_json::from_str(r#"[{"step":"1"},{"step":2},{"step":2}]"#).unwrap();
        let q = reference_quirks(&list).unwrap();
        assert!(q.contains("steps \"1\" are not numbers"), "{q}");
        assert!(q.contains("steps 2 appear twice"), "{q}");
        let fine: Vec<Subtask> = serde_json::from_str(r#"[{"step":1},{"step":2}]"#).unwrap();
        assert_eq!(reference_quirks(&fine), None);
    }
}
