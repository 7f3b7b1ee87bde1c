//! Text from a model (thoughts, replies, error bodies) or a dataset (instructions, file
//! names, JSON content) made safe for a terminal: control characters would otherwise move
//! the cursor, retitle the window or write the clipboard (OSC 52).

use std::borrow::Cow;

/// Whether `c` must not reach a terminal as it is: C0 controls (tab and newline included),
/// DEL, C1 controls, and the bidirectional overrides and isolates that reorder what follows
/// them on screen.
pub fn hidden(c: char) -> bool {
    c.is_control() || matches!(c, '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}')
}

/// `s` for one line of terminal output (a table cell, a progress or error line): each C0
/// control, tab and newline included, becomes its Unicode Control Picture (`\x1b` → `␛`,
/// `\n` → `␊`, `\t` → `␉`), DEL becomes `␡`, and C1 controls and bidirectional overrides
/// become `\u{9b}`-style escapes. Text without them is borrowed unchanged, so ordinary
/// output stays byte for byte what it was.
///
/// The JSON outputs stay exact (serde escapes the C0 controls, ESC included, though not
/// DEL, C1 or the bidirectional marks), and so do the CSV outputs (see
/// [`crate::csv::field`]). A caller printing several lines uses [`visible_lines`].
pub fn visible(s: &str) -> Cow<'_, str> {
    if !s.chars().any(hidden) {
        return Cow::Borrowed(s);
    }
    let mut out = String::with_capacity(s.len() + 8);
    for c in s.chars() {
        match c {
            '\0'..='\u{1f}' => out.extend(char::from_u32(0x2400 + c as u32)),
            '\u{7f}' => out.push('\u{2421}'),
            c if hidden(c) => out.push_str(&format!("\\u{{{:x}}}", c as u32)),
            c => out.push(c),
        }
    }
    Cow::Owned(out)
}

/// [`visible`] line by line: newlines are kept (a multi-line message stays multi-line),
/// everything else it makes visible is made visible here too.
pub fn visible_lines(s: &str) -> Cow<'_, str> {
    if !s.chars().any(|c| c != '\n' && hidden(c)) {
        return Cow::Borrowed(s);
    }
    Cow::Owned(s.split('\n').map(visible).collect::<Vec<_>>().join("\n"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ordinary_text_is_borrowed() {
        for s in ["", "plain", "0.44 m ≈ (3,4)=1.2 – ✓", "émigré 日本"] {
            assert!(matches!(visible(s), Cow::Borrowed(_)), "{s}");
            assert!(matches!(visible_lines(s), Cow::Borrowed(_)), "{s}");
        }
        assert!(matches!(visible_lines("a\nb"), Cow::Borrowed(_)));
    }

    #[test]
    fn escape_sequences_become_visible() {
        let osc52 = "copy \u{1b}]52;c;ZWNobyBoaQ==\u{7} done";
        let v = visible(osc52);
        assert_eq!(v, "copy ␛]52;c;ZWNobyBoaQ==␇ done");
        assert!(!v.contains('\u{1b}'));
        assert_eq!(visible("\u{1b}]0;title\u{7}"), "␛]0;title␇");
        assert_eq!(visible("a\tb\nc\r\0"), "a␉b␊c␍␀");
        assert_eq!(visible("del\u{7f}"), "del␡");
        assert_eq!(visible("csi\u{9b}2J"), "csi\\u{9b}2J");
        assert_eq!(visible("abc\u{202e}fed"), "abc\\u{202e}fed");
        assert_eq!(visible("\u{2066}x\u{2069}"), "\\u{2066}x\\u{2069}");
    }

    #[test]
    fn lines_keep_their_newlines() {
        assert_eq!(
            visible_lines("one\u{1b}[2J\ntwo\tthree"),
            "one␛[2J\ntwo␉three"
        );
    }
}
