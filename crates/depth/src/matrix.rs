//! The depth matrix (docs/a2a-format.md, "Depth folders"): the depth sampled on a coarse grid,
//! rounded to 2 decimals, and its prompt text.
//!
//! The reference derives one pixel step from the width, `s = W / columns`, and uses it in
//! both directions: x and y run from `int(s/2)` in steps of `int(s)` while `< W` (`< H`).
//! For 640×360 that gives exactly 16×9, 32×18 and 64×36.

use std::fmt;
use std::str::FromStr;

use ndarray::Array2;

use super::npy::DepthArray;
use agrivln_core::pyfloat;

/// A matrix size `COLSxROWS`, e.g. `16x9`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MatrixSize {
    /// Columns (samples across).
    pub cols: usize,
    /// Rows (samples down).
    pub rows: usize,
}

impl MatrixSize {
    /// The paper's default, 16×9 (ratio 40 on 640×360).
    pub const DEFAULT: MatrixSize = MatrixSize { cols: 16, rows: 9 };
}

impl Default for MatrixSize {
    fn default() -> Self {
        MatrixSize::DEFAULT
    }
}

impl fmt::Display for MatrixSize {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}x{}", self.cols, self.rows)
    }
}

impl FromStr for MatrixSize {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || {
            format!("{s:?} is not a matrix size: expected COLSxROWS such as 16x9, 32x18 or 64x36")
        };
        let (c, r) = s.split_once(['x', 'X', '×']).ok_or_else(bad)?;
        let cols = c.trim().parse().map_err(|_| bad())?;
        let rows = r.trim().parse().map_err(|_| bad())?;
        if cols == 0 || rows == 0 {
            return Err(bad());
        }
        Ok(MatrixSize { cols, rows })
    }
}

/// Why a depth array cannot be sampled at the requested size.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MatrixError {
    /// More columns than pixels.
    #[error(
        "cannot sample {cols} columns from a depth array only {width} pixels wide: use depth of 360×640 (or a smaller matrix size)"
    )]
    TooManyColumns {
        /// Requested columns.
        cols: usize,
        /// Depth width.
        width: usize,
    },
    /// The reference's grid for this size and array is not `cols × rows`.
    #[error(
        "a {height}×{width} depth sampled for {cols}x{rows} gives {got_cols}x{got_rows} with the reference's grid (step int({width}/{cols}) = {step} px in both directions); use 16x9, 32x18 or 64x36 on 360×640 depth"
    )]
    Shape {
        /// Requested columns.
        cols: usize,
        /// Requested rows.
        rows: usize,
        /// Columns the grid gives.
        got_cols: usize,
        /// Rows the grid gives.
        got_rows: usize,
        /// Depth height.
        height: usize,
        /// Depth width.
        width: usize,
        /// The pixel step.
        step: usize,
    },
}

/// Sampled depth values, `values[row][col]`, each already rounded as Python's `round(v, 2)`.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthMatrix {
    /// Rows of rounded values, top to bottom.
    pub values: Vec<Vec<f64>>,
}

/// The pixel coordinates the reference samples along an axis of `len` pixels.
pub fn sample_positions(width: usize, cols: usize, len: usize) -> Vec<usize> {
    let s = width as f64 / cols as f64;
    let (start, step) = ((s / 2.0) as usize, sample_step(width, cols));
    if step == 0 {
        return Vec::new();
    }
    (start..len).step_by(step).collect()
}

/// The reference's pixel step `int(W / columns)` (0 when there are more columns than
/// pixels): also the side of the patch one matrix value stands for.
pub fn sample_step(width: usize, cols: usize) -> usize {
    if cols == 0 {
        return 0;
    }
    (width as f64 / cols as f64) as usize
}

impl DepthMatrix {
    /// Samples `depth` (H×W) on the reference's grid for `cols` columns and checks that the
    /// grid is `cols × rows`. Each value is widened to float64 and rounded there, as the
    /// reference's `round(float(v), 2)`: float64 depth keeps its own precision.
    pub fn sample<T: Copy + Into<f64>>(
        depth: &Array2<T>,
        cols: usize,
        rows: usize,
    ) -> Result<DepthMatrix, MatrixError> {
        let (height, width) = depth.dim();
        if cols == 0 || cols > width {
            return Err(MatrixError::TooManyColumns { cols, width });
        }
        let xs = sample_positions(width, cols, width);
        let ys = sample_positions(width, cols, height);
        if xs.len() != cols || ys.len() != rows {
            return Err(MatrixError::Shape {
                cols,
                rows,
                got_cols: xs.len(),
                got_rows: ys.len(),
                height,
                width,
                step: (width as f64 / cols as f64) as usize,
            });
        }
        let values = ys
            .iter()
            .map(|&y| {
                xs.iter()
                    .map(|&x| pyfloat::round(depth[[y, x]].into(), 2))
                    .collect()
            })
            .collect();
        Ok(DepthMatrix { values })
    }

    /// Samples at a [`MatrixSize`].
    pub fn sample_size<T: Copy + Into<f64>>(
        depth: &Array2<T>,
        size: MatrixSize,
    ) -> Result<DepthMatrix, MatrixError> {
        DepthMatrix::sample(depth, size.cols, size.rows)
    }

    /// Samples an array read from a file in its stored type.
    pub fn sample_array(depth: &DepthArray, size: MatrixSize) -> Result<DepthMatrix, MatrixError> {
        match depth {
            DepthArray::F32(a) => DepthMatrix::sample_size(a, size),
            DepthArray::F64(a) => DepthMatrix::sample_size(a, size),
        }
    }

    /// Number of columns.
    pub fn cols(&self) -> usize {
        self.values.first().map_or(0, Vec::len)
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.values.len()
    }

    /// The text that goes into the prompt, as the reference builds it: `[`, then each row
    /// as `json.dumps(row)` indented by two spaces and followed by a comma, then `]`.
    pub fn to_prompt_text(&self) -> String {
        let mut s = String::from("[\n");
        for row in &self.values {
            s.push_str("  [");
            for (i, v) in row.iter().enumerate() {
                if i > 0 {
                    s.push_str(", ");
                }
                s.push_str(&pyfloat::repr(*v));
            }
            s.push_str("],\n");
        }
        s.push(']');
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_matrix_size_reads_as_it_prints_and_refuses_zero() {
        // `--matrix` takes what `run.json` and the help print.
        for s in ["16x9", "32x18", "64x36"] {
            assert_eq!(s.parse::<MatrixSize>().unwrap().to_string(), s);
        }
        assert_eq!(
            "32 × 18".parse::<MatrixSize>(),
            Ok(MatrixSize { cols: 32, rows: 18 })
        );
        for bad in ["0x9", "16x0", "0x0", "16", "ax9"] {
            assert!(bad.parse::<MatrixSize>().is_err(), "{bad}");
        }
    }

    #[test]
    fn a_grid_the_depth_cannot_give_is_refused_with_its_reason() {
        let depth = Array2::<f32>::zeros((360, 640));
        for cols in [0, 641] {
            assert!(
                matches!(
                    DepthMatrix::sample(&depth, cols, 9),
                    Err(MatrixError::TooManyColumns { .. })
                ),
                "{cols}"
            );
        }
        // 16 columns of 640 pixels step 40 pixels, which gives 9 rows of 360, not 10.
        match DepthMatrix::sample(&depth, 16, 10) {
            Err(MatrixError::Shape { step, got_rows, .. }) => assert_eq!((step, got_rows), (40, 9)),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn grid_matches_the_reference() {
        assert_eq!(sample_positions(640, 16, 640)[..3], [20, 60, 100]);
        assert_eq!(
            sample_positions(640, 16, 360),
            [20, 60, 100, 140, 180, 220, 260, 300, 340]
        );
        assert_eq!(sample_positions(640, 32, 360).len(), 18);
        assert_eq!(sample_positions(640, 64, 360).len(), 36);
        assert_eq!(sample_positions(640, 64, 640)[..2], [5, 15]);
    }

    #[test]
    fn samples_and_rounds_by_hand() {
        // depth[y, x] = y + x/1000: the 16×9 grid picks y = 20 + 40i, x = 20 + 40j.
        let d = Array2::from_shape_fn((360, 640), |(y, x)| y as f32 + x as f32 / 1000.0);
        let m = DepthMatrix::sample(&d, 16, 9).unwrap();
        assert_eq!((m.cols(), m.rows()), (16, 9));
        assert_eq!(m.values[0][0], 20.02); // 20.02f32 → round(., 2)
        assert_eq!(m.values[0][1], 20.06);
        assert_eq!(m.values[8][15], 340.62);
        for size in ["32x18", "64x36"] {
            let s: MatrixSize = size.parse().unwrap();
            let m = DepthMatrix::sample_size(&d, s).unwrap();
            assert_eq!((m.cols(), m.rows()), (s.cols, s.rows));
        }
    }

    #[test]
    fn prompt_text_is_python_json() {
        let m = DepthMatrix {
            values: vec![vec![3.0, 2.67, 0.1], vec![12.5, -0.0, 100.0]],
        };
        assert_eq!(
            m.to_prompt_text(),
            "[\n  [3.0, 2.67, 0.1],\n  [12.5, -0.0, 100.0],\n]"
        );
        // 2.675f32 is 2.6749999523… → 2.67; 0.125 ties to even → 0.12. A 9×16 array with 16
        // columns steps 1 px from 0, so every pixel is sampled.
        let d = Array2::from_shape_fn(
            (9, 16),
            |(y, x)| if (y, x) == (0, 0) { 2.675 } else { 0.125 },
        );
        let m = DepthMatrix::sample(&d, 16, 9).unwrap();
        assert_eq!(m.values[0][0], 2.67);
        assert_eq!(m.values[0][1], 0.12);
        assert!(m.to_prompt_text().starts_with("[\n  [2.67, 0.12, 0.12,"));
    }

    #[test]
    fn float64_is_rounded_as_stored() {
        // 0.125000001 rounds up to 0.13 as a float64; as float32 it is 0.125, which rounds
        // half to even to 0.12. 2.675 as a float64 is below the half: 2.67 (Python agrees).
        let d = Array2::from_shape_fn((9, 16), |(_, x)| if x == 0 { 0.125000001 } else { 2.675 });
        let m =
            DepthMatrix::sample_array(&DepthArray::F64(d.clone()), MatrixSize::DEFAULT).unwrap();
        assert_eq!((m.values[0][0], m.values[0][1]), (0.13, 2.67));
        let narrowed = DepthArray::F64(d).into_f32();
        let m = DepthMatrix::sample_size(&narrowed, MatrixSize::DEFAULT).unwrap();
        assert_eq!(m.values[0][0], 0.12);
    }

    #[test]
    fn explains_sizes_that_do_not_fit() {
        let d = Array2::<f32>::zeros((360, 640));
        let e = DepthMatrix::sample(&d, 24, 14).unwrap_err().to_string();
        assert!(e.contains("gives 25x14"), "{e}");
        assert!(DepthMatrix::sample(&d, 700, 1).is_err());
        assert!("16x".parse::<MatrixSize>().is_err());
        assert_eq!(
            "32x18".parse::<MatrixSize>(),
            Ok(MatrixSize { cols: 32, rows: 18 })
        );
    }
}
