//! The depth map (docs/a2a-format.md, "Depth folders"): clip to numpy's 1st–99th percentiles,
//! min–max normalise, colour with a 256-entry table (matplotlib's `turbo_r` by default),
//! 640×360 PNG.
//!
//! Arithmetic follows the reference bit for bit on finite float32 data: numpy percentiles
//! of float32 (float32 lerp), `np.clip`, `(v - min) / (max - min)` in float32, then
//! matplotlib's index `int(x·256)` with x = 1 mapped to 255. Where the reference produces
//! NaN (constant depth: 0/0; or any NaN in the input, which makes its percentiles NaN) its
//! PNG is white — matplotlib's transparent "bad" colour over the white figure — so a constant
//! depth here gives a white map as well. We differ in one documented way: NaN pixels do not
//! spoil the whole map; percentiles are taken over finite values, NaN pixels are white and
//! ±inf clip to the ends.

use std::io::Cursor;
use std::path::Path;

use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ImageEncoder, RgbImage};
use ndarray::Array2;

use super::colormap::Colormap;
use agrivln_core::fsio::{self, FileError};
use rayon::prelude::*;

use agrivln_core::numeric::percentiles_and_extremes_f32;

/// Lower clip percentile.
pub(crate) const LOW_PERCENTILE: f64 = 1.0;
/// Upper clip percentile.
pub(crate) const HIGH_PERCENTILE: f64 = 99.0;
/// The colour of pixels without a value (what the reference's PNG shows there).
pub(crate) const NO_VALUE: [u8; 3] = [255, 255, 255];

/// The clip range a depth map uses: numpy's P1 and P99 of the finite values, and the
/// min/max of the clipped data (what `depth_vis.min()`/`.max()` give in the reference).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapRange {
    /// `np.percentile(depth, 1)`.
    pub(crate) p_low: f32,
    /// `np.percentile(depth, 99)`.
    pub(crate) p_high: f32,
    /// Minimum after clipping.
    pub min: f32,
    /// Maximum after clipping.
    pub max: f32,
}

/// Computes the clip range; `None` when no value is finite.
pub fn map_range(depth: &Array2<f32>) -> Option<MapRange> {
    let ps = [LOW_PERCENTILE, HIGH_PERCENTILE];
    let (p, dmin, dmax) = match depth.as_slice() {
        Some(s) => percentiles_and_extremes_f32(s, &ps)?,
        None => percentiles_and_extremes_f32(&depth.iter().copied().collect::<Vec<_>>(), &ps)?,
    };
    let (p_low, p_high) = (p[0], p[1]);
    // np.clip is minimum(maximum(v, lo), hi), and monotone: the clipped extremes are the
    // clipped extremes of the data.
    let clip = |v: f32| v.max(p_low).min(p_high);
    Some(MapRange {
        p_low,
        p_high,
        min: clip(dmin),
        max: clip(dmax),
    })
}

/// Renders a depth array as an RGB image of the same size, exactly as the runner sends it to
/// the VLM (near = red, far = blue with `turbo_r`).
pub fn render_depth_map(depth: &Array2<f32>, colormap: Colormap) -> RgbImage {
    let (h, w) = depth.dim();
    let white =
        || RgbImage::from_raw(w as u32, h as u32, vec![255u8; h * w * 3]).expect("buffer size");
    let Some(r) = map_range(depth) else {
        return white();
    };
    let den = r.max - r.min;
    if den.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        // Constant depth: the reference divides 0 by 0 and saves a white image.
        return white();
    }
    let table = colormap.table();
    let mut out = vec![0u8; h * w * 3];
    let colour = |px: &mut [u8], v: f32| {
        if v.is_nan() {
            px.copy_from_slice(&NO_VALUE);
            return;
        }
        let c = v.max(r.p_low).min(r.p_high);
        let x = (c - r.min) / den;
        // matplotlib: xa *= N; xa[xa == N] = N - 1; int cast. x ∈ [0, 1] here.
        let i = ((x * 256.0) as usize).min(255);
        px.copy_from_slice(&table[i]);
    };
    match depth.as_slice() {
        // Rows in parallel: the two cores halve the time of the largest pass.
        Some(s) => out
            .par_chunks_mut(w * 3)
            .zip(s.par_chunks(w))
            .for_each(|(row, vals)| {
                row.chunks_exact_mut(3)
                    .zip(vals)
                    .for_each(|(px, &v)| colour(px, v))
            }),
        None => out
            .chunks_exact_mut(3)
            .zip(depth.iter())
            .for_each(|(px, &v)| colour(px, v)),
    }
    RgbImage::from_raw(w as u32, h as u32, out).expect("buffer size")
}

/// Encodes an RGB image as PNG with fast settings (fdeflate + Sub filter: ~1 ms at 640×360,
/// files about twice the size of zlib's best).
pub fn encode_png(img: &RgbImage) -> Vec<u8> {
    let mut buf = Cursor::new(Vec::with_capacity(img.len() / 2));
    let enc = PngEncoder::new_with_quality(&mut buf, CompressionType::Fast, FilterType::Sub);
    // Encoding a well-formed in-memory RGB8 buffer cannot fail.
    enc.write_image(
        img.as_raw(),
        img.width(),
        img.height(),
        image::ExtendedColorType::Rgb8,
    )
    .expect("PNG encode in memory");
    buf.into_inner()
}

/// Renders and writes a depth map PNG atomically.
pub fn write_depth_map(
    path: &Path,
    depth: &Array2<f32>,
    colormap: Colormap,
) -> Result<(), FileError> {
    // A PNG cannot be 0 pixels wide; the npz reader already refuses such arrays.
    if depth.is_empty() {
        return Err(FileError::new(
            path,
            "not written: the depth array is empty (0 pixels)",
        ));
    }
    fsio::write_atomic(path, &encode_png(&render_depth_map(depth, colormap)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_file_written_is_the_rendered_map_and_an_empty_array_writes_none() {
        let d = tempfile::tempdir().unwrap();
        let depth = Array2::from_shape_fn((9, 16), |(y, x)| 1.0 + (x * 3 + y) as f32);
        let path = d.path().join("map.png");
        write_depth_map(&path, &depth, Colormap::TURBO_R).unwrap();
        assert_eq!(
            std::fs::read(&path).unwrap(),
            encode_png(&render_depth_map(&depth, Colormap::TURBO_R))
        );
        let empty = d.path().join("empty.png");
        assert!(write_depth_map(&empty, &Array2::zeros((0, 16)), Colormap::TURBO_R).is_err());
        assert!(!empty.exists());
    }

    fn px(img: &RgbImage, x: u32, y: u32) -> [u8; 3] {
        img.get_pixel(x, y).0
    }

    #[test]
    fn colours_follow_the_reference_arithmetic() {
        // 1×101 ramp 0..=100: P1 = 1, P99 = 99; clipped and normalised v ↦ (v-1)/98.
        let d = Array2::from_shape_fn((1, 101), |(_, x)| x as f32);
        let r = map_range(&d).unwrap();
        assert_eq!((r.p_low, r.p_high, r.min, r.max), (1.0, 99.0, 1.0, 99.0));
        let img = render_depth_map(&d, Colormap::TURBO_R);
        let t = Colormap::TURBO_R.table();
        assert_eq!(px(&img, 0, 0), t[0]); // clipped up to P1 → 0
        assert_eq!(px(&img, 100, 0), t[255]); // clipped to P99 → 1 → 255
        assert_eq!(px(&img, 99, 0), t[255]);
        // v = 50: (49 / 98) = 0.5 → 128.
        assert_eq!(px(&img, 50, 0), t[128]);
        // v = 2: (1/98)·256 = 2.61 → 2.
        assert_eq!(px(&img, 2, 0), t[2]);
        // near is red, far is blue
        assert!(t[0][0] > t[0][2] && t[255][2] > t[255][0]);
    }

    #[test]
    fn constant_and_missing_values_are_white() {
        let c = Array2::from_elem((3, 4), 7.5f32);
        let img = render_depth_map(&c, Colormap::TURBO_R);
        assert!(img.pixels().all(|p| p.0 == NO_VALUE));
        let mut d = Array2::from_shape_fn((1, 101), |(_, x)| x as f32);
        d[[0, 50]] = f32::NAN;
        d[[0, 0]] = f32::NEG_INFINITY;
        let img = render_depth_map(&d, Colormap::TURBO_R);
        assert_eq!(px(&img, 50, 0), NO_VALUE);
        assert_eq!(px(&img, 0, 0), Colormap::TURBO_R.table()[0]);
        assert!(
            render_depth_map(&Array2::from_elem((2, 2), f32::NAN), Colormap::TURBO_R)
                .pixels()
                .all(|p| p.0 == NO_VALUE)
        );
    }

    #[test]
    fn png_round_trips() {
        let d = Array2::from_shape_fn((360, 640), |(y, x)| (x + y) as f32);
        let img = render_depth_map(&d, Colormap::TURBO_R);
        let back = image::load_from_memory(&encode_png(&img))
            .unwrap()
            .to_rgb8();
        assert_eq!((back.width(), back.height()), (640, 360));
        assert_eq!(back, img);
    }
}
