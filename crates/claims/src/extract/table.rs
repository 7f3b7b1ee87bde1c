//! Markdown tables: models that tabulate their reading put the object in one column and its
//! depth, often without a unit, under a header such as `Depth (m)`. Every number under such
//! a header is a claim about its row, whose other cells name the object and the place.

use std::ops::Range;
use std::sync::LazyLock;

use regex::Regex;

use super::values::{Basis, Mention, NUM, Taken};
use super::{Claimed, Unit};

/// A claim read from a table cell, with its row as the clause.
pub(crate) struct TableMention {
    pub mention: Mention,
    /// The row's text, less the other depth cells (their numbers are other claims).
    pub row: Range<usize>,
    /// The row's cells that are not depth columns: where the object and the place are read.
    pub context: Vec<Range<usize>>,
}

static HEADER: LazyLock<Regex> = LazyLock::new(|| {
    Regex::new(r"(?i)depth|distance|\(m\)|\bmet(?:er|re)s?\b|\bm\b|\bvalue").expect("static regex")
});
static METRES: LazyLock<Regex> =
    LazyLock::new(|| Regex::new(r"(?i)\(m\)|\bmet(?:er|re)s?\b|\bm\b").expect("static regex"));
static NUMBER: LazyLock<Regex> = LazyLock::new(|| Regex::new(NUM).expect("static regex"));

/// The cells of a table line (`| a | b |`), as spans inside `text`.
fn cells(text: &str, line: Range<usize>) -> Vec<Range<usize>> {
    let l = &text[line.clone()];
    let mut out = Vec::new();
    let mut start = None;
    for (i, ch) in l.char_indices() {
        if ch == '|' {
            if let Some(s) = start {
                out.push(line.start + s..line.start + i);
            }
            start = Some(i + 1);
        }
    }
    if let Some(s) = start
        && !l[s..].trim().is_empty()
    {
        out.push(line.start + s..line.end);
    }
    out
}

fn is_rule(text: &str, cell: &Range<usize>) -> bool {
    let c = text[cell.clone()].trim();
    !c.is_empty() && c.chars().all(|ch| matches!(ch, '-' | ':' | ' '))
}

/// The lines of `text` with their spans.
fn lines(text: &str) -> impl Iterator<Item = Range<usize>> + '_ {
    let mut at = 0;
    text.split_inclusive('\n').map(move |l| {
        let r = at..at + l.trim_end_matches(['\n', '\r']).len();
        at += l.len();
        r
    })
}

/// Claims of every table in `text` whose header names a depth column.
pub(crate) fn mentions(text: &str, taken: &mut Taken) -> Vec<TableMention> {
    let mut out = Vec::new();
    if !text.contains('|') {
        return out;
    }
    let mut header: Option<Vec<(bool, bool)>> = None;
    let mut last_cells: Option<Vec<Range<usize>>> = None;
    for line in lines(text) {
        let trimmed = text[line.clone()].trim_start();
        if !trimmed.starts_with('|') {
            header = None;
            last_cells = None;
            continue;
        }
        let row = cells(text, line.clone());
        if row.iter().any(|c| is_rule(text, c)) {
            // The line above was the header.
            header = last_cells.take().map(|h| {
                h.iter()
                    .map(|c| {
                        let t = &text[c.clone()];
                        (HEADER.is_match(t), METRES.is_match(t))
                    })
                    .collect()
            });
            continue;
        }
        last_cells = Some(row.clone());
        let Some(h) = &header else { continue };
        let context: Vec<Range<usize>> = row
            .iter()
            .enumerate()
            .filter(|(i, _)| !h.get(*i).is_some_and(|(d, _)| *d))
            .map(|(_, c)| c.clone())
            .collect();
        for (i, cell) in row.iter().enumerate() {
            let Some(&(true, metres)) = h.get(i) else {
                continue;
            };
            for n in NUMBER.find_iter(&text[cell.clone()]) {
                let span = cell.start + n.start()..cell.start + n.end();
                if !taken.free(&span) {
                    continue;
                }
                let Ok(v) = n.as_str().parse::<f64>() else {
                    continue;
                };
                taken.take(&span);
                let written = text[span.end..cell.end].trim_start();
                let unit = match super::values::unit_of(written) {
                    u @ (Unit::Centimetres | Unit::Millimetres) => u,
                    _ if metres || written.starts_with(['m', 'M']) => Unit::Metres,
                    _ => Unit::Matrix,
                };
                let decimals = n.as_str().split_once('.').map_or(0, |(_, f)| f.len()) as u8
                    + unit.extra_decimals();
                out.push(TableMention {
                    mention: Mention {
                        span,
                        value: Claimed::point(v * unit.scale(), decimals),
                        unit,
                        basis: Basis::TableColumn,
                    },
                    row: line.clone(),
                    context: context.clone(),
                });
            }
        }
    }
    out
}
