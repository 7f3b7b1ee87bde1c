//! Run folders: the files a method writes per episode (STL, log, predict, token, evaluate),
//! read and written in the reference's shapes, every write atomic.

pub mod dir;
pub mod endpoint;
pub mod evaluate;
mod in_the_way;
pub mod lock;
pub mod log;
pub mod manifest;
pub mod predict;
pub(crate) mod record;
pub mod resume;
pub mod shards;
pub mod status;
pub mod stl;
pub mod token;
pub mod unfinished;
pub mod writer;
pub mod written_on;

pub use dir::{EpisodeRun, EvalRun, RunDir, names};
pub use evaluate::{EvaluateFile, StopType};
pub use lock::{Claim, EpisodeLock};
pub use log::{LogEntry, StepState, SubtaskState};
pub use manifest::RunManifest;
pub use predict::{Prediction, PredictionCore};
pub use status::{RunStatus, STATUS_FILE};
pub use stl::Subtask;
pub use token::TokenEntry;
pub use writer::Writer;
