//! `token.json`: prompt and completion token counts per step.

super::record::record! {
    /// One step's token usage. Counts may be null when the server sent none.
    pub struct TokenEntry {
        /// The scene name.
        place: String = "place", default String::new();
        /// The time key.
        time: String = "time", required;
        token_prompt: Option<u64> = "token_prompt", default None;
        token_completion: Option<u64> = "token_completion", default None;
    }
}
