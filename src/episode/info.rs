//! `info.json`: the instruction and the path length of an episode.

use std::path::Path;

use serde_json::{Map, Value};

use crate::fsio::{self, FileError};
use crate::problem::Problem;

/// The episode description. Unknown fields are kept in `raw`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Info {
    /// The navigation instruction.
    pub instruction: Option<String>,
    /// Path length in metres; `≤ 0` or absent means unknown.
    pub length: Option<f64>,
    /// An explicit subtask count, from `subtask_count` or a numeric `complexity`.
    pub subtask_count: Option<usize>,
    /// The whole object as read.
    pub raw: Map<String, Value>,
}

impl Info {
    /// Reads from parsed JSON, reporting each missing or mistyped field.
    pub fn from_value(path: &Path, v: Value) -> (Info, Vec<Problem>) {
        let mut problems = Vec::new();
        let raw = match v {
            Value::Object(m) => m,
            other => {
                problems.push(Problem::error(
                    path,
                    None,
                    format!(
                        "expected an object with \"instruction\" and \"length\", found {}",
                        json_kind(&other)
                    ),
                ));
                return (Info::default(), problems);
            }
        };
        let instruction = match raw.get("instruction") {
            Some(Value::String(s)) => {
                if s.trim().is_empty() {
                    problems.push(Problem::error(path, None, "\"instruction\" is empty"));
                }
                Some(s.clone())
            }
            Some(other) => {
                problems.push(Problem::error(
                    path,
                    None,
                    format!(
                        "field `instruction`: expected a string, found {}",
                        json_kind(other)
                    ),
                ));
                None
            }
            None => {
                problems.push(Problem::error(
                    path,
                    None,
                    "missing \"instruction\": add the navigation instruction as a string",
                ));
                None
            }
        };
        let length = match raw.get("length") {
            Some(Value::Number(n)) => n.as_f64(),
            Some(other) => {
                problems.push(Problem::error(
                    path,
                    None,
                    format!(
                        "field `length`: expected a number of metres, found {}",
                        json_kind(other)
                    ),
                ));
                None
            }
            None => {
                problems.push(Problem::error(
                    path,
                    None,
                    "missing \"length\": add the path length in metres (-1 when unknown)",
                ));
                None
            }
        };
        let subtask_count = ["subtask_count", "complexity"]
            .iter()
            .find_map(|k| raw.get(*k).and_then(Value::as_u64))
            .map(|n| n as usize);
        (
            Info {
                instruction,
                length,
                subtask_count,
                raw,
            },
            problems,
        )
    }

    /// Reads `info.json`; an unreadable or malformed file is an error. Missing fields are not
    /// (evaluation treats a missing length as unknown); `check` reports them.
    pub fn load(path: &Path) -> Result<(Info, Vec<Problem>), FileError> {
        let v: Value = fsio::read_json(path)?;
        Ok(Info::from_value(path, v))
    }

    /// The length if it is known (> 0).
    pub fn known_length(&self) -> Option<f64> {
        self.length.filter(|&l| l > 0.0)
    }

    /// `length` exactly as the file holds it (null when absent), for evaluate.json.
    pub fn length_value(&self) -> Value {
        self.raw.get("length").cloned().unwrap_or(Value::Null)
    }
}

/// A word for the JSON type of a value, for error messages.
pub fn json_kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "a list",
        Value::Object(_) => "an object",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn reads_fields_and_keeps_the_rest() {
        let (i, p) = Info::from_value(
            Path::new("i.json"),
            json!({"instruction": "go", "length": 7.5, "weather": "sun"}),
        );
        assert!(p.is_empty());
        assert_eq!(i.length, Some(7.5));
        assert_eq!(i.raw["weather"], "sun");
        assert_eq!(i.subtask_count, None);
    }

    #[test]
    fn reports_missing_and_mistyped_fields() {
        let (_, p) = Info::from_value(Path::new("i.json"), json!({"length": "far"}));
        assert_eq!(p.len(), 2);
        assert!(p[0].what.contains("missing \"instruction\""));
        assert!(p[1].what.contains("field `length`"));
        let (_, p) = Info::from_value(Path::new("i.json"), json!([1]));
        assert!(p[0].what.contains("found a list"));
    }

    #[test]
    fn unknown_length() {
        let (i, _) = Info::from_value(Path::new("i"), json!({"instruction": "x", "length": -1}));
        assert_eq!(i.known_length(), None);
        assert_eq!(i.length_value(), json!(-1));
    }
}
