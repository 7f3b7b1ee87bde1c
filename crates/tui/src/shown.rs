//! Text that came from a model or a dataset, as the panels draw it. The drawing library
//! drops control characters silently, so a thought carrying an escape sequence would read
//! as if it had none; here they become visible as in every other output
//! (`agrivln_core::text::visible`, docs/limits.md). A line's closing `\r` (a reply
//! written with CRLF) is a line end, not text.

use std::borrow::Cow;

use ratatui::style::Style;
use ratatui::text::{Line, Span};

/// One line of untrusted text as it is drawn.
pub(crate) fn line(s: &str) -> Cow<'_, str> {
    agrivln_core::text::visible(s.strip_suffix('\r').unwrap_or(s))
}

/// Untrusted text split at its line breaks, each line drawn in `style`.
pub(crate) fn lines(s: &str, style: Style) -> impl Iterator<Item = Line<'static>> + '_ {
    s.split('\n')
        .map(move |l| Line::from(Span::styled(line(l).into_owned(), style)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_are_shown_and_crlf_is_a_line_end() {
        assert_eq!(line("a\u{1b}]52;c;eA==\u{7}b"), "a␛]52;c;eA==␇b");
        assert_eq!(line("ahead 0.4 m\r"), "ahead 0.4 m");
        assert_eq!(line("mid\rline"), "mid␍line");
        let l: Vec<String> = lines("one\r\ntwo\t2", Style::default())
            .map(|l| l.to_string())
            .collect();
        assert_eq!(l, ["one", "two␉2"]);
    }
}
