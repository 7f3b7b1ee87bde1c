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
    let valid = |r: &Range<usize>| {
        r.start < r.end
            && r.end <= text.len()
            && text.is_char_boundary(r.start)
            && text.is_char_boundary(r.end)
    };
    // One sweep over the marks' ends, sorted, with the set of marks open at each point: a
    // thought of a megabyte holds tens of thousands of claims, and asking every mark about
    // every character was quadratic (minutes to draw one step).
    let mut starts: Vec<(usize, usize)> = Vec::new();
    let mut ends: Vec<(usize, usize)> = Vec::new();
    for (i, (r, _)) in marks.iter().enumerate().filter(|(_, (r, _))| valid(r)) {
        starts.push((r.start, i));
        ends.push((r.end, i));
    }
    starts.sort_unstable();
    ends.sort_unstable();
    let mut cuts: Vec<usize> = starts
        .iter()
        .chain(&ends)
        .map(|&(p, _)| p)
        .chain([0, text.len()])
        .collect();
    cuts.sort_unstable();
    cuts.dedup();
    let mut open = std::collections::BTreeSet::new();
    let (mut si, mut ei) = (0, 0);
    let mut out = Vec::new();
    let mut line: Vec<Span<'static>> = Vec::new();
    for w in cuts.windows(2) {
        let (a, b) = (w[0], w[1]);
        // Starts first: a mark that both starts and ends before `a` leaves the set.
        while si < starts.len() && starts[si].0 <= a {
            open.insert(starts[si].1);
            si += 1;
        }
        while ei < ends.len() && ends[ei].0 <= a {
            open.remove(&ends[ei].1);
            ei += 1;
        }
        // A later mark wins where two overlap.
        let style = open.last().map_or(base, |&i| marks[i].1);
        let mut parts = text[a..b].split('\n').peekable();
        while let Some(part) = parts.next() {
            let ends_line = parts.peek().is_some();
            push(&mut line, part, ends_line, style);
            if ends_line {
                out.push(Line::from(std::mem::take(&mut line)));
            }
        }
    }
    out.push(Line::from(line));
    out
}

/// Appends `part` in `style` to the line being built, joined to the last span when the
/// style is the same; control characters made visible, a CRLF's `\r` dropped.
fn push(line: &mut Vec<Span<'static>>, part: &str, ends_line: bool, style: Style) {
    let shown = if ends_line {
        crate::shown::line(part)
    } else {
        agrivln_core::text::visible(part)
    };
    if shown.is_empty() {
        return;
    }
    match line.last_mut() {
        Some(last) if last.style == style => last.content.to_mut().push_str(&shown),
        _ => line.push(Span::styled(shown.into_owned(), style)),
    }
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

    #[test]
    fn overlaps_crlf_and_escapes() {
        let text = "a \u{1b}]0;t\u{7} 1 m box\r\nnext";
        let (red, blue) = (
            Style::default().fg(Color::Red),
            Style::default().fg(Color::Blue),
        );
        let v = text.find("1 m").unwrap();
        let b = text.find("box").unwrap();
        // The value mark spans the object too; the later object mark wins on its bytes.
        let l = lines(text, &[(v..b + 3, red), (b..b + 3, blue)], Style::default());
        let s: Vec<Vec<(String, Style)>> = l
            .iter()
            .map(|l| {
                l.spans
                    .iter()
                    .map(|s| (s.content.to_string(), s.style))
                    .collect()
            })
            .collect();
        assert_eq!(
            s,
            vec![
                vec![
                    ("a ␛]0;t␇ ".to_string(), Style::default()),
                    ("1 m ".to_string(), red),
                    ("box".to_string(), blue),
                ],
                vec![("next".to_string(), Style::default())],
            ]
        );
    }

    #[test]
    fn many_marks_on_a_long_text() {
        let text = "the post is 1 m ahead. ".repeat(20_000);
        let red = Style::default().fg(Color::Red);
        let marks: Vec<(Range<usize>, Style)> = text
            .match_indices("1 m")
            .map(|(i, m)| (i..i + m.len(), red))
            .collect();
        let l = lines(&text, &marks, Style::default());
        assert_eq!(l.len(), 1);
        assert_eq!(l[0].spans.len(), 2 * 20_000 + 1);
        assert_eq!(l[0].spans[1].content, "1 m");
    }
}
