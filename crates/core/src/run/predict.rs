//! `predict.json`: one entry per step with the model's action, thought and state sentence.

use serde_json::{Map, Value};

use crate::episode::Action;
use crate::episode::timekey::{TimeKey, reference_seconds};

/// The judge value the reference writes before evaluation.
pub(crate) const JUDGE_UNSET: &str = "null";

super::record::record! {
    /// One prediction. Fields the reference does not know (e.g. `raw_reply`) stay in `extra`.
    pub struct Prediction {
        /// The time key, kept as written so odd keys survive a rewrite.
        time: String = "time", required;
        /// The action string; null or unknown strings are kept as they are.
        action: Option<String> = "action", default None;
        /// The model's reasoning.
        thought: Option<String> = "thought", default None;
        /// The state sentence, e.g. `Subtask NO.1 changes from pending to doing.`
        state: Option<String> = "state", default None;
        /// `"null"` before evaluation, then `"True"` or `"False"`.
        judge: Value = "judge", default unset_judge();
    }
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

/// The part of a prediction evaluation needs. Reading only this skips the thought text,
/// which is most of a predict.json.
#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
pub struct PredictionCore {
    /// The time key as written.
    pub time: String,
    /// The action string.
    #[serde(default)]
    pub action: Option<String>,
    /// The stored judge.
    #[serde(default)]
    pub judge: Option<Value>,
}

impl PredictionCore {
    /// The time in seconds as the reference computes it.
    pub fn seconds(&self) -> Option<f64> {
        reference_seconds(&self.time)
    }

    /// True iff the action is exactly `[STOP]`.
    pub fn is_stop(&self) -> bool {
        self.action.as_deref() == Some(Action::Stop.as_str())
    }
}

impl From<&Prediction> for PredictionCore {
    fn from(p: &Prediction) -> Self {
        PredictionCore {
            time: p.time.clone(),
            action: p.action.clone(),
            judge: Some(p.judge.clone()),
        }
    }
}
