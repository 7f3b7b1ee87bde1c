//! Reading what the panels show: JPEG frames, and depth arrays (npz, or a synthetic
//! episode's exact depth) sampled into the matrix and coloured into the map by the depth
//! module (through `tui::depth_adapter`).

use std::path::Path;
use std::sync::Arc;

use image::{ImageFormat, RgbImage};

use crate::data::DepthRef;
use crate::depth_adapter::{self, SamplePoints};
use agrivln_synth::SyntheticTruth;

/// What the viewer needs of one depth array.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthInfo {
    /// The depth matrix (rows × cols).
    pub matrix: Vec<Vec<f32>>,
    /// Where each value was sampled, `(x, y)` in the array.
    pub points: SamplePoints,
    /// The map's clip range.
    pub lo: f32,
    /// Upper clip.
    pub hi: f32,
    /// Array width.
    pub width: usize,
    /// Array height.
    pub height: usize,
    /// The patch side a cell stands for.
    pub step: usize,
}

impl DepthInfo {
    /// Bytes the app's cache charges for it.
    pub fn bytes(&self) -> usize {
        self.matrix.len() * self.matrix.first().map_or(0, Vec::len) * 24 + 1024
    }
}

/// The last three parts of a path (`farm_1/frames/frame_0'2.jpg`): enough to find the
/// file, short enough for a panel.
pub fn short_path(path: &Path) -> String {
    let parts: Vec<String> = path
        .components()
        .rev()
        .take(3)
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    parts.into_iter().rev().collect::<Vec<_>>().join("/")
}

/// Reads and decodes a frame; the error is the sentence its panel shows.
pub(crate) fn load_frame(path: &Path) -> Result<RgbImage, String> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let bytes =
        agrivln_core::fsio::read_bytes(path, agrivln_core::fsio::FileKind::Jpeg).map_err(|e| {
            if path.exists() {
                format!("{name}: {}", e.what)
            } else {
                format!("frame not found: {}", short_path(path))
            }
        })?;
    image::load_from_memory_with_format(&bytes, ImageFormat::Jpeg)
        .map(|i| i.to_rgb8())
        .map_err(|e| format!("cannot decode {name}: {e}"))
}

/// Reads a depth array, samples its matrix and colours its map.
pub(crate) fn load_depth(
    depth: &DepthRef,
    truth: &SyntheticTruth,
    cols: usize,
    rows: usize,
) -> Result<(Arc<DepthInfo>, Arc<RgbImage>), String> {
    let mut float64 = None;
    let d = match depth {
        DepthRef::Npz(path) => match agrivln_depth::npz::read_depth_array(path) {
            Ok(agrivln_depth::npz::DepthArray::F64(a)) => {
                let narrowed = a.mapv(|v| v as f32);
                float64 = Some(a);
                narrowed
            }
            Ok(a) => a.into_f32(),
            Err(_) if !path.exists() => {
                return Err(format!("no depth for this step: {}", short_path(path)));
            }
            Err(e) => return Err(format!("{}: {}", short_path(path), e.what)),
        },
        DepthRef::Synthetic { dir, key } => truth
            .depth(dir, *key)
            .map_err(|e| format!("no ground-truth depth: {e}"))?,
    };
    let (mut matrix, points) = depth_adapter::sample_matrix(&d, cols, rows);
    // float64 depth: the values the model is shown are rounded from the float64 itself.
    if let Some(m) = float64.and_then(|a| agrivln_depth::DepthMatrix::sample(&a, cols, rows).ok()) {
        matrix = m
            .values
            .iter()
            .map(|r| r.iter().map(|&v| v as f32).collect())
            .collect();
    }
    let (map, lo, hi) = depth_adapter::colorize(&d);
    let (h, w) = d.dim();
    Ok((
        Arc::new(DepthInfo {
            matrix,
            points,
            lo,
            hi,
            width: w,
            height: h,
            step: depth_adapter::sample_step(w, cols),
        }),
        Arc::new(map),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reports_missing_and_corrupt_frames() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("frame_0'0.jpg");
        assert!(
            load_frame(&missing)
                .unwrap_err()
                .starts_with("frame not found")
        );
        let bad = dir.path().join("frame_0'2.jpg");
        std::fs::write(&bad, b"\xff\xd8garbage").unwrap();
        assert!(
            load_frame(&bad)
                .unwrap_err()
                .starts_with("cannot decode frame_0'2.jpg")
        );
    }
}
