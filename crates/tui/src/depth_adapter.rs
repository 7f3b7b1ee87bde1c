//! The one seam between the viewer and the MDE module: depth matrix sampling, depth map
//! colouring. Everything else in the viewer calls only these functions.
//!
//! The map is the MDE module's own renderer (`depth::map`, matplotlib's turbo_r, pixel for
//! pixel what the runner sends to the model); the matrix values come from
//! `depth::DepthMatrix`, with the sample geometry kept here for the misalignment cursor.

use image::RgbImage;
use ndarray::Array2;

use agrivln_depth::Colormap;

/// Pixel coordinates `(x, y)` in the depth array of each matrix cell, row-major like the
/// matrix.
pub(crate) type SamplePoints = Vec<Vec<(usize, usize)>>;

/// The depth matrix the model sees: `rows × cols` values rounded to 2 decimals, sampled with
/// the float `s = W / cols`, start `int(s/2)`, step `int(s)` on both axes (docs/a2a-format.md, "From a depth array to the prompt"), and
/// where each value was taken.
pub(crate) fn sample_matrix(
    depth: &Array2<f32>,
    cols: usize,
    rows: usize,
) -> (Vec<Vec<f32>>, SamplePoints) {
    let (h, w) = depth.dim();
    let points = sample_points(w, h, cols, rows);
    let values = match agrivln_depth::DepthMatrix::sample(depth, cols, rows) {
        Ok(m) => m
            .values
            .iter()
            .map(|row| row.iter().map(|&v| v as f32).collect())
            .collect(),
        // Sizes the reference grid does not fit (not offered by the viewer's flags) still
        // show the samples the geometry gives.
        Err(_) => points
            .iter()
            .map(|row| row.iter().map(|&(x, y)| round2(depth[[y, x]])).collect())
            .collect(),
    };
    (values, points)
}

/// Where the matrix samples a `width × height` array (the geometry alone, so the cursor can
/// be placed on a frame even without depth): the depth module's own grid
/// (`depth::matrix::sample_positions`), cut to `rows` rows.
pub(crate) fn sample_points(width: usize, height: usize, cols: usize, rows: usize) -> SamplePoints {
    use agrivln_depth::matrix::sample_positions;
    if cols == 0 || width == 0 || height == 0 {
        return Vec::new();
    }
    let xs = sample_positions(width, cols, width);
    sample_positions(width, cols, height)
        .into_iter()
        .take(rows)
        .map(|y| xs.iter().map(|&x| (x, y)).collect())
        .collect()
}

/// The step between samples (the side of the patch a matrix cell stands for), at least 1.
pub fn sample_step(width: usize, cols: usize) -> usize {
    agrivln_depth::matrix::sample_step(width, cols).max(1)
}

/// Python's `round(v, 2)` on the value as a double.
fn round2(v: f32) -> f32 {
    agrivln_core::pyfloat::round(v as f64, 2) as f32
}

/// The depth map exactly as the runner sends it: `D` clipped to its 1st–99th percentiles
/// (numpy's linear method), min–max normalised, matplotlib's turbo_r (near = red, far =
/// blue). Returns the image and the range the colours span.
pub fn colorize(depth: &Array2<f32>) -> (RgbImage, f32, f32) {
    let img = agrivln_depth::render_depth_map(depth, Colormap::TURBO_R);
    let (lo, hi) = agrivln_depth::map::map_range(depth).map_or((0.0, 0.0), |r| (r.min, r.max));
    (img, lo, hi)
}

/// The colour a depth value gets in a map spanning `[lo, hi]` (for the matrix grid and the
/// colour bar, so they match the map), with the map's index rule.
pub fn color_of(v: f32, lo: f32, hi: f32) -> [u8; 3] {
    turbo_r_table()[index(v, lo, hi)]
}

fn index(v: f32, lo: f32, hi: f32) -> usize {
    let x = if hi > lo && v.is_finite() {
        (v.clamp(lo, hi) - lo) / (hi - lo)
    } else {
        0.0
    };
    ((x * 256.0) as usize).min(255)
}

fn turbo_r_table() -> &'static [[u8; 3]; 256] {
    static TABLE: std::sync::OnceLock<[[u8; 3]; 256]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| Colormap::TURBO_R.table())
}

pub use agrivln_depth::Units;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_like_the_reference() {
        let d = Array2::from_shape_fn((360, 640), |(y, x)| (y * 1000 + x) as f32 / 1000.0);
        let (m, p) = sample_matrix(&d, 16, 9);
        assert_eq!((m.len(), m[0].len()), (9, 16));
        assert_eq!(p[0][0], (20, 20));
        assert_eq!(p[8][15], (620, 340));
        assert_eq!(m[0][1], 20.06);
        let (m, _) = sample_matrix(&d, 64, 36);
        assert_eq!((m.len(), m[0].len()), (36, 64));
        assert_eq!(sample_step(640, 16), 40);
    }

    #[test]
    fn colours_run_from_red_near_to_blue_far() {
        let d = Array2::from_shape_fn((10, 100), |(_, x)| x as f32);
        let (img, lo, hi) = colorize(&d);
        assert!(lo > 0.0 && hi < 99.0);
        let near = img.get_pixel(0, 0);
        let far = img.get_pixel(85, 0);
        assert!(near[0] > near[2], "near is red: {near:?}");
        assert!(far[2] > far[0], "far is blue: {far:?}");
    }
}
