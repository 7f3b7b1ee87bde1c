//! Human-baseline annotation: an annotator steps through an episode's frames and enters one
//! action per 0.2 s step. The [`Session`] holds the state and saves every change at once as
//! an ordinary run folder, so quitting or a crash loses nothing and reopening resumes.

mod session;

pub use session::{ANNOTATOR_FIELD, Outcome, Session, StepRecord, WALL_TIME_FIELD};
