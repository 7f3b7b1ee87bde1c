//! Depth claims in a thought: numbers with a length unit (and a few unitless "depth value"
//! phrases), with the region words and the object noun phrase they are attached to.
//!
//! What is recognised (English only):
//! - values: `0.44 m`, `0.44m`, `44 cm`, `440 mm`, `approximately 1.3 meters`, `1.2 metres`;
//!   ranges `1.27-to-1.49 meters`, `1.27 - 1.49 m`, `1.2 to 1.5 m`, `between 2 and 3 m`;
//!   unitless values only right after the word depth (`a depth value of 0.44`, `depth is
//!   0.8`) or a decimal right after a direction (`left 3.21, centre 1.30`, as the
//!   depth-rule baseline and many models write them), read in the matrix's own units.
//! - not claims: numbers without a length unit (`3 subtasks`, `row 3`, `2.4 s`,
//!   `0.2 seconds`, `45 degrees`), speeds (`1.3 m/s`), percentages.
//! - regions: see [`super::region::find_region`]; objects: nouns of [`OBJECT_NOUNS`] or
//!   of the caller's extra words (an instruction's target), with their article and
//!   adjectives (`the blue box`).
//!
//! Each claim's context is its clause: the sentence it is in, cut where the next claim's
//! clause begins and before what the robot decides ("so I should…"), so a region or an
//! object belongs to the number it is written beside.

use std::ops::Range;
use std::sync::LazyLock;

use regex::Regex;

use super::region::{NamedRegion, find_region};

/// A claimed depth: one value (`lo == hi`) or a range, in metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Claimed {
    /// The low end (metres).
    pub lo: f64,
    /// The high end (metres).
    pub hi: f64,
}

impl Claimed {
    /// True for a range such as `1.2 to 1.5 m`.
    pub(crate) fn is_range(&self) -> bool {
        self.hi > self.lo
    }

    /// How far `v` lies outside the claimed value or range (0 inside it).
    pub(crate) fn distance_to(&self, v: f64) -> f64 {
        if v < self.lo {
            self.lo - v
        } else if v > self.hi {
            v - self.hi
        } else {
            0.0
        }
    }

    /// `0.44 m` or `1.27–1.49 m`.
    pub fn describe(&self) -> String {
        if self.is_range() {
            format!("{}–{} m", trim(self.lo), trim(self.hi))
        } else {
            format!("{} m", trim(self.lo))
        }
    }
}

/// A number as short as it can be written (`0.44`, `2`).
pub fn trim(v: f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

/// The unit a claim was written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Unit {
    /// m, meter(s), metre(s).
    Metres,
    /// cm, centimeter(s).
    Centimetres,
    /// mm, millimeter(s).
    Millimetres,
    /// No unit: a value the text calls a depth (`depth value of 0.44`), read as the matrix's
    /// own units.
    Matrix,
}

impl Unit {
    fn scale(self) -> f64 {
        match self {
            Unit::Centimetres => 0.01,
            Unit::Millimetres => 0.001,
            Unit::Metres | Unit::Matrix => 1.0,
        }
    }
}

/// A noun phrase naming what the number is about.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedObject {
    /// The phrase as written (`the blue box`).
    pub text: String,
    /// Its head noun, lower case and singular (`box`).
    pub noun: String,
    /// Byte span in the thought.
    pub span: Range<usize>,
}

/// One depth claim found in a thought.
#[derive(Debug, Clone, PartialEq)]
pub struct Claim {
    /// Byte span of the value with its unit (`approximately 0.44 meters`).
    pub span: Range<usize>,
    /// Byte span of the clause the claim was read from.
    pub clause: Range<usize>,
    /// The value or range, metres.
    pub value: Claimed,
    /// The unit as written.
    pub unit: Unit,
    /// Hedged (`approximately`, `about`, `~`): noted, not used to widen the match.
    pub hedged: bool,
    /// The region the clause names, if any.
    pub region: Option<NamedRegion>,
    /// The object the clause names, if any.
    pub object: Option<NamedObject>,
}

const NUM: &str = r"(\d+(?:\.\d+)?|\.\d+)";
const UNIT: &str = r"(m|meters?|metres?|cm|centimet(?:er|re)s?|mm|millimet(?:er|re)s?)";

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
    LazyLock::new(|| Regex::new(&format!(r"(?i){NUM}\s*{UNIT}\b")).expect("static regex"));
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
static HEDGE: LazyLock<Regex> = LazyLock::new(|| {
    Regex::new(
        r"(?i)(?:approximately|approx\.?|about|around|roughly|nearly|almost|close to|~|≈)\s*$",
    )
    .expect("static regex")
});

fn unit_of(s: &str) -> Unit {
    let s = s.to_ascii_lowercase();
    if s.starts_with("cm") || s.starts_with("centi") {
        Unit::Centimetres
    } else if s.starts_with("mm") || s.starts_with("milli") {
        Unit::Millimetres
    } else {
        Unit::Metres
    }
}

/// A speed (`m/s`), an area (`m²`) or a number glued to a word or another number is no
/// depth claim.
fn rejected(text: &str, start: usize, end: usize) -> bool {
    let after = &text[end..];
    let before = text[..start].chars().next_back();
    after.starts_with('/')
        || after.starts_with('²')
        || after.starts_with('^')
        || starts_with_ignore_case(after.trim_start(), "per second")
        || before.is_some_and(|c| c.is_alphanumeric() || c == '.' || c == '_')
}

/// Compares only the prefix: lower-casing the whole rest of a thought at every number made
/// a long thought quadratic.
fn starts_with_ignore_case(text: &str, prefix: &str) -> bool {
    text.as_bytes()
        .get(..prefix.len())
        .is_some_and(|head| head.eq_ignore_ascii_case(prefix.as_bytes()))
}

/// Finds every depth claim in `text`. `extra_nouns` are words that name objects besides
/// [`OBJECT_NOUNS`] (e.g. the instruction's target words), lower case.
pub fn extract(text: &str, extra_nouns: &[String]) -> Vec<Claim> {
    let mut found: Vec<(Range<usize>, Claimed, Unit)> = Vec::new();
    // The spans taken so far (start → end, disjoint), so that a later pattern cannot claim
    // text an earlier one did: one ordered lookup per match, not a scan of every claim
    // (a thought repeating "0.5 m" 200,000 times made that scan quadratic).
    let mut taken: std::collections::BTreeMap<usize, usize> = std::collections::BTreeMap::new();
    let free = |taken: &std::collections::BTreeMap<usize, usize>, r: &Range<usize>| {
        taken
            .range(..r.end)
            .next_back()
            .is_none_or(|(_, &end)| end <= r.start)
    };
    for re in [&*BETWEEN, &*RANGE] {
        for c in re.captures_iter(text) {
            let m = c.get(0).expect("whole match");
            let (Some(a), Some(b), Some(u)) = (c.get(1), c.get(3), c.get(4)) else {
                continue;
            };
            if rejected(text, m.start(), m.end()) || !free(&taken, &m.range()) {
                continue;
            }
            let unit = unit_of(u.as_str());
            let (Ok(x), Ok(y)) = (a.as_str().parse::<f64>(), b.as_str().parse::<f64>()) else {
                continue;
            };
            let (lo, hi) = (x.min(y) * unit.scale(), x.max(y) * unit.scale());
            taken.insert(m.start(), m.end());
            found.push((m.range(), Claimed { lo, hi }, unit));
        }
    }
    for c in SINGLE.captures_iter(text) {
        let m = c.get(0).expect("whole match");
        let (Some(a), Some(u)) = (c.get(1), c.get(2)) else {
            continue;
        };
        if rejected(text, m.start(), m.end()) || !free(&taken, &m.range()) {
            continue;
        }
        let unit = unit_of(u.as_str());
        let Ok(v) = a.as_str().parse::<f64>() else {
            continue;
        };
        let v = v * unit.scale();
        taken.insert(m.start(), m.end());
        found.push((m.range(), Claimed { lo: v, hi: v }, unit));
    }
    let unitless = UNITLESS
        .captures_iter(text)
        .chain(REGION_VALUE.captures_iter(text));
    for c in unitless {
        let Some(n) = c.get(1) else { continue };
        // Only the few characters after the number decide; copying the rest of the text
        // for each number was quadratic in the thought's length.
        let after: String = text[n.end()..]
            .trim_start()
            .chars()
            .take(4)
            .collect::<String>()
            .to_ascii_lowercase();
        let timeish = ["s ", "s.", "s,", "sec", "%", "°", "deg", "x", "×"]
            .iter()
            .any(|p| after.starts_with(p))
            || after == "s";
        if timeish || rejected(text, n.start(), n.end()) || !free(&taken, &n.range()) {
            continue;
        }
        let Ok(v) = n.as_str().parse::<f64>() else {
            continue;
        };
        taken.insert(n.start(), n.end());
        found.push((n.range(), Claimed { lo: v, hi: v }, Unit::Matrix));
    }
    found.sort_by_key(|(r, _, _)| r.start);
    let sentences = sentences(text);
    let mut claims = Vec::with_capacity(found.len());
    for (i, (span, value, unit)) in found.iter().enumerate() {
        // Sentences are sorted and disjoint: a binary search, since a scan per claim made a
        // thought with many claims quadratic.
        let at = sentences.partition_point(|s| s.end <= span.start);
        let sentence = sentences
            .get(at)
            .filter(|s| s.start <= span.start)
            .cloned()
            .unwrap_or(0..text.len());
        let prev_end = i
            .checked_sub(1)
            .map(|j| found[j].0.end)
            .filter(|&e| e > sentence.start)
            .unwrap_or(sentence.start);
        let next_start = found
            .get(i + 1)
            .map(|n| n.0.start)
            .filter(|&s| s < sentence.end)
            .unwrap_or(sentence.end);
        // Between two claims the last clause break decides who owns what; the text before
        // it belongs to the earlier claim.
        let start = if prev_end > sentence.start {
            clause_break(text, prev_end, span.start).unwrap_or(prev_end)
        } else {
            sentence.start
        };
        let mut end = if next_start < sentence.end {
            clause_break(text, span.end, next_start).unwrap_or(span.end)
        } else {
            sentence.end
        };
        end = decision_cut(text, span.end, end);
        let clause = start..end.max(span.end);
        let hedged = HEDGE.is_match(&text[start.min(span.start)..span.start]);
        let span_start = HEDGE
            .find(&text[start.min(span.start)..span.start])
            .map_or(span.start, |h| start.min(span.start) + h.start());
        claims.push(Claim {
            span: span_start..span.end,
            clause: clause.clone(),
            value: *value,
            unit: *unit,
            hedged,
            region: find_region(text, clause.clone(), span.clone()),
            object: find_object(text, clause, span.clone(), extra_nouns),
        });
    }
    claims
}

/// Sentences of `text`: ends at `.`, `!`, `?` or `;` followed by white space (a decimal
/// point is not an end), and at line breaks.
fn sentences(text: &str) -> Vec<Range<usize>> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut start = 0;
    for i in 0..b.len() {
        let end_here = match b[i] {
            b'\n' => true,
            b'.' | b'!' | b'?' | b';' => b.get(i + 1).is_none_or(|c| c.is_ascii_whitespace()),
            _ => false,
        };
        if end_here {
            if i + 1 > start {
                out.push(start..i + 1);
            }
            start = i + 1;
        }
    }
    if start < b.len() {
        out.push(start..b.len());
    }
    out
}

/// The last clause break (`,`, `while`, `whereas`, `but`, `and`) in `text[from..to]`,
/// as the position after it: what follows a claim up to there (an apposition, "0.44 m, a
/// corn plant,") is still about it.
fn clause_break(text: &str, from: usize, to: usize) -> Option<usize> {
    static BREAK: LazyLock<Regex> = LazyLock::new(|| {
        Regex::new(r"(?i),|\b(?:while|whereas|but|and|with)\b").expect("static regex")
    });
    if from >= to {
        return None;
    }
    BREAK
        .find_iter(&text[from..to])
        .last()
        .map(|m| from + m.end())
}

/// Where what the robot decides begins after a claim (`so I should turn left`): the
/// clause ends there, so the decision's words are not read as the claim's region.
fn decision_cut(text: &str, from: usize, to: usize) -> usize {
    static DECIDE: LazyLock<Regex> = LazyLock::new(|| {
        Regex::new(
            r"(?i)\b(?:so|therefore|thus|hence|then|I should|I will|I'll|I need|I must|I can|let me|we should|the robot should)\b",
        )
        .expect("static regex")
    });
    if from >= to {
        return to;
    }
    DECIDE
        .find(&text[from..to])
        .map_or(to, |m| from + m.start())
}

/// Nouns that name things in A2A scenes, singular; plurals (`-s`, `-es`) are matched too.
pub(crate) const OBJECT_NOUNS: &[&str] = &[
    "person",
    "people",
    "man",
    "woman",
    "farmer",
    "worker",
    "gardener",
    "human",
    "figure",
    "villager",
    "hiker",
    "pedestrian",
    "box",
    "crate",
    "container",
    "bin",
    "tank",
    "barrel",
    "post",
    "pole",
    "sign",
    "signpost",
    "marker",
    "stake",
    "plant",
    "crop",
    "corn",
    "seedling",
    "stalk",
    "leaf",
    "leaves",
    "foliage",
    "vegetation",
    "tree",
    "trunk",
    "branch",
    "conifer",
    "pine",
    "bush",
    "shrub",
    "hedge",
    "rock",
    "stone",
    "boulder",
    "stump",
    "log",
    "fence",
    "railing",
    "wall",
    "house",
    "building",
    "barn",
    "shed",
    "door",
    "greenhouse",
    "frame",
    "pillar",
    "table",
    "bench",
    "bed",
    "planter",
    "pot",
    "flower",
    "path",
    "track",
    "trail",
    "road",
    "aisle",
    "lane",
    "ground",
    "soil",
    "floor",
    "grass",
    "hill",
    "mountain",
    "slope",
    "sky",
    "obstacle",
    "target",
    "destination",
    "goal",
    "cart",
    "wheelbarrow",
    "bucket",
    "well",
    "statue",
    "car",
    "tractor",
];

/// Words that stand between an article and a noun without being adjectives of it.
const NOT_ADJECTIVES: &[&str] = &[
    "is",
    "are",
    "at",
    "of",
    "to",
    "in",
    "on",
    "from",
    "by",
    "as",
    "and",
    "or",
    "which",
    "that",
    "be",
    "with",
    "about",
    "approximately",
    "around",
    "meters",
    "metres",
    "m",
];

/// The object noun phrase of a clause nearest to the claim's value.
fn find_object(
    text: &str,
    clause: Range<usize>,
    value: Range<usize>,
    extra: &[String],
) -> Option<NamedObject> {
    static WORD: LazyLock<Regex> =
        LazyLock::new(|| Regex::new(r"[A-Za-z][A-Za-z'-]*").expect("static regex"));
    let words: Vec<(Range<usize>, String)> = WORD
        .find_iter(&text[clause.clone()])
        .map(|m| {
            (
                clause.start + m.start()..clause.start + m.end(),
                m.as_str().to_ascii_lowercase(),
            )
        })
        .collect();
    let known = |w: &str| -> Option<String> {
        let forms = [
            Some(w),
            w.strip_suffix("es"),
            w.strip_suffix('s'),
            (w == "leaves").then_some("leaf"),
            (w == "people").then_some("person"),
        ];
        forms.into_iter().flatten().find_map(|f| {
            (OBJECT_NOUNS.contains(&f) || extra.iter().any(|e| e == f)).then(|| f.to_string())
        })
    };
    let mut best: Option<(usize, usize, String)> = None;
    for (i, (r, w)) in words.iter().enumerate() {
        if r.start < value.end && value.start < r.end {
            continue;
        }
        let Some(noun) = known(w) else { continue };
        // A compound's head is its last noun: "the box plant pot" names the pot.
        if words
            .get(i + 1)
            .is_some_and(|(r2, w2)| r2.start == r.end + 1 && known(w2).is_some())
        {
            continue;
        }
        let gap = if r.end <= value.start {
            value.start - r.end
        } else {
            r.start - value.end + 1
        };
        if best.as_ref().is_none_or(|(g, _, _)| gap < *g) {
            best = Some((gap, i, noun));
        }
    }
    let (_, i, noun) = best?;
    let mut start = words[i].0.start;
    for j in (i.saturating_sub(4)..i).rev() {
        let w = words[j].1.as_str();
        if matches!(w, "the" | "a" | "an" | "this" | "that" | "my") {
            start = words[j].0.start;
            break;
        }
        if NOT_ADJECTIVES.contains(&w) {
            break;
        }
    }
    let span = start..words[i].0.end;
    Some(NamedObject {
        text: text[span.clone()].to_string(),
        noun,
        span,
    })
}
