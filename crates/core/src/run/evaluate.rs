//! `evaluate.json`: the per-episode verdict, with exactly the reference's keys.

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

/// The verdict of the stop scan.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopType {
    /// A `[STOP]` seen by the scan.
    ValidStop,
    /// Accuracy in the window fell below the threshold.
    Deviation,
    /// Neither before the label stop.
    NoStop,
}

impl StopType {
    /// The file spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            StopType::ValidStop => "valid_stop",
            StopType::Deviation => "deviation",
            StopType::NoStop => "no_stop",
        }
    }
}

/// The contents of evaluate.json. Numbers are JSON values so they are written as the
/// reference writes them (`"NE": 0` for no_stop, a float otherwise; lengths as in info.json).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvaluateFile {
    /// The run (experiment) name.
    pub exp: String,
    /// `{place}_{id}`.
    pub episode_id: String,
    /// 1 or 0.
    #[serde(rename = "SR")]
    pub sr: Value,
    /// Navigation error in metres, rounded to 3 decimals.
    #[serde(rename = "NE")]
    pub ne: Value,
    /// `[done, total]`; `done` is -1 for a `no_stop` with no subtasks, as the reference
    /// writes it.
    #[serde(rename = "ISR")]
    pub isr: [i64; 2],
    /// The stop time the scan settled on.
    pub stop_t: Value,
    /// `valid_stop`, `deviation` or `no_stop`.
    #[serde(rename = "type")]
    pub kind: StopType,
    /// The path length from info.json, as written there.
    pub path_length: Value,
    pub label_stop_time: Value,
    /// Fields added by other tools, preserved on rewrite.
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}
