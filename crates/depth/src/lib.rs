//! The MDE module: depth arrays, estimators, depth matrix and depth map.
//!
//! Data flow: a frame goes through an [`Estimator`] (an ONNX model via tract or ONNX
//! Runtime, ground truth, or a cache) to a 360×640 [`DepthFrame`] labelled metres or
//! relative; the runner turns it into a [`DepthMatrix`] for the prompt and/or a depth map
//! ([`render_depth_map`] + [`encode_png`]) for the images.

pub mod cache;
pub mod colormap;
pub mod estimator;
pub mod map;
pub mod matrix;
pub mod npy;
pub mod npz;
pub mod onnx;
pub mod preprocess;
pub mod preset;
pub mod run;
pub mod score;
mod turbo_table;

pub use cache::{DepthMeta, DepthStore, NpzEstimator, ground_truth_source};
pub use colormap::Colormap;
pub use estimator::{DepthFrame, Estimator, EstimatorInfo, FrameRef, Prepare, Prepared, Units};
pub use map::{encode_png, render_depth_map, write_depth_map};
pub use matrix::{DepthMatrix, MatrixError, MatrixSize};
pub use onnx::{Backend, OnnxEstimator, OnnxOptions, Provider};
pub use preset::{OutputKind, Preset};
