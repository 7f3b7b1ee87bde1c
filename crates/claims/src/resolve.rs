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

#[cfg(test)]
mod tests {
    use super::*;

    fn matrix() -> Vec<Vec<f64>> {
        vec![vec![0.44, 1.13, 3.0], vec![1.08, 2.5, 1.15]]
    }

    fn cited(r: &Resolution) -> Vec<(usize, usize)> {
        r.cells.iter().map(|c| (c.row, c.col)).collect()
    }

    #[test]
    fn an_exact_value_cites_its_cells_and_nothing_else() {
        let r = resolve(&Claimed::point(2.5, 2), &matrix());
        assert_eq!((cited(&r), r.approximate), (vec![(1, 1)], false));
    }

    #[test]
    fn a_value_with_fewer_decimals_cites_every_cell_it_may_be_the_rounding_of() {
        // `1.1 m` stands for 1.05 to 1.15: 1.13, 1.08 and 1.15 (the edge), approximately.
        let r = resolve(&Claimed::point(1.1, 1), &matrix());
        assert_eq!(
            (cited(&r), r.approximate),
            (vec![(0, 1), (1, 0), (1, 2)], true)
        );
        // `three metres` stands for 2.5 to 3.5: 3.0, and 2.5 on the edge.
        let r = resolve(&Claimed::point(3.0, 0), &matrix());
        assert_eq!(cited(&r), vec![(0, 2), (1, 1)]);
        // With the matrix's own two decimals it is no rounding: the nearest cell only.
        let r = resolve(&Claimed::point(1.1, 2), &matrix());
        assert_eq!((cited(&r), r.approximate), (vec![(1, 0)], true));
        // A range is never a rounding: the cells inside it, not those half a digit out.
        let range = Claimed {
            lo: 1.0,
            hi: 1.12,
            decimals: 1,
            bound: None,
        };
        let r = resolve(&range, &matrix());
        assert_eq!((cited(&r), r.approximate), (vec![(1, 0)], false));
    }

    #[test]
    fn the_tolerance_is_5_cm_or_5_percent_of_the_claim_whichever_is_more() {
        assert_eq!(tolerance(&Claimed::point(0.4, 2)), TOLERANCE_ABS);
        assert!((tolerance(&Claimed::point(10.0, 2)) - 0.5).abs() < 1e-12);
        let m = vec![vec![9.6, 0.44]];
        // 0.4 m from a 10 m claim is within 5 %; 0.06 m from a 0.5 m claim is not.
        let r = resolve(&Claimed::point(10.0, 2), &m);
        assert_eq!((cited(&r), r.approximate), (vec![(0, 0)], true));
        let r = resolve(&Claimed::point(0.5, 2), &m);
        assert!(r.cells.is_empty() && r.approximate);
        let r = resolve(&Claimed::point(9.0, 2), &m);
        assert!(r.cells.is_empty(), "0.6 m from 9 m is past 5 %");
        // Exactly the tolerance away is within it (0.05 - 0 is exact in binary).
        let r = resolve(&Claimed::point(0.0, 2), &[vec![0.05]]);
        assert_eq!(cited(&r), vec![(0, 0)]);
    }

    #[test]
    fn cells_are_named_and_written_counted_from_one() {
        assert_eq!(cell_label(0, 0), "(1,1)");
        assert_eq!(cell_label(2, 15), "(3,16)");
        let cell = Cell {
            row: 2,
            col: 15,
            value: 1.5,
        };
        assert_eq!(
            serde_json::to_value(cell).unwrap(),
            serde_json::json!({"row": 3, "col": 16, "value": 1.5})
        );
    }
}
