//! `STL.json`: the subtask list an LLM wrote for the episode's instruction.

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

/// One subtask.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Subtask {
    /// The subtask number, from 1 (kept as written).
    pub step: Value,
    /// What to do.
    #[serde(default)]
    pub subtask: String,
    /// When it starts; `always` for the first.
    #[serde(default)]
    pub start_condition: String,
    /// When it is done.
    #[serde(default)]
    pub end_condition: String,
    /// Every other field.
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

impl Subtask {
    /// The step number if it is a whole number (or a string holding one).
    pub fn step_no(&self) -> Option<u64> {
        step_number(&self.step)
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
