//! What a step sends besides the subtask list: the camera frame and, for the MDE methods,
//! depth (matrix text and/or a rendered map), supplied through [`DepthInputs`].

use std::io::Cursor;
use std::path::Path;

use anyhow::Context;

use agrivln_core::episode::{Episode, TimeKey};

/// Whether depth values are metres or relative (disparity-like, larger = nearer).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DepthUnits {
    /// Metric depth in metres.
    Metres,
    /// Relative depth: the prompt must say "relative", never metres.
    Relative,
}

/// Depth for one frame, as the prompts need it. The MDE module implements this; the runner
/// only asks for it.
pub trait DepthInputs: Send + Sync {
    /// The sampled depth matrix (`rows` rows of `cols` values; docs/a2a-format.md, "Depth
    /// folders").
    fn matrix(
        &self,
        ep: &Episode,
        key: TimeKey,
        cols: usize,
        rows: usize,
    ) -> anyhow::Result<Vec<Vec<f32>>>;
    /// The matrix as prompt text: one JSON row per line (default: [`matrix_text`]).
    fn matrix_text(
        &self,
        ep: &Episode,
        key: TimeKey,
        cols: usize,
        rows: usize,
    ) -> anyhow::Result<String> {
        Ok(matrix_text(&self.matrix(ep, key, cols, rows)?))
    }
    /// The depth map as a PNG (turbo_r, near = red).
    fn map_png(&self, ep: &Episode, key: TimeKey) -> anyhow::Result<Vec<u8>>;
    /// Metres or relative units.
    fn units(&self) -> DepthUnits;
}

/// For methods that use no depth (agrivln, random, fixed, replay).
#[derive(Debug, Clone, Copy, Default)]
pub struct NoDepth;

const NO_DEPTH: &str = "this method needs depth, but no depth estimator is available: pass --estimator ground-truth (synthetic episodes), cache or an ONNX preset";

impl DepthInputs for NoDepth {
    fn matrix(&self, _: &Episode, _: TimeKey, _: usize, _: usize) -> anyhow::Result<Vec<Vec<f32>>> {
        anyhow::bail!(NO_DEPTH)
    }
    fn map_png(&self, _: &Episode, _: TimeKey) -> anyhow::Result<Vec<u8>> {
        anyhow::bail!(NO_DEPTH)
    }
    fn units(&self) -> DepthUnits {
        DepthUnits::Metres
    }
}

/// The reference layout of the matrix in the prompt: `[`, then each row as
/// `  [v, v, …],` on its own line, then `]`; values at 2 decimals as Python prints them.
pub(crate) fn matrix_text(m: &[Vec<f32>]) -> String {
    // The MDE module owns the prompt layout and Python's float printing.
    agrivln_depth::DepthMatrix {
        values: m
            .iter()
            .map(|r| {
                r.iter()
                    .map(|&v| agrivln_core::pyfloat::round(v as f64, 2))
                    .collect()
            })
            .collect(),
    }
    .to_prompt_text()
}

/// The camera frame as JPEG bytes, shrunk so its longer side is at most `max_side`
/// (servers such as qwen2.5vl on 32b models crash on large images). The frame is decoded
/// whole first: a file that is no picture (empty, text, a PNG under a .jpg name, cut short,
/// a header claiming a giant size) fails the step here, naming the file, rather than being
/// sent for the model to answer as if it had seen something.
pub fn frame_jpeg(path: &Path, max_side: Option<u32>) -> anyhow::Result<Vec<u8>> {
    let bytes = agrivln_core::fsio::read_bytes(path, agrivln_core::fsio::FileKind::Jpeg)?;
    let (w, h) = agrivln_core::jpeg::validate(&bytes).map_err(|what| {
        anyhow::anyhow!(
            "{}: unreadable frame, not sent to the model: {what}; replace it with the episode's frame (`agrivln check --decode DATASET` lists every unreadable frame)",
            path.display()
        )
    })?;
    let Some(side) = max_side else {
        return Ok(bytes);
    };
    if w.max(h) <= side {
        return Ok(bytes);
    }
    // Validated above, so this decode (only for frames to shrink) cannot fail on the file.
    let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::Jpeg)
        .with_context(|| format!("{}: frame is not a readable JPEG", path.display()))?;
    // Never below 28 px on the short side: qwen2.5vl panics under that.
    let scale = side as f64 / img.width().max(img.height()) as f64;
    let w = ((img.width() as f64 * scale).round() as u32).max(28);
    let h = ((img.height() as f64 * scale).round() as u32).max(28);
    let small = img.resize_exact(w, h, image::imageops::FilterType::Triangle);
    let mut out = Cursor::new(Vec::new());
    small
        .to_rgb8()
        .write_to(&mut out, image::ImageFormat::Jpeg)
        .context("re-encoding the shrunk frame")?;
    Ok(out.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matrix_text_matches_the_reference_layout() {
        let t = matrix_text(&[vec![1.0, 2.345], vec![10.0, 0.1]]);
        assert_eq!(t, "[\n  [1.0, 2.35],\n  [10.0, 0.1],\n]");
    }
}
