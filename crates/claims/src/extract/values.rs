//! The numbers of a thought that state a depth, before anything is attached to them.
//!
//! A number is a depth claim when it carries a length unit (`0.44 m`, `44 cm`, `four
//! metres`, `half a metre`), when the text calls it a depth (`a depth value of 0.44`,
//! `left 3.21`), or when it is a decimal that the prompt's matrix printed (`the minimum value
//! of 0.54 belongs to …`, `(the matrix shows 7.04)`): models quote the matrix without a unit
//! as often as with one, and a two-decimal number that equals a printed cell is hardly
//! anything else. Markdown tables are read in [`super::table`].
//!
//! Not claims: times, angles, speeds, areas, percentages, focal lengths (`13 mm lens`),
//! and numbers glued to words (`qwen2.5`, `NO.2`).

use std::collections::BTreeMap;
use std::ops::Range;
use std::sync::LazyLock;

use regex::{Regex, RegexSet};

use super::{Bound, Claimed, Unit};

/// A number read as a depth, with where it was written.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Mention {
    /// The value with its unit (and bound words: `less than 1 m`).
    pub span: Range<usize>,
    pub value: Claimed,
    pub unit: Unit,
    /// Why it counts: shown by `misalign --explain`.
    pub basis: Basis,
}

/// What made a number a depth claim.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Basis {
    /// A length unit.
    Unit,
    /// The word depth (or a direction) right before it.
    DepthWord,
    /// A decimal that the printed matrix holds.
    PrintedValue,
    /// A cell of a table column headed as depth.
    TableColumn,
}

impl Basis {
    pub fn describe(self) -> &'static str {
        match self {
            Basis::Unit => "a length unit",
            Basis::DepthWord => "the word depth or a direction before it",
            Basis::PrintedValue => "a value the printed matrix holds",
            Basis::TableColumn => "a table column headed as depth",
        }
    }
}

pub(crate) const NUM: &str = r"(\d+(?:\.\d+)?|\.\d+)";
const UNIT: &str = r"(m|meters?|metres?|cm|centimet(?:er|re)s?|mm|millimet(?:er|re)s?)";
const UNIT_WORD: &str = r"(meters?|metres?|centimet(?:er|re)s?|millimet(?:er|re)s?)";

static RANGE: LazyLock<Regex> = LazyLock::new(|| {
    Regex::new(&format!(
        r"(?i){NUM}\s*(?:{UNIT}\s*)?(?:-\s*to\s*-|-|–|—|to)\s*{NUM}\s*{UNIT}\b"
    ))
    .expect("static regex")
});
static BETWEEN: LazyLock<Regex> = LazyLock::new(|| {
    Regex::new(&format!(
        r"(?i)\bbetween\s+{NUM}\s*(?:{UNIT}\s+)?and\s+{NUM}\s*{UNIT}\b"
    ))
    .expect("static regex")
});
static SINGLE: LazyLock<Regex> =
    LazyLock::new(|| Regex::new(&format!(r"(?i){NUM}\s*(?:-\s*)?{UNIT}\b")).expect("static regex"));
static WORDS: LazyLock<Regex> = LazyLock::new(|| {
    Regex::new(&format!(
        r"(?i)\b(?:(zero|one|two|three|four|five|six|seven|eight|nine|ten|eleven|twelve|fifteen|twenty|thirty|forty|fifty)(\s+and\s+a\s+half)?|(half)\s+an?|(a\s+quarter)\s+of\s+an?|(three\s+quarters)\s+of\s+an?|(an?))\s+{UNIT_WORD}\b"
    ))
    .expect("static regex")
});
static UNITLESS: LazyLock<Regex> = LazyLock::new(|| {
    Regex::new(&format!(
        r"(?i)\bdepths?(?:\s+values?)?(?:\s+(?:of|is|are|=|:|reads?|shows?|around|about|approximately|roughly|near|at))*\s*[:=]?\s*{NUM}"
    ))
    .expect("static regex")
});
static REGION_VALUE: LazyLock<Regex> = LazyLock::new(|| {
    Regex::new(r"(?i)\b(?:left|right|centre|center|middle|ahead)\s*[:=]?\s*(\d+\.\d+)")
        .expect("static regex")
});
static PRINTED_RANGE: LazyLock<Regex> =
    LazyLock::new(|| Regex::new(r"(\d+\.\d+)\s*(?:-|–|—|to)\s*(\d+\.\d+)").expect("static regex"));
/// Which of the patterns below a thought holds at all, in one pass: most thoughts hold
/// two or three of the eight, and running every one over every thought was most of
/// [`mentions`]'s time. Indexes: see [`Pattern`].
static ANY: LazyLock<RegexSet> = LazyLock::new(|| {
    RegexSet::new(Pattern::ALL.map(|p| p.regex().as_str())).expect("static regex set")
});

/// The patterns [`mentions`] runs, in the order of [`ANY`]'s set.
#[derive(Clone, Copy, Debug)]
enum Pattern {
    Between,
    Range,
    Single,
    Words,
    Unitless,
    RegionValue,
    PrintedRange,
    Decimal,
}

impl Pattern {
    /// In declaration order, so that `p as usize` is `p`'s index in [`ANY`].
    const ALL: [Pattern; 8] = [
        Pattern::Between,
        Pattern::Range,
        Pattern::Single,
        Pattern::Words,
        Pattern::Unitless,
        Pattern::RegionValue,
        Pattern::PrintedRange,
        Pattern::Decimal,
    ];

    fn regex(self) -> &'static Regex {
        match self {
            Pattern::Between => &BETWEEN,
            Pattern::Range => &RANGE,
            Pattern::Single => &SINGLE,
            Pattern::Words => &WORDS,
            Pattern::Unitless => &UNITLESS,
            Pattern::RegionValue => &REGION_VALUE,
            Pattern::PrintedRange => &PRINTED_RANGE,
            Pattern::Decimal => &DECIMAL,
        }
    }
}

pub(crate) static DECIMAL: LazyLock<Regex> =
    LazyLock::new(|| Regex::new(r"\d+\.\d+").expect("static regex"));
static BELOW: LazyLock<Regex> = LazyLock::new(|| {
    Regex::new(
        r"(?i)(?:\b(?:less|fewer|closer|nearer|lower|smaller|shorter)\s+than|\bunder|\bbelow|\bwithin|\bat\s+most|\bno\s+more\s+than|\bno\s+further\s+than|\bup\s+to|<|≤|<=)\s*$",
    )
    .expect("static regex")
});
static ABOVE: LazyLock<Regex> = LazyLock::new(|| {
    Regex::new(
        r"(?i)(?:\b(?:more|greater|further|farther|higher|larger|longer)\s+than|\bover|\babove|\bbeyond|\bat\s+least|\bexceeding|\bexceeds?|>|≥|>=)\s*$",
    )
    .expect("static regex")
});

pub(crate) fn unit_of(s: &str) -> Unit {
    let s = s.to_ascii_lowercase();
    if s.starts_with("cm") || s.starts_with("centi") {
        Unit::Centimetres
    } else if s.starts_with("mm") || s.starts_with("milli") {
        Unit::Millimetres
    } else {
        Unit::Metres
    }
}

/// Decimals written after the point (`1.10` → 2, `4` → 0).
fn decimals(s: &str) -> u8 {
    s.split_once('.')
        .map_or(0, |(_, f)| f.len().min(u8::MAX as usize) as u8)
}

/// A speed (`m/s`), an area (`m²`), a focal length (`13 mm lens`) or a number glued to a
/// word or another number is no depth claim.
fn rejected(text: &str, start: usize, end: usize) -> bool {
    let after = &text[end..];
    let before = text[..start].chars().next_back();
    let next_word = after.trim_start();
    after.starts_with('/')
        || after.starts_with('²')
        || after.starts_with('^')
        || starts_with_ignore_case(next_word, "per second")
        || ["lens", "focal", "camera", "sensor", "film"]
            .iter()
            .any(|w| starts_with_ignore_case(next_word, w))
        || before.is_some_and(|c| c.is_alphanumeric() || c == '.' || c == '_')
        // A version or a date: `2.5.1`.
        || after.starts_with('.') && after[1..].starts_with(|c: char| c.is_ascii_digit())
}

/// Compares only the prefix: lower-casing the whole rest of a thought at every number made
/// a long thought quadratic.
pub(crate) fn starts_with_ignore_case(text: &str, prefix: &str) -> bool {
    text.as_bytes()
        .get(..prefix.len())
        .is_some_and(|head| head.eq_ignore_ascii_case(prefix.as_bytes()))
}

/// The few characters before `at`, on a character boundary.
pub(crate) fn before(text: &str, at: usize, n: usize) -> &str {
    let mut from = at.saturating_sub(n);
    while !text.is_char_boundary(from) {
        from -= 1;
    }
    &text[from..at]
}

/// A unitless number that is a time, an angle, a count or an index, by the words around it.
fn not_a_depth(text: &str, n: &Range<usize>) -> bool {
    let after: String = text[n.end..]
        .trim_start()
        .chars()
        .take(7)
        .collect::<String>()
        .to_ascii_lowercase();
    let unitish = [
        "s ", "s.", "s,", "s)", "sec", "min", "ms", "hz", "fps", "px", "pixel", "%", "°", "deg",
        "rad", "x", "×", "step", "frame", "time", "kg", "km", "m/s",
    ];
    let ahead = unitish.iter().any(|p| after.starts_with(p)) || after == "s";
    let back = before(text, n.start, 16).to_ascii_lowercase();
    let back = back.trim_end();
    let behind = [
        "step",
        "steps",
        "time",
        "t =",
        "t=",
        "frame",
        "version",
        "v",
        "no.",
        "#",
        "subtask",
        "second",
        "at t",
        "score",
        "confidence",
        "probability",
        "ratio",
        "factor",
    ]
    .iter()
    .any(|w| back.ends_with(w));
    ahead || behind
}

/// Printed values as hundredths, for a lookup per number: a scan of the matrix as it is
/// for the usual grids (a thought looks up a few numbers in 144 cells, cheaper than building
/// any set of them, and the set is built for every thought), sorted for a binary search on
/// large ones (64×36), where a long thought's thousands of numbers would each scan 2,304.
pub(crate) struct Printed {
    keys: Vec<i64>,
    sorted: bool,
}

/// Above this many cells the keys are sorted once.
const SCAN_UP_TO: usize = 256;

impl Printed {
    pub fn contains(&self, hundredths: &i64) -> bool {
        if self.sorted {
            self.keys.binary_search(hundredths).is_ok()
        } else {
            self.keys.contains(hundredths)
        }
    }
}

pub(crate) fn printed_keys(matrix: &[Vec<f64>]) -> Printed {
    let mut keys: Vec<i64> = matrix
        .iter()
        .flatten()
        .filter(|v| v.is_finite() && v.abs() < 1e9)
        .map(|v| (v * 100.0).round() as i64)
        .collect();
    let sorted = keys.len() > SCAN_UP_TO;
    if sorted {
        keys.sort_unstable();
    }
    Printed { keys, sorted }
}

/// The disjoint spans taken so far (start → end): a later pattern cannot claim text an
/// earlier one did. One ordered lookup per match, not a scan of every claim (a thought
/// repeating "0.5 m" 200,000 times made that scan quadratic).
#[derive(Default)]
pub(crate) struct Taken(BTreeMap<usize, usize>);

impl Taken {
    pub fn free(&self, r: &Range<usize>) -> bool {
        self.0
            .range(..r.end)
            .next_back()
            .is_none_or(|(_, &end)| end <= r.start)
    }

    pub fn take(&mut self, r: &Range<usize>) {
        self.0.insert(r.start, r.end);
    }
}

/// A bound written right before the value (`less than 1 m`, `over 5 m`), as the bound and
/// where its words start.
fn bound_before(text: &str, start: usize) -> Option<(Bound, usize)> {
    let back = before(text, start, 28);
    let base = start - back.len();
    // An arrow (`crate -> 1.1 m`, `=>`) or a comparison sign's other half is no bound.
    let arrow = |at: usize| {
        let sign = text[at..].chars().next();
        matches!(sign, Some('>' | '<'))
            && text[..at]
                .chars()
                .next_back()
                .is_some_and(|c| matches!(c, '-' | '=' | '<' | '>'))
    };
    if let Some(m) = BELOW.find(back).filter(|m| !arrow(base + m.start())) {
        return Some((Bound::Below, base + m.start()));
    }
    ABOVE
        .find(back)
        .filter(|m| !arrow(base + m.start()))
        .map(|m| (Bound::Above, base + m.start()))
}

fn with_bound(text: &str, span: Range<usize>, v: f64, decimals: u8) -> (Range<usize>, Claimed) {
    match bound_before(text, span.start) {
        Some((Bound::Below, s)) => (
            s..span.end,
            Claimed {
                lo: 0.0,
                hi: v,
                decimals,
                bound: Some(Bound::Below),
            },
        ),
        Some((Bound::Above, s)) => (
            s..span.end,
            Claimed {
                lo: v,
                hi: f64::INFINITY,
                decimals,
                bound: Some(Bound::Above),
            },
        ),
        None => (span, Claimed::point(v, decimals)),
    }
}

/// Every depth value of `text`, in text order; `printed` the matrix's values (hundredths)
/// when the matrix is known.
pub(crate) fn mentions(text: &str, printed: Option<&Printed>, taken: &mut Taken) -> Vec<Mention> {
    let mut found: Vec<Mention> = Vec::new();
    let hit = ANY.matches(text);
    if !hit.matched_any() {
        return found;
    }
    // The captures of pattern `p`, run only when the text holds a match of it.
    let caps = |p: Pattern| {
        hit.matched(p as usize)
            .then(|| p.regex().captures_iter(text))
            .into_iter()
            .flatten()
    };
    for p in [Pattern::Between, Pattern::Range] {
        for c in caps(p) {
            let m = c.get(0).expect("whole match");
            let (Some(a), Some(b), Some(u)) = (c.get(1), c.get(3), c.get(4)) else {
                continue;
            };
            if rejected(text, m.start(), m.end()) || !taken.free(&m.range()) {
                continue;
            }
            let unit = unit_of(u.as_str());
            let (Ok(x), Ok(y)) = (a.as_str().parse::<f64>(), b.as_str().parse::<f64>()) else {
                continue;
            };
            let (lo, hi) = (x.min(y) * unit.scale(), x.max(y) * unit.scale());
            taken.take(&m.range());
            let d = decimals(a.as_str()).max(decimals(b.as_str()));
            found.push(Mention {
                span: m.range(),
                value: Claimed {
                    lo,
                    hi,
                    decimals: d,
                    bound: None,
                },
                unit,
                basis: Basis::Unit,
            });
        }
    }
    for c in caps(Pattern::Single) {
        let m = c.get(0).expect("whole match");
        let (Some(a), Some(u)) = (c.get(1), c.get(2)) else {
            continue;
        };
        if rejected(text, m.start(), m.end()) || !taken.free(&m.range()) {
            continue;
        }
        let unit = unit_of(u.as_str());
        let Ok(v) = a.as_str().parse::<f64>() else {
            continue;
        };
        taken.take(&m.range());
        let d = decimals(a.as_str()) + unit.extra_decimals();
        let (span, value) = with_bound(text, m.range(), v * unit.scale(), d);
        found.push(Mention {
            span,
            value,
            unit,
            basis: Basis::Unit,
        });
    }
    for c in caps(Pattern::Words) {
        let m = c.get(0).expect("whole match");
        if !taken.free(&m.range()) {
            continue;
        }
        let (v, d) = if let Some(w) = c.get(1) {
            let half = if c.get(2).is_some() { 0.5 } else { 0.0 };
            (number_word(w.as_str()) + half, u8::from(half > 0.0))
        } else if c.get(3).is_some() {
            (0.5, 1)
        } else if c.get(4).is_some() {
            (0.25, 2)
        } else if c.get(5).is_some() {
            (0.75, 2)
        } else {
            (1.0, 0)
        };
        let Some(u) = c.get(7) else { continue };
        let unit = unit_of(u.as_str());
        taken.take(&m.range());
        let (span, value) = with_bound(text, m.range(), v * unit.scale(), d);
        found.push(Mention {
            span,
            value,
            unit,
            basis: Basis::Unit,
        });
    }
    let unitless = caps(Pattern::Unitless).chain(caps(Pattern::RegionValue));
    for c in unitless {
        let Some(n) = c.get(1) else { continue };
        if not_a_depth(text, &n.range())
            || rejected(text, n.start(), n.end())
            || !taken.free(&n.range())
        {
            continue;
        }
        let Ok(v) = n.as_str().parse::<f64>() else {
            continue;
        };
        taken.take(&n.range());
        let (span, value) = with_bound(text, n.range(), v, decimals(n.as_str()));
        found.push(Mention {
            span,
            value,
            unit: Unit::Matrix,
            basis: Basis::DepthWord,
        });
    }
    if let Some(printed) = printed {
        let is_printed = |x: &str| {
            x.parse::<f64>().is_ok_and(|v| {
                (v * 100.0 - (v * 100.0).round()).abs() <= 1e-6
                    && printed.contains(&((v * 100.0).round() as i64))
            })
        };
        // A range of two printed values without a unit ("values (0.44–0.54)", "around 0.69
        // to 1.12") is one claim, not two.
        for c in caps(Pattern::PrintedRange) {
            let m = c.get(0).expect("whole match");
            let (Some(a), Some(b)) = (c.get(1), c.get(2)) else {
                continue;
            };
            if !is_printed(a.as_str())
                || !is_printed(b.as_str())
                || not_a_depth(text, &b.range())
                || rejected(text, m.start(), m.end())
                || !taken.free(&m.range())
            {
                continue;
            }
            let (Ok(x), Ok(y)) = (a.as_str().parse::<f64>(), b.as_str().parse::<f64>()) else {
                continue;
            };
            taken.take(&m.range());
            found.push(Mention {
                span: m.range(),
                value: Claimed {
                    lo: x.min(y),
                    hi: x.max(y),
                    decimals: decimals(a.as_str()).max(decimals(b.as_str())),
                    bound: None,
                },
                unit: Unit::Matrix,
                basis: Basis::PrintedValue,
            });
        }
        for n in hit
            .matched(Pattern::Decimal as usize)
            .then(|| DECIMAL.find_iter(text))
            .into_iter()
            .flatten()
        {
            let Ok(v) = n.as_str().parse::<f64>() else {
                continue;
            };
            if !printed.contains(&((v * 100.0).round() as i64))
                || (v * 100.0 - (v * 100.0).round()).abs() > 1e-6
                || not_a_depth(text, &n.range())
                || rejected(text, n.start(), n.end())
                || !taken.free(&n.range())
            {
                continue;
            }
            taken.take(&n.range());
            let (span, value) = with_bound(text, n.range(), v, decimals(n.as_str()));
            found.push(Mention {
                span,
                value,
                unit: Unit::Matrix,
                basis: Basis::PrintedValue,
            });
        }
    }
    found.sort_by_key(|m| m.span.start);
    found
}

fn number_word(w: &str) -> f64 {
    match w.to_ascii_lowercase().as_str() {
        "zero" => 0.0,
        "one" => 1.0,
        "two" => 2.0,
        "three" => 3.0,
        "four" => 4.0,
        "five" => 5.0,
        "six" => 6.0,
        "seven" => 7.0,
        "eight" => 8.0,
        "nine" => 9.0,
        "ten" => 10.0,
        "eleven" => 11.0,
        "twelve" => 12.0,
        "fifteen" => 15.0,
        "twenty" => 20.0,
        "thirty" => 30.0,
        "forty" => 40.0,
        _ => 50.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_pattern_is_the_sets_pattern_at_its_index() {
        for (i, p) in Pattern::ALL.iter().enumerate() {
            assert_eq!(*p as usize, i, "{p:?}");
            assert_eq!(ANY.patterns()[i], p.regex().as_str(), "{p:?}");
        }
    }

    #[test]
    fn printed_values_are_found_in_small_and_large_matrices() {
        for (rows, cols) in [(9, 16), (36, 64)] {
            let m: Vec<Vec<f64>> = (0..rows)
                .map(|r| {
                    (0..cols)
                        .map(|c| ((r * cols + c) as f64 * 0.37 % 40.0 * 100.0).round() / 100.0)
                        .collect()
                })
                .collect();
            let p = printed_keys(&m);
            assert_eq!(p.sorted, rows * cols > SCAN_UP_TO);
            for v in m.iter().flatten() {
                assert!(
                    p.contains(&((v * 100.0).round() as i64)),
                    "{v} in {rows}x{cols}"
                );
            }
            for missing in [-1i64, 4001, 123_456] {
                assert!(!p.contains(&missing), "{missing} in {rows}x{cols}");
            }
        }
    }
}
