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

/// How much a verdict should catch the eye: the one rule the viewer's theme colours and the
/// figures' print colours both follow, so a verdict reads the same on screen and on paper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Severity {
    /// Nothing to see: consistent.
    Fine,
    /// Could not be checked: unresolved.
    Unchecked,
    /// Could not be pinned down: ambiguous.
    Doubtful,
    /// A region mismatch.
    Wrong,
    /// An object mismatch, the paper's failure.
    Worst,
}

impl Verdict {
    /// Its [`Severity`].
    pub fn severity(self) -> Severity {
        match self {
            Verdict::Consistent => Severity::Fine,
            Verdict::Unresolved => Severity::Unchecked,
            Verdict::Ambiguous => Severity::Doubtful,
            Verdict::RegionMismatch => Severity::Wrong,
            Verdict::ObjectMismatch => Severity::Worst,
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Distinct regions of a 9×16 matrix, one cell each (rows 0, 4, 8 × columns 0, 8, 15).
    fn regions(n: usize) -> Vec<Region> {
        let mut out: Vec<Region> = Vec::new();
        for row in [0, 4, 8] {
            for col in [0, 8, 15] {
                let r = Region::of_cell(row, col, 9, 16);
                if !out.contains(&r) {
                    out.push(r);
                }
            }
        }
        out.truncate(n);
        assert_eq!(out.len(), n);
        out
    }

    #[test]
    fn each_verdict_has_its_own_severity_and_mismatches_are_the_worst() {
        let mut seen: Vec<Severity> = Verdict::ALL.iter().map(|v| v.severity()).collect();
        seen.sort();
        seen.dedup();
        assert_eq!(seen.len(), Verdict::ALL.len());
        for v in Verdict::ALL {
            assert_eq!(v.is_mismatch(), v.severity() >= Severity::Wrong, "{v:?}");
        }
        assert!(Verdict::ObjectMismatch.severity() > Verdict::RegionMismatch.severity());
    }

    #[test]
    fn a_verdict_reads_the_same_in_tables_and_json() {
        // Tables and the viewer print `name`, the JSON report the serde name: one word for
        // one verdict, spaces for underscores.
        for v in Verdict::ALL {
            let json = serde_json::to_value(v).unwrap();
            assert_eq!(v.name(), json.as_str().unwrap().replace('_', " "), "{v:?}");
        }
    }

    #[test]
    fn a_value_in_five_regions_or_more_is_ambiguous_and_in_four_is_not() {
        let at = |n| decide(true, false, false, &regions(n), None);
        assert_eq!(at(4), Verdict::Consistent);
        assert_eq!(at(5), Verdict::Ambiguous);
        assert_eq!(at(9), Verdict::Ambiguous);
        // Something in the clause narrows it: a named region, or the object's truth.
        assert_eq!(
            decide(true, true, true, &regions(9), None),
            Verdict::Consistent
        );
        assert_eq!(
            decide(true, false, false, &regions(9), Some(true)),
            Verdict::Consistent
        );
        assert_eq!(
            decide(true, true, false, &regions(2), None),
            Verdict::RegionMismatch
        );
        assert_eq!(
            decide(true, true, true, &regions(2), Some(false)),
            Verdict::ObjectMismatch
        );
        assert_eq!(
            decide(false, true, true, &[], Some(false)),
            Verdict::Unresolved
        );
    }
}
