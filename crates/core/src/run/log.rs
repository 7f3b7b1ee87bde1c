//! `log.json`: the subtask states after each step (time = the next step's key).

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

/// A subtask's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SubtaskState {
    /// Not started.
    Pending,
    /// The one active subtask.
    Doing,
    /// Finished.
    Done,
}

impl SubtaskState {
    /// The lowercase file spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            SubtaskState::Pending => "pending",
            SubtaskState::Doing => "doing",
            SubtaskState::Done => "done",
        }
    }

    /// Parses the file spelling.
    pub fn parse(s: &str) -> Option<SubtaskState> {
        match s {
            "pending" => Some(SubtaskState::Pending),
            "doing" => Some(SubtaskState::Doing),
            "done" => Some(SubtaskState::Done),
            _ => None,
        }
    }
}

super::record::record! {
    /// One subtask's state in a log entry. `step` and `state` stay as JSON values so that
    /// whatever a model wrote (`"2"`, `"unknown"`) loads and is reported, not refused.
    pub struct StepState {
        /// The subtask number.
        step: Value = "step", required;
        /// `pending`, `doing` or `done`.
        state: Value = "state", required;
    }
}

impl StepState {
    /// A state entry for subtask `step`.
    pub fn new(step: u64, state: SubtaskState) -> Self {
        StepState {
            step: Value::from(step),
            state: Value::from(state.as_str()),
            extra: Map::new(),
        }
    }

    /// The state when it is one of the three known words.
    pub fn parsed_state(&self) -> Option<SubtaskState> {
        self.state.as_str().and_then(SubtaskState::parse)
    }

    /// True iff the state is exactly `"done"` (what the reference counts for ISR).
    pub fn is_done(&self) -> bool {
        self.state.as_str() == Some("done")
    }
}

super::record::record! {
    /// One log entry.
    pub struct LogEntry {
        /// The time key this state holds from.
        time: String = "time", required;
        /// The state of every subtask.
        subtask_list: Vec<StepState> = "subtask_list", required;
    }
}

impl LogEntry {
    /// Number of subtasks in state `done`.
    pub fn done_count(&self) -> usize {
        self.subtask_list.iter().filter(|s| s.is_done()).count()
    }
}
