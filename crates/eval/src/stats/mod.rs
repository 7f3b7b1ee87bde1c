//! Uncertainty and significance for the evaluator's tables: percentile-bootstrap confidence
//! intervals of per-episode means, paired comparisons of two runs on the same episodes, and
//! the exact McNemar test for success rates. Pure functions of their inputs and a seed: the
//! same seed gives the same intervals on every machine and with any number of threads.

mod bootstrap;
mod mcnemar;
mod rng;
mod sign_flip;

pub use bootstrap::{Interval, ResampledMeans, resample_means};
pub use mcnemar::{McNemar, mcnemar_exact};
pub use rng::Rng;
pub use sign_flip::sign_flip_p;
