//! Synthetic A2A episodes with exact depth (`agrivln synth`).
//!
//! A procedural scene model (farm, greenhouse, forest, mountain, garden, village) is ray
//! cast from A2A's robot camera: 0.38 m above the ground, a pinhole with a
//! [`HFOV_DEGREES`]° horizontal field of view, 1280×720 frames every 0.2 s. The robot walks
//! at 1.3 m/s and rotates in place at [`ROTATION_DEGREES_PER_SECOND`]°/s.
//!
//! **Depth** is metric depth along the camera's optical axis (z-depth, what depth models
//! output), not the distance along each ray; it is rendered directly at 360×640 (the frame
//! resized as docs/a2a-format.md, "Depth folders", says) and capped at [`SKY_DEPTH`] m for the
//! sky and anything farther, so it is never inf or NaN.
//!
//! Everything is a pure function of an episode's [`SynthSpec`] (stored in info.json under
//! `"synth"`): the same seed gives the same bytes on any machine and thread count.

pub(crate) mod bvh;
pub mod cache_budget;
pub mod cache_tag;
pub mod camera;
pub mod class;
pub mod distractors;
pub mod geometry;
pub mod ground_truth;
pub mod instruction;
pub mod labels;
pub mod layout;
pub(crate) mod material;
pub mod math;
pub(crate) mod props;
pub mod render;
pub mod rng;
pub mod scene;
pub mod scenes;
pub mod spec;
pub(crate) mod synthetic_depth;
pub mod trajectory;
pub mod writer;

pub use camera::{CAMERA_HEIGHT, Camera, HFOV_DEGREES};
pub use ground_truth::{GroundTruth, cache_root, ground_truth_depth};
pub use render::{SKY_DEPTH, render_depth, render_rgb};
pub use spec::{DEPTH_SHAPE, FRAME_SIZE, SynthEpisode, SynthSpec, VERSION};
pub use synthetic_depth::{SyntheticEstimator, SyntheticTruth, SyntheticTruthSet};
pub use trajectory::{ROTATION_DEGREES_PER_SECOND, SPEED};
