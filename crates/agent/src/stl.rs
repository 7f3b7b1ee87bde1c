//! Subtask lists (docs/a2a-format.md, "Run folders"): an LLM splits the instruction into
//! ordered subtasks; the reply's `<subtask_list>[…]</subtask_list>` is parsed, with up to three
//! tries.

use std::sync::LazyLock;

use regex::Regex;

use super::prompt::Templates;
use super::vlm::{ChatClient, Message, Role};
use agrivln_core::run::Subtask;

/// Tries per episode, as the reference.
pub(crate) const STL_TRIES: usize = 3;

static LIST: LazyLock<Regex> = LazyLock::new(|| {
    Regex::new(r"(?s)<subtask_list>\s*(\[.*?\])\s*</subtask_list>").expect("static pattern")
});

/// Parses a reply into a subtask list, kept as the LLM wrote it (crates/core/src/run/stl.rs
/// says why): a step written `"2"` stays a string, and its subtask never changes state, as
/// in the reference.
pub(crate) fn parse_stl(reply: &str) -> Result<Vec<Subtask>, String> {
    let m = LIST
        .captures(reply)
        .and_then(|c| c.get(1))
        .ok_or("the reply has no <subtask_list>[…]</subtask_list>")?;
    let list: Vec<Subtask> = serde_json::from_str(m.as_str())
        .map_err(|e| format!("the subtask list is not valid JSON ({e})"))?;
    if list.is_empty() {
        return Err("the subtask list is empty".into());
    }
    Ok(list)
}

/// Asks the LLM for a subtask list, retrying when the reply cannot be parsed.
pub async fn generate(
    client: &ChatClient,
    templates: &Templates,
    instruction: &str,
) -> anyhow::Result<Vec<Subtask>> {
    let (system, user) = templates.stl(instruction);
    let messages = [
        Message {
            role: Role::System,
            text: system,
            images: Vec::new(),
        },
        Message {
            role: Role::User,
            text: user,
            images: Vec::new(),
        },
    ];
    let mut last = String::new();
    for _ in 0..STL_TRIES {
        let reply = client.chat(&messages, None).await?;
        match parse_stl(&reply.content) {
            Ok(list) => return Ok(list),
            Err(e) => last = e,
        }
    }
    anyhow::bail!(
        "the LLM at {} gave no usable subtask list in {STL_TRIES} tries: {last}",
        client.endpoint
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_lists_and_keeps_them_as_written() {
        let l = parse_stl("<thought>x</thought><subtask_list>\n[{\"step\": \"1\", \"subtask\": \"Go\", \"start_condition\": \"always\", \"end_condition\": \"at gate\"}, {\"step\": 2, \"subtask\": \"Stop when at gate\", \"start_condition\": \"at gate\", \"end_condition\": \"stopped\"}]\n</subtask_list>").unwrap();
        assert_eq!(l.len(), 2);
        assert_eq!(l[0].step, "1");
        assert!(
            serde_json::to_string(&l[0])
                .unwrap()
                .starts_with(r#"{"step":"1","subtask":"Go""#)
        );
        assert!(
            parse_stl("<subtask_list>[oops]</subtask_list>")
                .unwrap_err()
                .contains("JSON")
        );
        assert!(parse_stl("nothing").is_err());
        assert!(parse_stl("<subtask_list>[]</subtask_list>").is_err());
    }
}
