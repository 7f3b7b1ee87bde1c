//! The navigating agent: prompts, reply parsing, the subtask state machine, policies, the
//! subtask-list generator, chat clients and the per-episode loop.

pub mod annotate;
pub mod batch;
pub mod episode_loop;
pub mod inputs;
pub mod mde;
pub mod policy;
pub mod prompt;
pub mod prompt_import;
pub(crate) mod prompt_literal;
pub mod reply;
pub mod stl;
pub mod subtasks;
pub mod vlm;

pub use episode_loop::{
    Cancel, EpisodeEvent, EpisodeJob, EventSink, LoopOptions, failed_status, run_episode,
};
pub use inputs::{DepthInputs, DepthUnits, NoDepth};
pub use policy::{Decision, Policy};
