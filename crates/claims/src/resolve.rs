//! Which cells of the matrix the model was sent a claim points at.
//!
//! A cell matches when its printed value (the matrix is already rounded as the prompt
//! prints it) equals the claimed value, or lies in the claimed range. When no cell matches
//! exactly, the cells holding the nearest value are taken if that value is within
//! [`tolerance`] of the claim, and the match is marked approximate: models round (`about
//! 0.4 m` for 0.44) and convert units (`44 cm`). A value written with fewer decimals than
//! the matrix prints (`~1.1 m`) matches every cell it may be the rounding of, so the named
//! region, not the first exact match elsewhere, decides which of them it cites.

use super::extract::Claimed;

/// Absolute part of the tolerance for approximate matches, metres.
pub const TOLERANCE_ABS: f64 = 0.05;

/// Relative part of the tolerance: a share of the claimed value.
pub const TOLERANCE_REL: f64 = 0.05;

/// Printed values are 2-decimal numbers; this absorbs the binary error of `44 × 0.01`.
const EXACT_EPS: f64 = 1e-9;

/// How far a value may be from a claim and still be cited approximately:
/// `max(0.05 m, 5 % of the claim)`.
pub(crate) fn tolerance(c: &Claimed) -> f64 {
    f64::max(TOLERANCE_ABS, TOLERANCE_REL * c.limit().abs())
}

/// How every output names a cell (the viewer, the tables, the JSON, the figures): row
/// first, both counted from 1 as people count them.
pub fn cell_label(row: usize, col: usize) -> String {
    format!("({},{})", row + 1, col + 1)
}

/// A cited cell of the matrix. Serialized as `{"row", "col", "value"}` counted from 1, as
/// [`cell_label`] writes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    /// Row, from the top, 0-based.
    pub row: usize,
    /// Column, from the left, 0-based.
    pub col: usize,
    /// The value as the prompt printed it.
    pub value: f64,
}

impl serde::Serialize for Cell {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut st = s.serialize_struct("Cell", 3)?;
        st.serialize_field("row", &(self.row + 1))?;
        st.serialize_field("col", &(self.col + 1))?;
        st.serialize_field("value", &self.value)?;
        st.end()
    }
}

/// The cells a claim cites.
#[derive(Debug, Clone, PartialEq)]
pub struct Resolution {
    /// In row-major order; empty when nothing matches within the tolerance.
    pub cells: Vec<Cell>,
    /// No cell matched exactly; these hold the nearest value.
    pub approximate: bool,
}

/// How far from a value written with fewer decimals than the matrix prints a cell may be
/// and still be what was rounded: half a unit of the last digit written (`1.1` stands for
/// 1.05 to 1.15, `one metre` for 0.5 to 1.5).
pub(crate) fn rounding(c: &Claimed) -> Option<f64> {
    if c.is_range() || c.bound.is_some() {
        return None;
    }
    match c.decimals {
        0 => Some(0.5 + EXACT_EPS),
        1 => Some(0.05 + EXACT_EPS),
        _ => None,
    }
}

/// Resolves `claimed` against `matrix` (`values[row][col]`, as printed): the cells holding
/// it exactly (or, for a rounded value, every cell it may be the rounding of), else the
/// nearest within the tolerance.
pub fn resolve(claimed: &Claimed, matrix: &[Vec<f64>]) -> Resolution {
    let all = || {
        matrix.iter().enumerate().flat_map(|(r, row)| {
            row.iter()
                .enumerate()
                .filter(|(_, v)| v.is_finite())
                .map(move |(c, &v)| Cell {
                    row: r,
                    col: c,
                    value: v,
                })
        })
    };
    let within = rounding(claimed).unwrap_or(EXACT_EPS);
    let cells: Vec<Cell> = all()
        .filter(|c| claimed.distance_to(c.value) <= within)
        .collect();
    if !cells.is_empty() {
        let approximate = cells
            .iter()
            .any(|c| claimed.distance_to(c.value) > EXACT_EPS);
        return Resolution { cells, approximate };
    }
    let nearest = all()
        .map(|c| claimed.distance_to(c.value))
        .fold(f64::INFINITY, f64::min);
    if nearest > tolerance(claimed) {
        return Resolution {
            cells: Vec::new(),
            approximate: true,
        };
    }
    Resolution {
        cells: all()
            .filter(|c| claimed.distance_to(c.value) <= nearest + EXACT_EPS)
            .collect(),
        approximate: true,
    }
}
