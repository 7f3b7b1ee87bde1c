//! The frame truth of synthetic episodes: the label map (`synth::labels`) and the exact
//! depth of the step's frame, reduced to what the claims need: the object at each matrix
//! cell's sampled pixel, and each visible object's nearest depth.

use ndarray::Array2;

use super::truth::{FrameTruth, TrueObject};
use agrivln_depth::matrix::sample_positions;
use agrivln_synth::class::{ObjectClass, TARGET};

/// Builds the frame truth from a label map and the depth it lines up with; `target` names
/// the instruction's destination.
pub fn build(
    labels: &Array2<u8>,
    depth: &Array2<f32>,
    rows: usize,
    cols: usize,
    target: &str,
) -> FrameTruth {
    let mut nearest = [f32::INFINITY; 256];
    for (&l, &d) in labels.iter().zip(depth.iter()) {
        let n = &mut nearest[usize::from(l)];
        *n = n.min(d);
    }
    let codes: Vec<u8> = (0..=255u8)
        .filter(|&c| nearest[usize::from(c)].is_finite())
        .collect();
    let objects: Vec<TrueObject> = codes
        .iter()
        .map(|&c| {
            let class = ObjectClass::from_code(c)
                .unwrap_or_default()
                .name()
                .to_string();
            let is_target = c & TARGET != 0;
            TrueObject {
                name: if is_target {
                    target.to_string()
                } else {
                    class.clone()
                },
                class,
                target: is_target,
                nearest: Some(f64::from(nearest[usize::from(c)])),
                marked_by: None,
            }
        })
        .collect();
    let (h, w) = labels.dim();
    let xs = sample_positions(w, cols, w);
    let ys = sample_positions(w, cols, h);
    let cells = ys
        .iter()
        .take(rows)
        .map(|&y| {
            xs.iter()
                .map(|&x| {
                    let code = labels[[y, x]];
                    codes.iter().position(|&c| c == code).unwrap_or(0) as u32
                })
                .collect()
        })
        .collect();
    FrameTruth { cells, objects }
}
