//! The A2A dataset: actions, time keys, labels, info, episodes and discovery.

pub mod action;
pub mod dataset;
#[allow(clippy::module_inception)]
pub mod episode;
pub mod id;
pub mod info;
pub mod label;
pub mod timekey;

pub use action::Action;
pub use dataset::{Dataset, EpisodeDir};
pub use episode::{Complexity, Episode};
pub use id::{EpisodeId, Place};
pub use info::Info;
pub use label::{Labels, Segment};
pub use timekey::TimeKey;
