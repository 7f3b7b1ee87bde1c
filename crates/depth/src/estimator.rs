//! The estimator interface: one RGB frame in, one 360×640 depth frame out, with its units.

use std::fmt;
use std::path::PathBuf;

use ndarray::{Array2, Array4};

use agrivln_core::episode::{EpisodeId, TimeKey};

/// Height of every depth frame handed on: the frame at 640×360 (docs/a2a-format.md,
/// "Depth folders").
pub const DEPTH_HEIGHT: usize = 360;
/// Width of every depth frame handed on.
pub const DEPTH_WIDTH: usize = 640;

/// What the numbers in a depth frame mean.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Units {
    /// Metric depth in metres (metric models, ground truth).
    #[serde(alias = "meters")]
    Metres,
    /// Relative values without a unit (relative models; never to be shown as metres).
    Relative,
}

impl Units {
    /// `metres` or `relative`, as written in meta.json.
    pub fn as_str(self) -> &'static str {
        match self {
            Units::Metres => "metres",
            Units::Relative => "relative",
        }
    }

    /// The short label shown beside values: `m`, or `relative`.
    pub fn label(self) -> &'static str {
        match self {
            Units::Metres => "m",
            Units::Relative => "relative",
        }
    }

    /// How prompts and viewers describe the values: only metric depth may say metres.
    pub fn describe(self) -> &'static str {
        match self {
            Units::Metres => "depth in metres",
            Units::Relative => "relative depth (unitless; not metres)",
        }
    }
}

impl fmt::Display for Units {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One estimated depth frame: H×W float32 (360×640 after an estimator) and its units.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthFrame {
    /// Depth values, row-major, `data[[y, x]]`.
    pub data: Array2<f32>,
    /// The same values as a float64 file stored them (caches read unresized): the depth
    /// matrix rounds these, as the reference rounds the float64 value itself.
    pub float64: Option<std::sync::Arc<Array2<f64>>>,
    /// Metres or relative.
    pub units: Units,
}

/// One frame of one episode, as the batch job and the runner address it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FrameRef {
    pub episode: EpisodeId,
    /// The time key of the frame.
    pub key: TimeKey,
    /// The RGB JPEG on disk.
    pub image: PathBuf,
}

/// The result of the work done ahead of inference (on a decode thread): a network input, or
/// a depth array that needs no model at all (ground truth, caches).
#[derive(Debug, Clone)]
pub enum Prepared {
    /// An NCHW float32 tensor, resized and normalised for the model.
    Tensor(Array4<f32>),
    /// A finished depth frame.
    Depth(DepthFrame),
}

/// The thread-safe half of an estimator: decoding, resizing and normalising (or reading an
/// npz), so it can run ahead of inference on another thread.
pub trait Prepare: Send + Sync {
    /// Loads and prepares one frame.
    fn prepare(&self, frame: &FrameRef) -> anyhow::Result<Prepared>;
}

/// What an estimator is, for meta.json and messages.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EstimatorInfo {
    /// `onnx`, `ground-truth` or `cache`.
    pub kind: String,
    /// The model file, when there is one.
    pub model: Option<PathBuf>,
    /// The preset name (ONNX models).
    pub preset: Option<String>,
    /// `tract` or `onnxruntime` (ONNX models).
    pub backend: Option<String>,
    /// Execution providers asked for (ONNX Runtime).
    pub execution_providers: Vec<String>,
    /// The network input `[height, width]` (ONNX models).
    pub input_size: Option<[usize; 2]>,
    /// Units of the frames it produces.
    pub units: Units,
}

/// A depth estimator: the part that owns the model and must run on one thread.
pub trait Estimator: Send {
    /// What this estimator is.
    fn info(&self) -> EstimatorInfo;
    /// The preparation half, shareable with a decode thread.
    fn preparer(&self) -> std::sync::Arc<dyn Prepare>;
    /// Turns a prepared frame into a 360×640 depth frame.
    fn estimate(&mut self, prepared: Prepared) -> anyhow::Result<DepthFrame>;

    /// Prepares and estimates one frame on the calling thread.
    fn estimate_frame(&mut self, frame: &FrameRef) -> anyhow::Result<DepthFrame> {
        let prepared = self.preparer().prepare(frame)?;
        self.estimate(prepared)
    }
}
