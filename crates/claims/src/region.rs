//! Regions of the view: the words a thought uses for them, and the regions of matrix cells.
//!
//! The matrix is partitioned 3×3 (top/middle/bottom × left/centre/right; see
//! [`Band::of`]), and "ahead" is the centre column band, any row. A named region constrains a band on one or both axes, or exact rows and columns
//! ("row 3", "columns 7 to 10", counted from 1 as people count; a thought that says "row 0"
//! counts from 0).

use std::ops::Range;
use std::sync::LazyLock;

use regex::{Regex, RegexSet};

/// One third of an axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Band {
    /// Top rows or left columns.
    Low,
    /// The middle third.
    Mid,
    /// Bottom rows or right columns.
    High,
}

impl Band {
    /// The band of index `i` among `n`: the first `⌊n/3⌋` are low, the last from
    /// `⌈2n/3⌉` high, the rest the middle, so the partition is symmetric about the centre
    /// (16 columns: 5, 6, 5) and agrees with the depth-rule baseline's thirds.
    pub fn of(i: usize, n: usize) -> Band {
        if i < n / 3 {
            Band::Low
        } else if i < (2 * n).div_ceil(3) {
            Band::Mid
        } else {
            Band::High
        }
    }
}

/// A cell of the 3×3 partition.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Region {
    /// Top, middle or bottom.
    pub vertical: Band,
    /// Left, centre or right.
    pub horizontal: Band,
}

impl Region {
    /// The region of cell (`row`, `col`) in a `rows × cols` matrix.
    pub fn of_cell(row: usize, col: usize, rows: usize, cols: usize) -> Region {
        Region {
            vertical: Band::of(row, rows),
            horizontal: Band::of(col, cols),
        }
    }

    /// `top-left`, `middle-centre`, `bottom-right`.
    pub fn name(&self) -> &'static str {
        use Band::*;
        match (self.vertical, self.horizontal) {
            (Low, Low) => "top-left",
            (Low, Mid) => "top-centre",
            (Low, High) => "top-right",
            (Mid, Low) => "middle-left",
            (Mid, Mid) => "middle-centre",
            (Mid, High) => "middle-right",
            (High, Low) => "bottom-left",
            (High, Mid) => "bottom-centre",
            (High, High) => "bottom-right",
        }
    }

    /// True in the centre column band: straight ahead of the robot.
    pub fn ahead(&self) -> bool {
        self.horizontal == Band::Mid
    }
}

/// The distinct regions of `cells` (row, column) in a `rows × cols` matrix, sorted.
pub(crate) fn regions_of(cells: &[(usize, usize)], rows: usize, cols: usize) -> Vec<Region> {
    let mut out: Vec<Region> = cells
        .iter()
        .map(|&(r, c)| Region::of_cell(r, c, rows, cols))
        .collect();
    out.sort();
    out.dedup();
    out
}

/// `top-left, ahead` style names of a set of regions: the 3×3 names, then `ahead` when
/// any lies in the centre columns.
pub(crate) fn describe_regions(regions: &[Region]) -> String {
    let mut names: Vec<&str> = regions.iter().map(Region::name).collect();
    if regions.iter().any(Region::ahead) {
        names.push("ahead");
    }
    names.join(", ")
}

/// How the numbers of a written cell or row count.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Base {
    /// From 0, as the thought says by writing a 0.
    Zero,
    /// From 1, as the thought says by writing the last row or column's number.
    One,
    /// Either: the matrix's values decide.
    Either,
}

impl Base {
    /// The 0-based indices the written number `w` may stand for.
    fn indices(self, w: usize) -> impl Iterator<Item = usize> {
        let zero = matches!(self, Base::Zero | Base::Either).then_some(w);
        let one = matches!(self, Base::One | Base::Either)
            .then(|| w.checked_sub(1))
            .flatten();
        zero.into_iter().chain(one.filter(|&o| Some(o) != zero))
    }
}

/// A cell written as a pair: `(3, 8)`, `[3][8]`, `[3, 8]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CellRef {
    /// The numbers in the order written.
    pub first: usize,
    pub second: usize,
    /// `[r][c]` is row first; a bare pair may be either (the matrix's shape and values
    /// decide).
    pub row_first: Option<bool>,
}

/// What a thought calls a part of the view.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedRegion {
    /// The words, as written and joined (`upper left`, `row 3`).
    pub text: String,
    /// Byte spans of those words in the thought.
    pub spans: Vec<Range<usize>>,
    /// A vertical band (top/upper/far …, bottom/lower/near …).
    pub vertical: Option<Band>,
    /// A horizontal band (left, right, centre/middle/ahead/in front).
    pub horizontal: Option<Band>,
    /// Rows as written (`row 3`, `rows 2 to 4`), inclusive.
    pub rows: Option<(usize, usize)>,
    /// Columns as written, inclusive.
    pub cols: Option<(usize, usize)>,
    /// A cell written as a pair.
    pub cell: Option<CellRef>,
    /// How the written rows, columns and cells count.
    pub base: Base,
}

impl NamedRegion {
    /// True when cell (`row`, `col`) of a `rows × cols` matrix lies in the region, under
    /// one of the ways its numbers may count.
    pub fn contains(&self, row: usize, col: usize, rows: usize, cols: usize) -> bool {
        let r = Region::of_cell(row, col, rows, cols);
        let bands = self.vertical.is_none_or(|v| v == r.vertical)
            && self.horizontal.is_none_or(|h| h == r.horizontal);
        bands
            && self
                .bases()
                .any(|b| self.contains_in(b, row, col, rows, cols))
    }

    fn bases(&self) -> impl Iterator<Item = Base> {
        match self.base {
            Base::Either => [Some(Base::Zero), Some(Base::One)],
            b => [Some(b), None],
        }
        .into_iter()
        .flatten()
    }

    /// [`Self::contains`] with the numbers counted one way.
    fn contains_in(&self, base: Base, row: usize, col: usize, rows: usize, cols: usize) -> bool {
        let within = |(a, b): (usize, usize), i: usize, n: usize| {
            let lo = base.indices(a.min(b)).next();
            let hi = base.indices(a.max(b)).next();
            matches!((lo, hi), (Some(lo), Some(hi)) if lo <= i && i <= hi && i < n)
        };
        if self.rows.is_some_and(|r| !within(r, row, rows))
            || self.cols.is_some_and(|c| !within(c, col, cols))
        {
            return false;
        }
        let Some(c) = self.cell else { return true };
        let orders: &[bool] = match c.row_first {
            Some(true) => &[true],
            Some(false) => &[false],
            None => &[true, false],
        };
        orders.iter().any(|&row_first| {
            let (wr, wc) = if row_first {
                (c.first, c.second)
            } else {
                (c.second, c.first)
            };
            base.indices(wr).any(|r| r == row) && base.indices(wc).any(|k| k == col)
        })
    }

    /// A short name of the constraint (`top-left`, `ahead`, `row 3`, `cell (3, 8)`), with
    /// the numbers as written.
    pub fn describe(&self) -> String {
        let v = self.vertical.map(|b| match b {
            Band::Low => "top",
            Band::Mid => "middle",
            Band::High => "bottom",
        });
        let h = self.horizontal.map(|b| match b {
            Band::Low => "left",
            Band::Mid => "ahead",
            Band::High => "right",
        });
        let mut parts: Vec<String> = match (v, h) {
            (Some(v), Some("ahead")) => vec![format!("{v}-centre")],
            (Some(v), Some(h)) => vec![format!("{v}-{h}")],
            (Some(v), None) => vec![v.to_string()],
            (None, Some(h)) => vec![h.to_string()],
            (None, None) => vec![],
        };
        let range = |what: &str, (a, b): (usize, usize)| {
            if a == b {
                format!("{what} {a}")
            } else {
                format!("{what}s {}–{}", a.min(b), a.max(b))
            }
        };
        if let Some(r) = self.rows {
            parts.push(range("row", r));
        }
        if let Some(c) = self.cols {
            parts.push(range("column", c));
        }
        if let Some(c) = self.cell {
            parts.push(match c.row_first {
                Some(true) => format!("cell [{}][{}]", c.first, c.second),
                _ => format!("cell ({}, {})", c.first, c.second),
            });
        }
        parts.join(", ")
    }
}

/// A region word, which axis it speaks of and which band.
struct Word {
    re: Regex,
    vertical: Option<Band>,
    horizontal: Option<Band>,
}

static WORDS: LazyLock<Vec<Word>> = LazyLock::new(|| {
    use Band::*;
    let w = |re: &str, vertical, horizontal| Word {
        re: Regex::new(&format!("(?i){re}")).expect("static regex"),
        vertical,
        horizontal,
    };
    vec![
        // "right ahead" is ahead, not right: these come before the single words.
        w(
            r"\b(?:right|straight|directly|just|dead)\s+(?:ahead|in front)\b",
            None,
            Some(Mid),
        ),
        // Corners and combined words next: each also names both axes.
        w(r"\b(?:top|upper)[- ]?left\b", Some(Low), Some(Low)),
        w(r"\b(?:top|upper)[- ]?right\b", Some(Low), Some(High)),
        w(r"\b(?:bottom|lower)[- ]?left\b", Some(High), Some(Low)),
        w(r"\b(?:bottom|lower)[- ]?right\b", Some(High), Some(High)),
        w(r"\bfar[- ]left\b", None, Some(Low)),
        w(r"\bfar[- ]right\b", None, Some(High)),
        w(r"\b(?:left|left-hand)\b", None, Some(Low)),
        w(r"\b(?:right|right-hand)\b", None, Some(High)),
        w(
            r"\b(?:centre|center|central|middle|ahead|in front|front)\b",
            None,
            Some(Mid),
        ),
        w(
            r"\b(?:top|upper|above|background|in the distance|far (?:end|field|side|distance|background))\b",
            Some(Low),
            None,
        ),
        w(
            r"\b(?:bottom|lower|below|foreground|near (?:end|field|edge))\b",
            Some(High),
            None,
        ),
    ]
});

/// Which of [`WORDS`], [`ROWCOL`], [`PAIR`] and [`ORDINAL`] a clause holds at all, in one
/// pass over it: most clauses hold one or two of them, and each pattern run over every
/// clause was a third of the extractor's time.
static ANY: LazyLock<RegexSet> = LazyLock::new(|| {
    let mut patterns: Vec<&str> = WORDS.iter().map(|w| w.re.as_str()).collect();
    patterns.extend([ROWCOL.as_str(), PAIR.as_str(), ORDINAL.as_str()]);
    RegexSet::new(patterns).expect("static regex set")
});

static ROWCOL: LazyLock<Regex> = LazyLock::new(|| {
    Regex::new(
        r"(?i)\b(rows?|columns?|cols?)\s*#?\s*(\d{1,3})(?:\s*(?:-|–|to|and|through)\s*(\d{1,3}))?\b",
    )
    .expect("static regex")
});
static ORDINAL: LazyLock<Regex> = LazyLock::new(|| {
    Regex::new(r"(?i)\b(first|top|last|bottom)\s+(rows?|columns?)\b").expect("static regex")
});
static PAIR: LazyLock<Regex> = LazyLock::new(|| {
    Regex::new(
        r"\[\s*(\d{1,3})\s*\]\s*\[\s*(\d{1,3})\s*\]|[(\[]\s*(\d{1,3})\s*,\s*(\d{1,3})\s*[)\]]",
    )
    .expect("static regex")
});

/// Words that make a direction an action, not a place: "turn left", "rotate right".
fn is_action_word(text: &str, start: usize) -> bool {
    static ACTION: LazyLock<Regex> = LazyLock::new(|| {
        Regex::new(r"(?i)\b(?:turn|turning|rotate|rotating|move|moving|go|going|head|heading|veer|steer|step|walk|forward to the)\s+(?:to\s+the\s+)?$")
            .expect("static regex")
    });
    let mut from = start.saturating_sub(24);
    while !text.is_char_boundary(from) {
        from -= 1;
    }
    ACTION.is_match(&text[from..start])
}

/// The region the stretches `spans` of `text` name for the value at `value`: on each axis
/// the word nearest the value; rows, columns and a cell where they are written.
pub(crate) fn find_region(
    text: &str,
    spans: &[Range<usize>],
    value: Range<usize>,
) -> Option<NamedRegion> {
    let mut vertical: Option<(usize, Band, Range<usize>)> = None;
    let mut horizontal: Option<(usize, Band, Range<usize>)> = None;
    let mut blocked: Vec<Range<usize>> = Vec::new();
    let gap = |r: &Range<usize>| {
        if r.end <= value.start {
            value.start - r.end
        } else {
            r.start.saturating_sub(value.end)
        }
    };
    let mut rows = None;
    let mut cols = None;
    let mut cell: Option<(usize, CellRef, Range<usize>)> = None;
    let mut numbers: Vec<usize> = Vec::new();
    let mut found: Vec<Range<usize>> = Vec::new();
    let n = WORDS.len();
    for clause in spans {
        let c = &text[clause.clone()];
        let hit = ANY.matches(c);
        if !hit.matched_any() {
            continue;
        }
        for (k, w) in WORDS.iter().enumerate() {
            if !hit.matched(k) {
                continue;
            }
            for m in w.re.find_iter(c) {
                let r = clause.start + m.start()..clause.start + m.end();
                if blocked.iter().any(|b| b.start < r.end && r.start < b.end) {
                    continue;
                }
                blocked.push(r.clone());
                if is_action_word(text, r.start) {
                    continue;
                }
                let g = gap(&r);
                if let Some(v) = w.vertical
                    && vertical.as_ref().is_none_or(|(og, _, _)| g < *og)
                {
                    vertical = Some((g, v, r.clone()));
                }
                if let Some(h) = w.horizontal
                    && horizontal.as_ref().is_none_or(|(og, _, _)| g < *og)
                {
                    horizontal = Some((g, h, r.clone()));
                }
            }
        }
        for m in hit
            .matched(n)
            .then(|| ROWCOL.captures_iter(c))
            .into_iter()
            .flatten()
        {
            let whole = m.get(0).expect("whole match");
            let a: usize = m[2].parse().unwrap_or(0);
            let b: usize = m.get(3).and_then(|b| b.as_str().parse().ok()).unwrap_or(a);
            numbers.extend([a, b]);
            if m[1].to_ascii_lowercase().starts_with('r') {
                rows.get_or_insert((a, b));
            } else {
                cols.get_or_insert((a, b));
            }
            found.push(clause.start + whole.start()..clause.start + whole.end());
        }
        for m in hit
            .matched(n + 1)
            .then(|| PAIR.captures_iter(c))
            .into_iter()
            .flatten()
        {
            let whole = m.get(0).expect("whole match");
            let r = clause.start + whole.start()..clause.start + whole.end();
            let (a, b, row_first) = match (m.get(1), m.get(2), m.get(3), m.get(4)) {
                (Some(a), Some(b), _, _) => (a, b, Some(true)),
                (_, _, Some(a), Some(b)) => (a, b, None),
                _ => continue,
            };
            let (Ok(first), Ok(second)) = (a.as_str().parse(), b.as_str().parse()) else {
                continue;
            };
            let g = gap(&r);
            if cell.as_ref().is_none_or(|(og, _, _)| g < *og) {
                cell = Some((
                    g,
                    CellRef {
                        first,
                        second,
                        row_first,
                    },
                    r,
                ));
            }
        }
        for m in hit
            .matched(n + 2)
            .then(|| ORDINAL.captures_iter(c))
            .into_iter()
            .flatten()
        {
            let whole = m.get(0).expect("whole match");
            let first = matches!(m[1].to_ascii_lowercase().as_str(), "first" | "top");
            let band = if first { Band::Low } else { Band::High };
            let r = clause.start + whole.start()..clause.start + whole.end();
            if m[2].to_ascii_lowercase().starts_with('r') {
                vertical = Some((0, band, r));
            } else {
                horizontal = Some((0, band, r));
            }
        }
    }
    if let Some((_, c, r)) = &cell {
        numbers.extend([c.first, c.second]);
        found.push(r.clone());
    }
    for (_, _, r) in vertical.iter().chain(horizontal.iter()) {
        if !found.contains(r) {
            found.push(r.clone());
        }
    }
    if found.is_empty() {
        return None;
    }
    found.sort_by_key(|r| r.start);
    found.dedup();
    let words: Vec<&str> = found.iter().map(|r| &text[r.clone()]).collect();
    // A 0 says the thought counts from 0; otherwise the matrix's shape and values decide.
    let base = if numbers.contains(&0) {
        Base::Zero
    } else {
        Base::Either
    };
    Some(NamedRegion {
        text: words.join(" "),
        spans: found,
        vertical: vertical.map(|(_, b, _)| b),
        horizontal: horizontal.map(|(_, b, _)| b),
        rows,
        cols,
        cell: cell.map(|(_, c, _)| c),
        base,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `find_region` reads the set's matches by index: the words first, then the row and
    /// column names, the cell pairs and the ordinals.
    #[test]
    fn the_pattern_set_lists_the_words_then_rows_pairs_and_ordinals() {
        let n = WORDS.len();
        let p = ANY.patterns();
        assert_eq!(p.len(), n + 3);
        for (k, w) in WORDS.iter().enumerate() {
            assert_eq!(p[k], w.re.as_str());
        }
        assert_eq!(
            [&p[n], &p[n + 1], &p[n + 2]],
            [ROWCOL.as_str(), PAIR.as_str(), ORDINAL.as_str()]
        );
        // Each read from a clause that holds it alone.
        let read = |t: &str| find_region(t, std::slice::from_ref(&(0..t.len())), 0..0);
        assert_eq!(read("it is in row 3").unwrap().rows, Some((3, 3)));
        assert!(read("the value at (2, 5)").unwrap().cell.is_some());
        assert_eq!(
            read("the first column").unwrap().horizontal,
            Some(Band::Low)
        );
        assert_eq!(read("far to the left").unwrap().horizontal, Some(Band::Low));
        assert!(read("the value is 1.2").is_none());
    }
}
