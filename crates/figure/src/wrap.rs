//! Greedy word wrapping with the shipped font's advances, keeping marked byte spans (claims
//! in a thought) through the line breaks.

use super::font::Metrics;
use super::svg::{Rgb, Span};

/// A marked byte range of a text (`start..end`, on char boundaries), drawn in `colour`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Mark {
    /// First byte.
    pub start: usize,
    /// One past the last byte.
    pub end: usize,
    /// The colour of the mark.
    pub colour: Rgb,
}

/// Wraps `text` to lines at most `width` wide at font `size`; each line is a list of spans
/// (marked where `marks` cover it). Whitespace runs collapse to one space; a word longer
/// than a line is cut. At most `max_lines` lines; when more would follow, the last ends
/// with "…".
pub fn wrap(text: &str, marks: &[Mark], width: f32, size: f32, max_lines: usize) -> Vec<Vec<Span>> {
    let m = Metrics::get();
    // Words with their byte offsets.
    let mut words: Vec<(usize, &str)> = Vec::new();
    let mut start = None;
    for (i, c) in text.char_indices() {
        if c.is_whitespace() {
            if let Some(s) = start.take() {
                words.push((s, &text[s..i]));
            }
        } else if start.is_none() {
            start = Some(i);
        }
    }
    if let Some(s) = start {
        words.push((s, &text[s..]));
    }
    // Lines as lists of (offset, word) pieces.
    let mut lines: Vec<Vec<(usize, &str)>> = Vec::new();
    let mut cur: Vec<(usize, &str)> = Vec::new();
    let mut cur_w = 0.0f32;
    let space = m.width(" ", size);
    for (off, w) in words {
        let ww = m.width(w, size);
        let need = if cur.is_empty() {
            ww
        } else {
            cur_w + space + ww
        };
        if need <= width || (cur.is_empty() && ww <= width) {
            cur_w = need;
            cur.push((off, w));
            continue;
        }
        if !cur.is_empty() {
            lines.push(std::mem::take(&mut cur));
        }
        if ww <= width {
            cur_w = ww;
            cur.push((off, w));
            continue;
        }
        // A word wider than a line: cut it where it fills one.
        let mut piece_start = 0;
        let mut piece_w = 0.0;
        for (i, c) in w.char_indices() {
            let cw = m.width(c.encode_utf8(&mut [0; 4]), size);
            if piece_w + cw > width && i > piece_start {
                lines.push(vec![(off + piece_start, &w[piece_start..i])]);
                piece_start = i;
                piece_w = 0.0;
            }
            piece_w += cw;
        }
        cur_w = piece_w;
        cur.push((off + piece_start, &w[piece_start..]));
    }
    if !cur.is_empty() {
        lines.push(cur);
    }
    let cut = lines.len() > max_lines;
    lines.truncate(max_lines);
    let mut out: Vec<Vec<Span>> = lines
        .iter()
        .map(|pieces| {
            let mut spans: Vec<Span> = Vec::new();
            for (k, &(off, w)) in pieces.iter().enumerate() {
                if k > 0 {
                    // The space between two words is marked when both sides are in one mark.
                    let prev_end = pieces[k - 1].0 + pieces[k - 1].1.len();
                    push(&mut spans, " ", mark_at(marks, prev_end, off));
                }
                split_marked(&mut spans, w, off, marks);
            }
            spans
        })
        .collect();
    if cut && let Some(last) = out.last_mut() {
        push(last, "…", None);
    }
    out
}

fn mark_at(marks: &[Mark], a: usize, b: usize) -> Option<Rgb> {
    marks
        .iter()
        .find(|m| m.start <= a && b < m.end.max(m.start))
        .map(|m| m.colour)
}

fn split_marked(spans: &mut Vec<Span>, w: &str, off: usize, marks: &[Mark]) {
    let mut run_start = 0;
    let mut run_mark = None;
    for (i, _) in w.char_indices() {
        let at = off + i;
        let m = marks
            .iter()
            .find(|m| m.start <= at && at < m.end)
            .map(|m| m.colour);
        if i == 0 {
            run_mark = m;
        } else if m != run_mark {
            push(spans, &w[run_start..i], run_mark);
            run_start = i;
            run_mark = m;
        }
    }
    push(spans, &w[run_start..], run_mark);
}

fn push(spans: &mut Vec<Span>, s: &str, mark: Option<Rgb>) {
    if s.is_empty() {
        return;
    }
    if let Some(last) = spans.last_mut()
        && last.mark == mark
    {
        last.text.push_str(s);
        return;
    }
    spans.push(Span {
        text: s.to_string(),
        mark,
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plain(lines: &[Vec<Span>]) -> Vec<String> {
        lines
            .iter()
            .map(|l| l.iter().map(|s| s.text.as_str()).collect())
            .collect()
    }

    #[test]
    fn wraps_within_the_width_and_keeps_marks() {
        let text = "the farmer in the red shirt is straight ahead of me now";
        let m = Metrics::get();
        let width = m.width("the farmer in the", 10.0) + 0.5;
        let red = Rgb(200, 0, 0);
        let start = text.find("red shirt").unwrap();
        let marks = [Mark {
            start,
            end: start + "red shirt".len(),
            colour: red,
        }];
        let lines = wrap(text, &marks, width, 10.0, 10);
        let p = plain(&lines);
        assert_eq!(p[0], "the farmer in the");
        for l in &p {
            assert!(m.width(l, 10.0) <= width, "{l}");
        }
        assert_eq!(p.join(" "), text);
        let marked: String = lines
            .iter()
            .flatten()
            .filter(|s| s.mark == Some(red))
            .map(|s| s.text.clone())
            .collect::<Vec<_>>()
            .join("|");
        assert_eq!(marked.replace('|', " "), "red shirt");
    }

    #[test]
    fn cuts_long_words_and_too_many_lines() {
        let lines = wrap(&"x".repeat(200), &[], 50.0, 10.0, 3);
        assert_eq!(lines.len(), 3);
        assert!(plain(&lines)[2].ends_with('…'));
        assert!(wrap("   ", &[], 50.0, 10.0, 3).is_empty());
    }
}
