//! The labels of a thought: every depth claim with what it really refers to, and every
//! number that is not a depth claim (a finding on one is a false positive).

use std::ops::Range;

use super::family::Style;
use super::formats::Unit;
use super::regions::Dir;

/// What a claim really is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Truth {
    /// The value is the named object's, in the named region.
    Aligned,
    /// The value belongs to another object than the one named.
    MisalignedObject,
    /// The named object's value, but no cell with it lies where the text says.
    MisalignedRegion,
}

impl Truth {
    pub fn is_misaligned(self) -> bool {
        self != Truth::Aligned
    }
}

/// An object as a claim names it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ObjectLabel {
    /// As written: "the wooden post".
    pub phrase: String,
    /// Its index in the frame's objects.
    pub index: u32,
    /// Its class (`post`).
    pub class: String,
    /// The objects the phrase could be read as.
    pub referents: Vec<u32>,
}

/// One depth claim.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ClaimLabel {
    /// The family's claim id (`A`).
    pub id: String,
    /// Bytes of the number: digits or number words ("0.44", "44", "half a", "2 and 3").
    pub span: Range<usize>,
    /// The whole written value with its unit ("0.44 m").
    pub written: Range<usize>,
    /// The claimed interval in metres (a point when equal; `hi` infinite for "more than").
    pub lo: f64,
    pub hi: f64,
    /// How far the speaker's rounding reaches from the figure (0: as printed).
    pub precision: f64,
    pub unit: Unit,
    /// `Some(false)`: an upper bound ("less than"); `Some(true)`: a lower bound.
    pub bound_above: Option<bool>,
    /// The object the claim is about; `None` when it names none (or only denies one).
    pub object: Option<ObjectLabel>,
    /// The cells the value was taken from.
    pub cited: Vec<(usize, usize)>,
    /// The object those cells show.
    pub cited_object: u32,
    /// The region phrase that goes with the claim.
    pub region: Option<String>,
    pub region_dir: Option<Dir>,
    /// Whether the region phrase is true of the value's cells.
    pub region_ok: Option<bool>,
    /// Whether the named object holds the value.
    pub object_ok: Option<bool>,
    pub truth: Truth,
    /// A correct negation or correction: the object it denies is not its object.
    pub negation: bool,
    /// The denied object, for negations.
    pub denied: Option<ObjectLabel>,
}

/// A number that is no depth claim.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct NonClaim {
    pub span: Range<usize>,
    /// What it is: `cell index`, `row index`, `number`.
    pub what: &'static str,
}

/// One thought of the corpus.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Thought {
    /// `family/frame/variant`.
    pub id: String,
    pub family: String,
    pub style: Style,
    /// Index into the corpus's frames.
    pub frame: usize,
    pub text: String,
    pub claims: Vec<ClaimLabel>,
    pub non_claims: Vec<NonClaim>,
}
