//! How far a misaligned claim keeps from the named object: its value, read with the
//! speaker's rounding and a margin, must miss everything the object shows — its cells and
//! its nearest pixel — so that no reasonable reading of the text makes it true.

use super::formats::Written;
use super::frames::Frame;

/// Values at or beyond this are sky or haze; no thought cites them.
pub const FAR: f64 = 60.0;

/// The margin kept around a value of `x` metres.
pub fn margin(x: f64) -> f64 {
    if x.is_finite() {
        (0.08 * x).max(0.1)
    } else {
        0.1
    }
}

/// The interval a written value could be read as, with its rounding and the margin.
pub fn reach(w: &Written) -> (f64, f64) {
    let hi = if w.hi.is_finite() {
        w.hi + w.precision + margin(w.hi)
    } else {
        f64::INFINITY
    };
    (w.lo - w.precision - margin(w.lo), hi)
}

/// True when a written value misses the span `hull` of the named objects' values.
pub fn clear_of(w: &Written, hull: Option<(f64, f64)>) -> bool {
    match hull {
        None => true,
        Some((lo, hi)) => {
            let (a, b) = reach(w);
            b < lo || a > hi
        }
    }
}

/// The smallest and largest value the objects show: their cells, and their nearest pixel
/// (which a cell may miss). `None` for no objects.
pub fn hull(frame: &Frame, objects: &[u32]) -> Option<(f64, f64)> {
    objects
        .iter()
        .map(|&i| hull_of(frame, i))
        .reduce(|a, b| (a.0.min(b.0), a.1.max(b.1)))
}

/// [`hull`] of one object.
pub fn hull_of(frame: &Frame, i: u32) -> (f64, f64) {
    let values = frame.cells[i as usize].iter().map(|&p| frame.value(p));
    let near = frame.truth.objects[i as usize]
        .nearest
        .unwrap_or(f64::INFINITY);
    let lo = values.clone().fold(near, f64::min);
    let hi = values.fold(f64::NEG_INFINITY, f64::max);
    (lo, hi.max(lo))
}
