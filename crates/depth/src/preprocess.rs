//! Resizing and normalising: frames into network tensors, network outputs back to 360×640.

use std::path::Path;

use anyhow::Context;
use image::RgbImage;
use image::imageops::{self, FilterType};
use ndarray::{Array2, Array4, ArrayView2};

/// How a frame becomes a network input.
#[derive(Debug, Clone, PartialEq)]
pub struct InputSpec {
    /// Input height in pixels.
    pub height: usize,
    /// Input width in pixels.
    pub width: usize,
    /// Per-channel mean (RGB) subtracted after scaling to [0, 1].
    pub mean: [f32; 3],
    /// Per-channel standard deviation (RGB) divided by.
    pub std: [f32; 3],
}

/// Decodes a JPEG (or any format `image` reads) as RGB.
pub(crate) fn load_rgb(path: &Path) -> anyhow::Result<RgbImage> {
    // Through fsio: a frame that is a FIFO or a link to a device is refused, not read.
    let bytes = agrivln_core::fsio::read_bytes(path, agrivln_core::fsio::FileKind::Jpeg)?;
    let img = image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .with_context(|| format!("{}: cannot read the frame", path.display()))?
        .decode()
        .with_context(|| format!("{}: cannot decode the frame", path.display()))?;
    Ok(img.to_rgb8())
}

/// Resizes (bilinear) and normalises an RGB image into a `[1, 3, H, W]` tensor:
/// `(pixel / 255 - mean) / std` per channel.
pub fn to_tensor(img: &RgbImage, spec: &InputSpec) -> Array4<f32> {
    let (w, h) = (spec.width as u32, spec.height as u32);
    let resized;
    let src = if img.dimensions() == (w, h) {
        img
    } else {
        resized = imageops::resize(img, w, h, FilterType::Triangle);
        &resized
    };
    let mut t = Array4::<f32>::zeros((1, 3, spec.height, spec.width));
    // Multiply by reciprocals: one mul-add per value instead of two divisions.
    let scale: [f32; 3] = std::array::from_fn(|c| 1.0 / (255.0 * spec.std[c]));
    let shift: [f32; 3] = std::array::from_fn(|c| -spec.mean[c] / spec.std[c]);
    let raw = src.as_raw();
    for c in 0..3usize {
        let mut plane = t.slice_mut(ndarray::s![0, c, .., ..]);
        for ((y, x), v) in plane.indexed_iter_mut() {
            let p = raw[(y * spec.width + x) * 3usize + c];
            *v = f32::from(p) * scale[c] + shift[c];
        }
    }
    t
}

/// Bilinear resize of a depth array with half-pixel centres (OpenCV `INTER_LINEAR`,
/// PyTorch `align_corners=False`); the identity when the size already matches.
pub(crate) fn resize_depth(src: ArrayView2<f32>, height: usize, width: usize) -> Array2<f32> {
    let (sh, sw) = src.dim();
    if (sh, sw) == (height, width) {
        return src.to_owned();
    }
    let axis = |dst: usize, srcn: usize| -> Vec<(usize, usize, f32)> {
        let scale = srcn as f64 / dst as f64;
        (0..dst)
            .map(|i| {
                let f = ((i as f64 + 0.5) * scale - 0.5).max(0.0);
                let i0 = (f.floor() as usize).min(srcn - 1);
                let i1 = (i0 + 1).min(srcn - 1);
                (i0, i1, (f - i0 as f64) as f32)
            })
            .collect()
    };
    let ys = axis(height, sh);
    let xs = axis(width, sw);
    Array2::from_shape_fn((height, width), |(y, x)| {
        let (y0, y1, fy) = ys[y];
        let (x0, x1, fx) = xs[x];
        // `a + (b - a)·t` rather than `a·(1 - t) + b·t`: equal neighbours give exactly
        // their value, so a flat output stays flat (the map of constant depth is white, not
        // one-ulp noise stretched over the whole colormap by the percentile normalisation).
        let lerp = |a: f32, b: f32, t: f32| a + (b - a) * t;
        let top = lerp(src[[y0, x0]], src[[y0, x1]], fx);
        let bottom = lerp(src[[y1, x0]], src[[y1, x1]], fx);
        lerp(top, bottom, fy)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_linked_to_a_device_is_refused_without_reading_it() {
        let dir = tempfile::tempdir().unwrap();
        let link = dir.path().join("frame_0'0.jpg");
        std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
        let e = load_rgb(&link).unwrap_err().to_string();
        assert!(e.contains("frame_0'0.jpg") && e.contains("a device"), "{e}");
    }

    #[test]
    fn normalises_per_channel() {
        let img = RgbImage::from_pixel(4, 2, image::Rgb([255, 0, 51]));
        let spec = InputSpec {
            height: 2,
            width: 4,
            mean: [0.5, 0.5, 0.2],
            std: [0.5, 0.25, 0.1],
        };
        let t = to_tensor(&img, &spec);
        assert_eq!(t.dim(), (1, 3, 2, 4));
        assert!((t[[0, 0, 1, 3]] - 1.0).abs() < 1e-6);
        assert!((t[[0, 1, 0, 0]] + 2.0).abs() < 1e-6);
        assert!((t[[0, 2, 0, 0]] - 0.0).abs() < 1e-5);
        // resizing a flat image keeps it flat
        let t = to_tensor(
            &img,
            &InputSpec {
                height: 3,
                width: 7,
                ..spec
            },
        );
        assert_eq!(t.dim(), (1, 3, 3, 7));
        assert!((t[[0, 0, 2, 6]] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn resizes_depth_bilinearly() {
        let d = Array2::from_shape_vec((1, 2), vec![0.0f32, 4.0]).unwrap();
        let r = resize_depth(d.view(), 1, 4);
        // centres at 0.25, 0.75 → clamped 0, 0.25·4, 0.75·4, clamped 4
        assert_eq!(r.as_slice().unwrap(), &[0.0, 1.0, 3.0, 4.0]);
        let same = Array2::from_elem((360, 640), 2.0f32);
        assert_eq!(resize_depth(same.view(), 360, 640), same);
        assert!(resize_depth(same.view(), 18, 32).iter().all(|&v| v == 2.0));
    }
}
