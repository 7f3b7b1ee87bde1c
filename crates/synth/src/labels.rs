//! Label maps: the class of what every depth pixel of a synthetic frame shows (one byte a
//! pixel, codes of [`ObjectClass`], the target's with [`TARGET`] set), rendered with the
//! same rays as the exact depth, so label and depth pixels line up one to one. Cached as
//! 8-bit greyscale PNG beside the depth (`frame_{a}'{b}.labels.png`).

use std::path::{Path, PathBuf};

use ndarray::Array2;
use rayon::prelude::*;

use super::camera::Camera;
use super::class::ObjectClass;
#[cfg(doc)]
use super::class::TARGET;
use super::scene::{Scene, Surface};
use agrivln_core::episode::TimeKey;
use agrivln_core::fsio::{self, FileError};

/// Renders the label map seen by `cam` (`height × width`).
pub(crate) fn render_labels(
    scene: &Scene,
    cam: &Camera,
    width: usize,
    height: usize,
) -> Array2<u8> {
    let rays = cam.rays(width, height);
    let mut buf = vec![0u8; width * height];
    buf.par_chunks_mut(width).enumerate().for_each(|(y, row)| {
        for (x, out) in row.iter_mut().enumerate() {
            let (ray, _) = rays.ray(x, y);
            *out = match scene.intersect(&ray) {
                None => ObjectClass::Sky as u8,
                Some(h) => match h.surface {
                    Surface::Object(i) => scene
                        .tags
                        .get(i as usize)
                        .map_or(ObjectClass::Object as u8, |t| t.code()),
                    Surface::Ground => {
                        let p = ray.at(h.t);
                        let g = &scene.ground;
                        if g.path_half > 0.0 && g.path_distance(p.x, p.z) < g.path_half {
                            ObjectClass::Path as u8
                        } else {
                            ObjectClass::Ground as u8
                        }
                    }
                },
            };
        }
    });
    Array2::from_shape_vec((height, width), buf).expect("buffer matches the array shape")
}

/// Path of the label map for `key` in an episode's depth folder.
pub(crate) fn labels_path(dir: &Path, key: TimeKey) -> PathBuf {
    dir.join(format!("frame_{key}.labels.png"))
}

/// Encodes a label map as 8-bit greyscale PNG.
pub fn encode(labels: &Array2<u8>) -> Vec<u8> {
    use image::ImageEncoder as _;
    let (h, w) = labels.dim();
    let mut out = Vec::with_capacity(w * h / 4);
    let data: Vec<u8> = labels.iter().copied().collect();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(&data, w as u32, h as u32, image::ExtendedColorType::L8)
        .expect("PNG encoding of an in-memory label map");
    out
}

/// Writes a label map atomically.
pub fn write(path: &Path, labels: &Array2<u8>) -> Result<(), FileError> {
    fsio::write_atomic(path, &encode(labels))
}

/// Reads a label map of `shape` (rows, columns); anything else is an error naming the file.
pub fn read(path: &Path, shape: (usize, usize)) -> Result<Array2<u8>, FileError> {
    let bytes = fsio::read_bytes(path, fsio::FileKind::Jpeg)?;
    // The size in the header first, so a damaged file never sizes an allocation.
    let dims = bytes
        .get(16..24)
        .filter(|_| bytes.starts_with(b"\x89PNG\r\n\x1a\n"))
        .map(|d| {
            (
                u32::from_be_bytes([d[4], d[5], d[6], d[7]]) as usize,
                u32::from_be_bytes([d[0], d[1], d[2], d[3]]) as usize,
            )
        });
    if dims != Some(shape) {
        return Err(FileError::new(
            path,
            format!(
                "is not a {}×{} label map; remove it and it is rendered again",
                shape.0, shape.1
            ),
        ));
    }
    let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png)
        .map_err(|e| {
            FileError::new(
                path,
                format!("cannot be decoded ({e}); remove it and it is rendered again"),
            )
        })?
        .into_luma8();
    Array2::from_shape_vec(shape, img.into_raw()).map_err(|_| {
        FileError::new(
            path,
            "has the wrong size; remove it and it is rendered again",
        )
    })
}
