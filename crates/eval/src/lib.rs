//! The A2A evaluation protocol (docs/a2a-format.md, "Evaluation protocol"): judge, stop scan,
//! NE/SR, ISR, token usage, aggregates and reports.

pub mod aggregate;
pub mod agreement;
pub mod episode;
pub mod judge;
pub mod metrics;
pub mod params;
pub mod report;
pub mod run;
pub mod scan;
pub mod stats;
pub mod uncertainty;

pub use aggregate::{Aggregate, Splits};
pub use episode::{EpisodeScore, score_actions, score_episode};
pub use params::{Params, Protocol};
pub use run::{EvalOptions, RunEvaluation, evaluate_run, evaluate_shards, interrupt, interrupted};
