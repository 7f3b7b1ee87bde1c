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
            Some(Value::Number(n)) => {
                let l = n.as_f64();
                if let Some(what) = l.and_then(length_problem) {
                    problems.push(Problem::error(path, None, what));
                }
                if let Some(what) = l.and_then(length_warning) {
                    problems.push(Problem::warning(path, None, what));
                }
                l
            }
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

    /// Reads `info.json`; an unreadable or malformed file is an error, and so is a length no
    /// path can have (it would become the navigation error). Missing fields are not
    /// (evaluation treats a missing length as unknown); `check` reports them.
    pub fn load(path: &Path) -> Result<(Info, Vec<Problem>), FileError> {
        let v: Value = fsio::read_json(path)?;
        let (info, problems) = Info::from_value(path, v);
        if let Some(what) = info.length.and_then(length_problem) {
            return Err(FileError::new(path, what));
        }
        Ok((info, problems))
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

/// The longest path, in metres, `length` may give: twice what the reference's fallback speed
/// (1.3 m/s) covers in the longest episode accepted (one hour, `MAX_SECONDS` in
/// crates/core/src/episode/timekey.rs). A2A paths are a few metres to a few dozen.
pub const MAX_LENGTH_METRES: f64 = 10_000.0;

/// What is wrong with a `length`, if anything: -1 or 0 (unknown, as the reference writes
/// them) or a positive number of metres up to [`MAX_LENGTH_METRES`].
fn length_problem(l: f64) -> Option<String> {
    // A negative length other than -1 is only a warning (`length_warning`): the reference
    // reads any length ≤ 0 as unknown.
    let shown = super::label::num(l);
    if !l.is_finite() {
        Some(format!(
            "\"length\" is {shown}: expected the path length in metres (-1 when unknown)"
        ))
    } else if l > MAX_LENGTH_METRES {
        Some(format!(
            "\"length\" is {shown} m, over the {MAX_LENGTH_METRES} m agrivln accepts: give the path length in metres (-1 when unknown)"
        ))
    } else {
        None
    }
}

/// A length the reference accepts but that is likely a mistake: negative, other than -1.
fn length_warning(l: f64) -> Option<String> {
    (l < 0.0 && l != -1.0).then(|| {
        format!(
            "\"length\" is {}: a path length cannot be negative, so it is read as unknown (as the reference does); write -1 when it is unknown",
            super::label::num(l)
        )
    })
}

/// A word for the JSON type of a value, for error messages.
pub(crate) fn json_kind(v: &Value) -> &'static str {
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
    fn negative_lengths_are_read_as_unknown_with_a_warning() {
        for l in [-3.5, -0.5] {
            let (i, p) = Info::from_value(Path::new("i"), json!({"instruction": "x", "length": l}));
            assert_eq!(p.len(), 1, "{l}: {p:?}");
            assert_eq!(p[0].severity, crate::problem::Severity::Warning);
            assert!(p[0].what.contains("read as unknown"), "{}", p[0].what);
            assert_eq!(i.known_length(), None);
        }
    }

    #[test]
    fn implausible_lengths_are_errors() {
        let dir = tempfile::tempdir().unwrap();
        for (l, what) in [
            (json!(1e300), "is 1e+300 m, over the 10000 m"),
            (json!(10000.5), "over the 10000 m"),
        ] {
            let (_, p) = Info::from_value(Path::new("i"), json!({"instruction": "x", "length": l}));
            assert_eq!(p.len(), 1, "{l}: {p:?}");
            assert!(p[0].what.contains(what), "{l}: {}", p[0].what);
            let path = dir.path().join("info.json");
            std::fs::write(&path, json!({"instruction": "x", "length": l}).to_string()).unwrap();
            let e = Info::load(&path).unwrap_err();
            assert!(e.what.contains(what), "{}", e.what);
        }
        assert!(length_problem(f64::NAN).is_some());
        assert!(length_problem(f64::INFINITY).is_some());
        for ok in [-1.0, 0.0, 0.5, 7.8, MAX_LENGTH_METRES] {
            assert_eq!(length_problem(ok), None, "{ok}");
        }
    }

    #[test]
    fn unknown_length() {
        let (i, _) = Info::from_value(Path::new("i"), json!({"instruction": "x", "length": -1}));
        assert_eq!(i.known_length(), None);
        assert_eq!(i.length_value(), json!(-1));
    }
}
