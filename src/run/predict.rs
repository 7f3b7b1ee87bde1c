//! `predict.json`: one entry per step with the model's action, thought and state sentence.

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use crate::episode::Action;
use crate::episode::timekey::{TimeKey, reference_seconds};

/// The judge value the reference writes before evaluation.
pub const JUDGE_UNSET: &str = "null";

/// One prediction. Fields the reference does not know (e.g. `raw_reply`) stay in `extra`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Prediction {
    /// The time key, kept as written so odd keys survive a rewrite.
    pub time: String,
    /// The action string; null or unknown strings are kept as they are.
    #[serde(default)]
    pub action: Option<String>,
    /// The model's reasoning.
    #[serde(default)]
    pub thought: Option<String>,
    /// The state sentence, e.g. `Subtask NO.1 changes from pending to doing.`
    #[serde(default)]
    pub state: Option<String>,
    /// `"null"` before evaluation, then `"True"` or `"False"`.
    #[serde(default = "unset_judge")]
    pub judge: Value,
    /// Every other field, preserved on rewrite.
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

fn unset_judge() -> Value {
    Value::String(JUDGE_UNSET.into())
}

impl Prediction {
    /// A prediction at `key` with the given action and nothing else.
    pub fn new(key: TimeKey, action: Option<&str>) -> Self {
        Prediction {
            time: key.to_string(),
            action: action.map(str::to_string),
            thought: None,
            state: None,
            judge: unset_judge(),
            extra: Map::new(),
        }
    }

    /// The strict time key, if the time is well-formed.
    pub fn key(&self) -> Option<TimeKey> {
        self.time.parse().ok()
    }

    /// The time in seconds as the reference computes it.
    pub fn seconds(&self) -> Option<f64> {
        reference_seconds(&self.time)
    }

    /// The action when it is one of the five known strings.
    pub fn parsed_action(&self) -> Option<Action> {
        self.action.as_deref().and_then(Action::from_file_str)
    }

    /// True iff the action string is exactly `[STOP]`.
    pub fn is_stop(&self) -> bool {
        self.action.as_deref() == Some(Action::Stop.as_str())
    }
}
