//! The misalignment finder's core: depth claims in a thought, resolved against the matrix
//! the model was sent, with verdicts (and, on synthetic episodes, the objects really there).
//!
//! [`analyse`] is a pure function of the thought, the printed matrix and an optional frame
//! truth; its time is linear in the thought's length (`cargo bench --bench claims`,
//! docs/misalignment.md), so a viewer can run it once per episode load.
//! One idea per file: [`extract`] (claims, regions, objects in text), [`region`] (the 3×3
//! partition and "ahead"), [`resolve`] (cells and tolerance), [`verdict`], [`truth`]
//! (label maps), [`finder`] (a whole run from disk) and [`report`] (summaries and cases).

pub mod cases;
mod classes;
pub mod explain;
pub mod extract;
pub mod finder;
mod frame_summary;
pub mod frames;
pub mod grounding;
pub mod labels;
pub mod marks;
pub mod region;
pub mod report;
pub mod resolve;
pub mod source;
pub mod sparse;
pub mod truth;
pub mod verdict;

pub use extract::{
    Attribution, Basis, Bound, Claim, Claimed, NamedObject, Unit, extract, extract_in, may_claim,
};
pub use region::{Band, Base, CellRef, NamedRegion, Region};
pub use resolve::{Cell, Resolution, TOLERANCE_ABS, TOLERANCE_REL, cell_label, resolve};
pub use truth::{FrameTruth, TrueObject, TruthCheck};
pub use verdict::{Severity, Verdict};

/// One claim with everything the finder knows about it.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    /// The claim as read from the text (spans, value, named region and object).
    pub claim: Claim,
    /// The cited cells; those in the named region when the region holds some of them.
    pub cells: Vec<Cell>,
    /// Every cell that matched the value, before narrowing to the named region.
    pub matched: Vec<Cell>,
    /// No cell held the value exactly: these hold the nearest value within the tolerance.
    pub approximate: bool,
    /// The 3×3 regions of the matched cells.
    pub regions: Vec<Region>,
    /// What the label map says (synthetic episodes).
    pub truth: Option<TruthCheck>,
    pub verdict: Verdict,
}

/// Finds, resolves and judges every depth claim of `text` against `matrix`
/// (`values[row][col]` exactly as the prompt printed them), with the frame's ground truth
/// when there is one.
pub fn analyse(text: &str, matrix: &[Vec<f64>], truth: Option<&FrameTruth>) -> Vec<Finding> {
    let extra = truth.map(FrameTruth::name_words).unwrap_or_default();
    analyse_claims(extract_in(text, &extra, Some(matrix)), matrix, truth)
}

/// [`analyse`] of claims already extracted (with the truth's name words, where there is a
/// truth, so that its objects are found).
pub(crate) fn analyse_claims(
    claims: Vec<Claim>,
    matrix: &[Vec<f64>],
    truth: Option<&FrameTruth>,
) -> Vec<Finding> {
    let rows = matrix.len();
    let cols = matrix.first().map_or(0, Vec::len);
    claims
        .into_iter()
        .map(|claim| {
            let r = resolve(&claim.value, matrix);
            let rc: Vec<(usize, usize)> = r.cells.iter().map(|c| (c.row, c.col)).collect();
            let regions = region::regions_of(&rc, rows, cols);
            let inside: Vec<Cell> = match &claim.region {
                Some(n) => r
                    .cells
                    .iter()
                    .copied()
                    .filter(|c| n.contains(c.row, c.col, rows, cols))
                    .collect(),
                None => Vec::new(),
            };
            let cells = if inside.is_empty() {
                r.cells.clone()
            } else {
                inside.clone()
            };
            let truth = truth.map(|t| {
                let at: Vec<(usize, usize)> = cells.iter().map(|c| (c.row, c.col)).collect();
                truth::check(
                    t,
                    claim.object.as_ref().map(|o| o.noun.as_str()),
                    &at,
                    &claim.value,
                )
            });
            let verdict = verdict::decide(
                !r.cells.is_empty(),
                claim.region.is_some(),
                !inside.is_empty(),
                &regions,
                truth.as_ref().and_then(|t| t.object_match),
            );
            Finding {
                claim,
                cells,
                matched: r.cells,
                approximate: r.approximate,
                regions,
                truth,
                verdict,
            }
        })
        .collect()
}
