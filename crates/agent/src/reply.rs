//! Reading a model's reply (docs/a2a-format.md, "Run folders"): the `<thought>`, `<action>`
//! and `<state>` tags.
//!
//! Same rules as the reference `extract`: first match of each tag, `.` matches newlines,
//! surrounding whitespace trimmed, a missing tag is `None`. The action is kept exactly as
//! written between the tags (brackets included), so `FORWARD` without brackets stays
//! `FORWARD` and the evaluator judges it as the reference would (false).

use std::sync::LazyLock;

use regex::Regex;

/// The three fields parsed out of a reply.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Reply {
    /// Text between `<thought>` and `</thought>`.
    pub thought: Option<String>,
    /// Text between `<action>` and `</action>`, e.g. `[FORWARD]`.
    pub action: Option<String>,
    /// Text between `<state>` and `</state>`, e.g. `Subtask NO.1 changes from pending to doing.`
    pub state: Option<String>,
}

fn tag(name: &str) -> Regex {
    // The reference's pattern: `<tag>\s*(.*?)\s*</tag>` with re.DOTALL.
    Regex::new(&format!(r"(?s)<{name}>\s*(.*?)\s*</{name}>")).expect("static tag pattern")
}

static THOUGHT: LazyLock<Regex> = LazyLock::new(|| tag("thought"));
static ACTION: LazyLock<Regex> = LazyLock::new(|| tag("action"));
static STATE: LazyLock<Regex> = LazyLock::new(|| tag("state"));

fn first(re: &Regex, text: &str) -> Option<String> {
    re.captures(text)
        .and_then(|c| c.get(1))
        .map(|m| m.as_str().trim().to_string())
}

/// Parses a reply; never fails (missing tags are `None`).
pub fn parse(text: &str) -> Reply {
    Reply {
        thought: first(&THOUGHT, text),
        action: first(&ACTION, text),
        state: first(&STATE, text),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_three_tags() {
        let r = parse(
            "<thought> The bench is\nahead. </thought>\n<action> [FORWARD] </action> \
             <state> Subtask NO.1 keeps state of doing. </state>",
        );
        assert_eq!(r.thought.as_deref(), Some("The bench is\nahead."));
        assert_eq!(r.action.as_deref(), Some("[FORWARD]"));
        assert_eq!(
            r.state.as_deref(),
            Some("Subtask NO.1 keeps state of doing.")
        );
    }

    #[test]
    fn first_match_wins_and_missing_tags_are_none() {
        let r = parse("<action>[STOP]</action><action>[FORWARD]</action>");
        assert_eq!(r.action.as_deref(), Some("[STOP]"));
        assert_eq!(r.thought, None);
        assert_eq!(r.state, None);
        assert_eq!(parse("no tags at all"), Reply::default());
        // An unclosed tag is no match, as with the reference's regex.
        assert_eq!(parse("<action>[STOP]").action, None);
    }

    #[test]
    fn keeps_the_action_as_written() {
        assert_eq!(
            parse("<action>FORWARD</action>").action.as_deref(),
            Some("FORWARD")
        );
        assert_eq!(parse("<action>\n\n</action>").action.as_deref(), Some(""));
        assert_eq!(
            parse("<action> [LEFT ROTATE]\n</action>").action.as_deref(),
            Some("[LEFT ROTATE]")
        );
    }
}
