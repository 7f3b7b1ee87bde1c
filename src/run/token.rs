//! `token.json`: prompt and completion token counts per step.

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

/// One step's token usage. Counts may be null when the server sent none.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TokenEntry {
    /// The scene name.
    #[serde(default)]
    pub place: String,
    /// The time key.
    pub time: String,
    /// Prompt tokens.
    #[serde(default)]
    pub token_prompt: Option<u64>,
    /// Completion tokens.
    #[serde(default)]
    pub token_completion: Option<u64>,
    /// Every other field.
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}
