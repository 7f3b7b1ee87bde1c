//! Writes synthetic episodes in the A2A layout (info.json, label.json, frames/) and their
//! exact depth in the reference depth-cache layout. Every file goes through
//! `fsio::write_atomic`, so an interrupted run never leaves a half-written file.

use std::path::Path;

use image::RgbImage;
use rayon::prelude::*;
use serde::Serialize;
use serde_json::json;

use super::spec::{FRAME_SIZE, SynthEpisode};
use agrivln_core::episode::episode::frame_path;
use agrivln_core::episode::{Action, TimeKey};
use agrivln_core::fsio::{self, FileError};
use agrivln_depth::cache::{DepthMeta, DepthStore};
use agrivln_depth::estimator::Estimator;
use agrivln_depth::npz::write_depth;

/// JPEG quality for frames when none is given: small enough for the shipped sample set,
/// high enough that textures and edges stay clean.
pub const DEFAULT_JPEG_QUALITY: u8 = 70;

/// How frames are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WriteOptions {
    /// JPEG quality, 1 to 100.
    pub jpeg_quality: u8,
    /// Frame width and height (A2A: 1280×720).
    pub frame_size: (usize, usize),
}

impl Default for WriteOptions {
    fn default() -> Self {
        WriteOptions {
            jpeg_quality: DEFAULT_JPEG_QUALITY,
            frame_size: FRAME_SIZE,
        }
    }
}

#[derive(Serialize)]
struct LabelEntry {
    action: Action,
    time_range: [f64; 2],
}

/// Encodes a frame as baseline JPEG.
pub fn encode_jpeg(img: &RgbImage, quality: u8) -> Vec<u8> {
    let mut out = Vec::with_capacity(img.as_raw().len() / 12);
    let mut enc =
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, quality.clamp(1, 100));
    // Encoding into memory fails only for sizes JPEG cannot hold (over 65535 px).
    enc.encode_image(img)
        .expect("JPEG encoding of an in-memory frame");
    out
}

/// Writes info.json, label.json and every frame of `ep` into the episode folder `dir`.
/// `on_frame` is called once per frame written (from worker threads). Returns the number
/// of frames.
pub fn write_episode(
    dir: &Path,
    ep: &SynthEpisode,
    opts: &WriteOptions,
    on_frame: &(dyn Fn() + Sync),
) -> Result<usize, FileError> {
    let labels: Vec<LabelEntry> = ep
        .trajectory
        .labels()
        .segments
        .iter()
        .map(|s| LabelEntry {
            action: s.action,
            time_range: [s.start, s.end],
        })
        .collect();
    fsio::write_json(&dir.join("label.json"), &labels, 4)?;
    let mut info = json!({
        "instruction": ep.instruction,
        "length": ep.trajectory.length(),
        "synth": ep.spec.to_json(),
    });
    if !ep.distractors.is_empty() {
        // What was placed, for readers; the recipe above is what rebuilds them.
        info["distractors"] = ep.distractors.iter().map(|d| d.to_json()).collect();
    }
    fsio::write_json(&dir.join("info.json"), &info, 4)?;
    let keys = ep.keys();
    let (w, h) = opts.frame_size;
    keys.par_iter().try_for_each(|&key| {
        let img = ep.frame(key, w, h);
        fsio::write_atomic(&frame_path(dir, key), &encode_jpeg(&img, opts.jpeg_quality))?;
        on_frame();
        Ok::<(), FileError>(())
    })?;
    Ok(keys.len())
}

/// Path of the depth file for `key` in an episode's depth folder.
pub(crate) fn depth_path(dir: &Path, key: TimeKey) -> std::path::PathBuf {
    dir.join(format!("frame_{key}.npz"))
}

/// Writes the exact depth of every frame of `ep` into `dir` (one episode's folder of the
/// reference layout: `dir/frame_{a}'{b}.npz`, key `depth`, float32 360×640, metres).
pub fn write_depth_folder(
    dir: &Path,
    ep: &SynthEpisode,
    on_frame: &(dyn Fn() + Sync),
) -> Result<usize, FileError> {
    let keys = ep.keys();
    keys.par_iter().try_for_each(|&key| {
        write_depth(&depth_path(dir, key), &ep.depth(key))?;
        on_frame();
        Ok::<(), FileError>(())
    })?;
    Ok(keys.len())
}

/// The folder's description as `agrivln depth run --estimator ground-truth` writes it (exact
/// depth in metres), so `run --estimator cache` reads a `synth --depth` folder as it is and
/// a later `depth run` into it resumes instead of refusing. No timing: the same arguments
/// give the same bytes.
pub fn depth_meta(frames: usize) -> DepthMeta {
    DepthMeta::from_info(crate::SyntheticEstimator::new().info(), frames, 0, None)
}

/// Refuses a depth folder whose meta.json names another source than the exact depth.
pub fn check_depth_root(root: &Path) -> anyhow::Result<()> {
    DepthStore::flat(root).check_same_source(&crate::SyntheticEstimator::new().info(), "--depth")
}

/// Writes `root/meta.json` for the exact depth of `frames` frames (atomically).
pub fn write_depth_meta(root: &Path, frames: usize) -> Result<(), FileError> {
    DepthStore::flat(root).write_meta(&depth_meta(frames))
}
