//! The verdict on one claim, from what it names and what its cells show.

use super::region::Region;

/// How many of the nine 3×3 regions the cited cells may cover before the value is said to
/// occur all over the matrix (more than half of them).
pub(crate) const AMBIGUOUS_REGIONS: usize = 5;

/// What a claim amounts to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The ground truth: the named object is in view, and no cited cell shows it.
    ObjectMismatch,
    /// The named region and the cited cells' regions are disjoint.
    RegionMismatch,
    /// The value occurs all over the matrix and nothing in the clause narrows it.
    Ambiguous,
    /// No cell holds the value, not even within the tolerance.
    Unresolved,
    /// The cells are where the clause says (or it says nothing they could contradict).
    Consistent,
}

impl Verdict {
    /// Every verdict, in report order.
    pub const ALL: [Verdict; 5] = [
        Verdict::Consistent,
        Verdict::RegionMismatch,
        Verdict::ObjectMismatch,
        Verdict::Ambiguous,
        Verdict::Unresolved,
    ];

    /// `region mismatch`.
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Consistent => "consistent",
            Verdict::RegionMismatch => "region mismatch",
            Verdict::ObjectMismatch => "object mismatch",
            Verdict::Ambiguous => "ambiguous",
            Verdict::Unresolved => "unresolved",
        }
    }

    /// A mismatch of either kind: what the finder is for.
    pub fn is_mismatch(self) -> bool {
        matches!(self, Verdict::RegionMismatch | Verdict::ObjectMismatch)
    }
}

/// Decides: unresolved without cells; then the object (truth), the region, the spread.
pub fn decide(
    has_cells: bool,
    region_named: bool,
    region_hit: bool,
    regions: &[Region],
    object_match: Option<bool>,
) -> Verdict {
    if !has_cells {
        Verdict::Unresolved
    } else if object_match == Some(false) {
        Verdict::ObjectMismatch
    } else if region_named && !region_hit {
        Verdict::RegionMismatch
    } else if !region_named && object_match.is_none() && regions.len() >= AMBIGUOUS_REGIONS {
        Verdict::Ambiguous
    } else {
        Verdict::Consistent
    }
}
