//! The finder's summary of one frame of a synthetic episode: the matrix its model was sent
//! (from the exact depth) and the frame truth (from the label map), kept beside the label
//! map in the ground-truth cache. Building it reads a whole depth map and a whole label map
//! and walks every pixel; reading it back is a few kilobytes, so a second pass over a run
//! (another `misalign`, the viewer, a figure) costs about what reading the run costs.

use agrivln_core::episode::TimeKey;
use agrivln_depth::MatrixSize;
use agrivln_synth::GroundTruth;

use super::FrameTruth;

/// Raised whenever what the summary holds is computed differently (the label classes, the
/// sampling, the truth's fields), so a summary of an older version is built again.
const VERSION: u32 = 1;

#[derive(serde::Serialize, serde::Deserialize)]
struct Summary {
    version: u32,
    matrix: Vec<Vec<f64>>,
    truth: FrameTruth,
}

fn name(size: MatrixSize) -> String {
    format!("claims-{}x{}.v{VERSION}.json", size.cols, size.rows)
}

/// The summary of frame `key` at matrix `size`, when one was kept and is whole.
pub(crate) fn read(
    gt: &GroundTruth,
    key: TimeKey,
    size: MatrixSize,
) -> Option<(Vec<Vec<f64>>, FrameTruth)> {
    let bytes = gt.derived(key, &name(size))?;
    let s: Summary = serde_json::from_slice(&bytes).ok()?;
    let shaped = s.matrix.len() == size.rows
        && s.matrix.iter().all(|r| r.len() == size.cols)
        && s.truth.cells.len() == size.rows
        && s.truth.cells.iter().all(|r| r.len() == size.cols)
        && s.truth
            .cells
            .iter()
            .flatten()
            .all(|&o| (o as usize) < s.truth.objects.len());
    (s.version == VERSION && shaped).then_some((s.matrix, s.truth))
}

/// Keeps the summary of frame `key`.
pub(crate) fn keep(
    gt: &GroundTruth,
    key: TimeKey,
    size: MatrixSize,
    matrix: &[Vec<f64>],
    truth: &FrameTruth,
) {
    let s = Summary {
        version: VERSION,
        matrix: matrix.to_vec(),
        truth: truth.clone(),
    };
    if let Ok(bytes) = serde_json::to_vec(&s) {
        gt.keep_derived(key, &name(size), &bytes);
    }
}
