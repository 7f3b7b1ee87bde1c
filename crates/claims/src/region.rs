//! Regions of the view: the words a thought uses for them, and the regions of matrix cells.
//!
//! The matrix is partitioned 3×3 (top/middle/bottom × left/centre/right; see
//! [`Band::of`]), and "ahead" is the centre column band, any row. A named region constrains a band on one or both axes, or exact rows and columns
//! ("row 3", "columns 7 to 10", counted from 1 as people count; a thought that says "row 0"
//! counts from 0).

use std::ops::Range;
use std::sync::LazyLock;

use regex::Regex;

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
    /// Exact rows, 0-based, inclusive.
    pub rows: Option<(usize, usize)>,
    /// Exact columns, 0-based, inclusive.
    pub cols: Option<(usize, usize)>,
}

impl NamedRegion {
    /// True when cell (`row`, `col`) of a `rows × cols` matrix lies in the region.
    pub fn contains(&self, row: usize, col: usize, rows: usize, cols: usize) -> bool {
        let r = Region::of_cell(row, col, rows, cols);
        self.vertical.is_none_or(|v| v == r.vertical)
            && self.horizontal.is_none_or(|h| h == r.horizontal)
            && self.rows.is_none_or(|(a, b)| a <= row && row <= b)
            && self.cols.is_none_or(|(a, b)| a <= col && col <= b)
    }

    /// A short name of the constraint (`top-left`, `ahead`, `row 3`).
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
                format!("{what} {}", a + 1)
            } else {
                format!("{what}s {}–{}", a + 1, b + 1)
            }
        };
        if let Some(r) = self.rows {
            parts.push(range("row", r));
        }
        if let Some(c) = self.cols {
            parts.push(range("column", c));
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
        // Corners and combined words first: each also names both axes.
        w(r"\b(?:top|upper)[- ]?left\b", Some(Low), Some(Low)),
        w(r"\b(?:top|upper)[- ]?right\b", Some(Low), Some(High)),
        w(r"\b(?:bottom|lower)[- ]?left\b", Some(High), Some(Low)),
        w(r"\b(?:bottom|lower)[- ]?right\b", Some(High), Some(High)),
        w(r"\bfar (?:left|right)\b", None, None),
        w(r"\b(?:left|left-hand)\b", None, Some(Low)),
        w(r"\b(?:right|right-hand)\b", None, Some(High)),
        w(
            r"\b(?:centre|center|central|middle|ahead|straight ahead|in front|directly in front|front)\b",
            None,
            Some(Mid),
        ),
        w(
            r"\b(?:top|upper|above|background|in the distance|far (?:end|part|field|side|distance|background))\b",
            Some(Low),
            None,
        ),
        w(
            r"\b(?:bottom|lower|below|foreground|near (?:end|part|field|side|edge)|nearest part)\b",
            Some(High),
            None,
        ),
    ]
});

static ROWCOL: LazyLock<Regex> = LazyLock::new(|| {
    Regex::new(
        r"(?i)\b(rows?|columns?|cols?)\s+(\d{1,3})(?:\s*(?:-|–|to|and|through)\s*(\d{1,3}))?\b",
    )
    .expect("static regex")
});
static ORDINAL: LazyLock<Regex> = LazyLock::new(|| {
    Regex::new(r"(?i)\b(first|top|last|bottom)\s+(rows?|columns?)\b").expect("static regex")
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

/// The region the clause `text[clause]` names for the value at `value`: on each axis the
/// word nearest the value; exact rows and columns where the clause gives them.
pub(crate) fn find_region(
    text: &str,
    clause: Range<usize>,
    value: Range<usize>,
) -> Option<NamedRegion> {
    let c = &text[clause.clone()];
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
    for w in WORDS.iter() {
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
    let mut rows = None;
    let mut cols = None;
    let mut spans: Vec<Range<usize>> = Vec::new();
    for m in ROWCOL.captures_iter(c) {
        let whole = m.get(0).expect("whole match");
        let a: usize = m[2].parse().unwrap_or(0);
        let b: usize = m.get(3).and_then(|b| b.as_str().parse().ok()).unwrap_or(a);
        // Counted from 1 unless the thought itself says 0.
        let base = usize::from(a > 0 && b > 0);
        let range = (a.min(b) - base.min(a.min(b)), a.max(b) - base.min(a.max(b)));
        if m[1].to_ascii_lowercase().starts_with('r') {
            rows.get_or_insert(range);
        } else {
            cols.get_or_insert(range);
        }
        spans.push(clause.start + whole.start()..clause.start + whole.end());
    }
    for m in ORDINAL.captures_iter(c) {
        let whole = m.get(0).expect("whole match");
        let first = matches!(m[1].to_ascii_lowercase().as_str(), "first" | "top");
        let band = if first { Band::Low } else { Band::High };
        if m[2].to_ascii_lowercase().starts_with('r') {
            vertical = Some((
                0,
                band,
                clause.start + whole.start()..clause.start + whole.end(),
            ));
        } else {
            horizontal = Some((
                0,
                band,
                clause.start + whole.start()..clause.start + whole.end(),
            ));
        }
    }
    if let Some((_, _, r)) = &vertical {
        spans.push(r.clone());
    }
    if let Some((_, _, r)) = &horizontal
        && !spans.contains(r)
    {
        spans.push(r.clone());
    }
    if spans.is_empty() {
        return None;
    }
    spans.sort_by_key(|r| r.start);
    spans.dedup();
    let words: Vec<&str> = spans.iter().map(|r| &text[r.clone()]).collect();
    Some(NamedRegion {
        text: words.join(" "),
        spans,
        vertical: vertical.map(|(_, b, _)| b),
        horizontal: horizontal.map(|(_, b, _)| b),
        rows,
        cols,
    })
}
