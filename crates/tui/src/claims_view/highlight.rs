//! A thought with its depth claims marked: each claim's value (and the object it names) in
//! its verdict's colour, from the byte spans the claims module gives, so the marks sit
//! exactly on the words the finder read.

use std::ops::Range;

use ratatui::style::{Modifier, Style};
use ratatui::text::{Line, Span};

use crate::theme::Theme;
use agrivln_claims::finder::StepFindings;

/// Byte ranges of `text` to style, from the step's findings: values bold and underlined,
/// named objects underlined, both in the verdict's colour.
pub fn marks(t: &Theme, step: &StepFindings) -> Vec<(Range<usize>, Style)> {
    let mut out = Vec::new();
    for f in &step.findings {
        let c = super::verdict_colour(t, f.verdict);
        out.push((
            f.claim.span.clone(),
            t.base()
                .fg(c)
                .add_modifier(Modifier::BOLD | Modifier::UNDERLINED),
        ));
        if let Some(o) = &f.claim.object {
            out.push((
                o.span.clone(),
                t.base().fg(c).add_modifier(Modifier::UNDERLINED),
            ));
        }
    }
    out
}

/// `text` as lines, with the byte ranges of `marks` styled (a later mark wins where two
/// overlap) and the rest in `base`. Ranges out of bounds or off character boundaries are
/// dropped, not panicked on.
pub fn lines(text: &str, marks: &[(Range<usize>, Style)], base: Style) -> Vec<Line<'static>> {
    let marks: Vec<&(Range<usize>, Style)> = marks
        .iter()
        .filter(|(r, _)| {
            r.start < r.end
                && r.end <= text.len()
                && text.is_char_boundary(r.start)
                && text.is_char_boundary(r.end)
        })
        .collect();
    let style_at = |i: usize| {
        marks
            .iter()
            .rev()
            .find(|(r, _)| r.contains(&i))
            .map_or(base, |(_, s)| *s)
    };
    let mut out = Vec::new();
    let mut start = 0;
    for line in text.split('\n') {
        let end = start + line.len();
        let mut spans: Vec<Span<'static>> = Vec::new();
        let mut seg = start;
        let mut cur = style_at(start);
        for (i, _) in line.char_indices().map(|(i, c)| (i + start, c)) {
            let s = style_at(i);
            if s != cur {
                spans.push(Span::styled(text[seg..i].to_string(), cur));
                seg = i;
                cur = s;
            }
        }
        if seg < end {
            spans.push(Span::styled(text[seg..end].to_string(), cur));
        }
        out.push(Line::from(spans));
        start = end + 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use ratatui::style::Color;

    #[test]
    fn marked_bytes_take_their_style_and_lines_keep_their_offsets() {
        let text = "first line\nthe post is 1.2 m away";
        let red = Style::default().fg(Color::Red);
        let start = text.find("1.2 m").unwrap();
        let l = lines(text, &[(start..start + 5, red)], Style::default());
        assert_eq!(l.len(), 2);
        assert_eq!(l[0].spans.len(), 1);
        let s: Vec<(&str, Style)> = l[1]
            .spans
            .iter()
            .map(|s| (s.content.as_ref(), s.style))
            .collect();
        assert_eq!(
            s,
            vec![
                ("the post is ", Style::default()),
                ("1.2 m", red),
                (" away", Style::default())
            ]
        );
    }

    #[test]
    fn bad_spans_are_dropped() {
        let text = "é 1 m";
        let red = Style::default().fg(Color::Red);
        let l = lines(text, &[(1..2, red), (3..99, red)], Style::default());
        assert_eq!(l[0].spans.len(), 1);
        assert_eq!(l[0].spans[0].content, "é 1 m");
    }
}
