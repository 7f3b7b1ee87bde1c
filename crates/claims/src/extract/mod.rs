//! Depth claims in a thought: the numbers that state a depth ([`values`], [`table`]), each
//! with the region words and the object noun phrase the thought attaches to it.
//!
//! Each claim's own context is its clause: the sentence it is in, cut where the next
//! claim's clause begins and before what follows a connective ("so", "which means",
//! "therefore"), so a region or an object belongs to the number it is written beside. When
//! the clause names no object, the thought's discourse is followed: the subject after the
//! connective ("0.44 m, so the person ahead is very close"), or of the next sentence when it
//! refers back ("… 0.54 m. This means the stump is within reach."). A phrase the text
//! denies the value to ("the tank is not at 0.54 m", "this does not mean the hut is that
//! close") is never the claim's object; a correction that follows ("that value is the
//! track") is.
//!
//! English only. Regions: see [`super::region::find_region`]; objects: nouns of
//! the label map's classes and their synonyms (`classes::class_of`),
//! `nouns::OBJECT_NOUNS`, or the caller's extra words (an instruction's target).

mod clause;
mod nouns;
mod object;
mod table;
pub(crate) mod values;

use std::ops::Range;
use std::sync::LazyLock;

use regex::Regex;

pub use values::Basis;

use super::region::{NamedRegion, find_region};

/// An open interval's side: `less than 1 m` or `more than 5 m`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Bound {
    /// Up to the value (`less than`, `under`, `within`).
    Below,
    /// From the value on (`more than`, `over`, `at least`).
    Above,
}

/// A claimed depth: one value (`lo == hi`), a range, or a bound, in metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Claimed {
    /// The low end (metres; 0 for a bound below).
    pub lo: f64,
    /// The high end (metres; infinite for a bound above).
    pub hi: f64,
    /// Decimals of the metres written (`1.1 m` → 1, `44 cm` → 2, `four metres` → 0): a
    /// value written with fewer decimals than the matrix printed is a rounded one.
    pub decimals: u8,
    /// An interval open on one side.
    pub bound: Option<Bound>,
}

impl Claimed {
    /// One value written with `decimals` decimals.
    pub fn point(v: f64, decimals: u8) -> Claimed {
        Claimed {
            lo: v,
            hi: v,
            decimals,
            bound: None,
        }
    }

    /// True for a range such as `1.2 to 1.5 m`, or a bound.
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

    /// The value the claim is closest to being: the value, a range's high end, a bound's
    /// limit.
    pub(crate) fn limit(&self) -> f64 {
        match self.bound {
            Some(Bound::Above) => self.lo,
            _ => self.hi,
        }
    }

    /// `0.44 m`, `1.27–1.49 m`, `< 1 m`, `> 5 m`.
    pub fn describe(&self) -> String {
        match self.bound {
            Some(Bound::Below) => format!("< {} m", trim(self.hi)),
            Some(Bound::Above) => format!("> {} m", trim(self.lo)),
            None if self.is_range() => format!("{}–{} m", trim(self.lo), trim(self.hi)),
            None => format!("{} m", trim(self.lo)),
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
    /// No unit: a value the text calls a depth (`depth value of 0.44`) or that the matrix
    /// printed, read as the matrix's own units.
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

    /// Decimals of metres that one written digit of the unit stands for.
    fn extra_decimals(self) -> u8 {
        match self {
            Unit::Centimetres => 2,
            Unit::Millimetres => 3,
            Unit::Metres | Unit::Matrix => 0,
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

/// Where the claim's object was read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Attribution {
    /// No object is named for it.
    None,
    /// In the claim's own clause.
    Clause,
    /// After a connective that follows it ("so", "which means").
    Connective,
    /// In the next sentence, which refers back to it ("This means …").
    NextSentence,
    /// In a correction after a denial ("… not at 0.54 m; that value is the track").
    Correction,
    /// In the other cells of its table row.
    TableRow,
    /// In the list items right above its line.
    ListAbove,
    /// In the sentence before, which the claim refers back to ("Its region …").
    SentenceBefore,
}

impl Attribution {
    pub fn describe(self) -> &'static str {
        match self {
            Attribution::None => "no object named",
            Attribution::Clause => "in its own clause",
            Attribution::Connective => "after the connective that follows it",
            Attribution::NextSentence => "in the next sentence, which refers back to it",
            Attribution::Correction => "in the correction after a denial",
            Attribution::TableRow => "in its table row",
            Attribution::ListAbove => "in the list items above it",
            Attribution::SentenceBefore => "in the sentence before, which it refers back to",
        }
    }
}

/// One depth claim found in a thought.
#[derive(Debug, Clone, PartialEq)]
pub struct Claim {
    /// Byte span of the value with its unit (`approximately 0.44 meters`).
    pub span: Range<usize>,
    /// Byte span of the clause the claim was read from.
    pub clause: Range<usize>,
    /// The value, range or bound, metres.
    pub value: Claimed,
    /// The unit as written.
    pub unit: Unit,
    /// Why the number was read as a depth.
    pub basis: Basis,
    /// Hedged (`approximately`, `about`, `~`): noted, not used to widen the match.
    pub hedged: bool,
    /// The region the thought names for it, if any.
    pub region: Option<NamedRegion>,
    /// The object the thought names for it, if any.
    pub object: Option<NamedObject>,
    /// Where the object was read.
    pub attribution: Attribution,
    /// An object the thought denies the value to ("the tank is not at 0.54 m"): correct
    /// reasoning, never checked as the claim's object.
    pub denied: Option<NamedObject>,
}

/// A table claim's row and the row's other cells.
type RowContext = (Range<usize>, Vec<Range<usize>>);

static HEDGE: LazyLock<Regex> = LazyLock::new(|| {
    Regex::new(
        r"(?i)(?:approximately|approx\.?|about|around|roughly|nearly|almost|close to|~|≈)\s*(?:\*\*|__|\*|_)?\s*$",
    )
    .expect("static regex")
});

/// True when `text` may hold a depth claim once the matrix is known: a value it states
/// without the matrix, or a decimal the matrix might print. The finder reads no depth for a
/// thought without one. Only the values are looked for, not what they are about: the
/// analysis that follows does that once.
pub fn may_claim(text: &str) -> bool {
    let mut taken = values::Taken::default();
    values::DECIMAL.is_match(text)
        || !table::mentions(text, &mut taken).is_empty()
        || !values::mentions(text, None, &mut taken).is_empty()
}

/// Finds every depth claim in `text`. `extra_nouns` are words that name objects besides the
/// usual nouns (e.g. the instruction's target words), lower case. Without the matrix, a
/// unitless decimal counts only after the word depth or a direction; see [`extract_in`].
pub fn extract(text: &str, extra_nouns: &[String]) -> Vec<Claim> {
    extract_in(text, extra_nouns, None)
}

/// [`extract`] knowing the matrix the model was sent (`values[row][col]` as printed): a
/// decimal it printed is a claim without a unit too.
pub fn extract_in(text: &str, extra_nouns: &[String], matrix: Option<&[Vec<f64>]>) -> Vec<Claim> {
    let mut taken = values::Taken::default();
    let rows = table::mentions(text, &mut taken);
    let printed = matrix.map(values::printed_keys);
    let mut all: Vec<(values::Mention, Option<RowContext>)> = rows
        .into_iter()
        .map(|t| (t.mention, Some((t.row, t.context))))
        .collect();
    all.extend(
        values::mentions(text, printed.as_ref(), &mut taken)
            .into_iter()
            .map(|m| (m, None)),
    );
    all.sort_by_key(|(m, _)| m.span.start);
    let spans: Vec<Range<usize>> = all.iter().map(|(m, _)| m.span.clone()).collect();
    let sentences = clause::sentences(text);
    let mut claims = Vec::with_capacity(all.len());
    for (i, (m, row)) in all.into_iter().enumerate() {
        let span = m.span.clone();
        let own = clause::own(text, &sentences, &spans, i);
        let hedge_from = own.start.min(span.start);
        let hedge = HEDGE.find(&text[hedge_from..span.start]);
        let span_start = hedge.map_or(span.start, |h| hedge_from + h.start());
        let a = match row {
            Some((row, context)) => clause::attach_in_row(text, &row, &context, &span, extra_nouns),
            None => clause::attach(text, &sentences, &spans, i, own, extra_nouns),
        };
        claims.push(Claim {
            span: span_start..span.end,
            clause: a.clause.start.min(span_start)..a.clause.end.max(span.end),
            value: m.value,
            unit: m.unit,
            basis: m.basis,
            hedged: hedge.is_some(),
            region: find_region(text, &a.region_spans, span.clone()),
            object: a.object,
            attribution: a.attribution,
            denied: a.denied,
        });
    }
    restated(text, &mut claims);
    claims
}

/// A value restated in brackets right after a claim ("1.84 meters (184 cm)", "around 2 m
/// (the matrix shows 1.84)") is about what that claim is about.
fn restated(text: &str, claims: &mut [Claim]) {
    static OPEN: LazyLock<Regex> =
        LazyLock::new(|| Regex::new(r"^\s*[(\[][^()\[\]\n]{0,40}$").expect("static regex"));
    for i in 1..claims.len() {
        let (prev, this) = (&claims[i - 1], &claims[i]);
        let (Some(gap), Some(after)) = (
            text.get(prev.span.end..this.span.start),
            text.get(this.span.end..),
        ) else {
            continue;
        };
        let closes = after.trim_start().starts_with([')', ']']);
        if closes && OPEN.is_match(gap) && this.object.is_none() {
            let (object, region, attribution) =
                (prev.object.clone(), prev.region.clone(), prev.attribution);
            let c = &mut claims[i];
            c.object = object;
            c.region = c.region.take().or(region);
            c.attribution = attribution;
        }
    }
}

#[cfg(test)]
mod tests;
