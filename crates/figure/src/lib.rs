//! Figures for papers and slides, all drawn as one SVG document and rendered to PNG from it
//! (crates/figure/src/render.rs) with the shipped font (crates/figure/src/font.rs):
//!
//! - [`step_figure`]: one step — frame, depth map with colour bar, depth matrix, actions
//!   against the labels with the judge, thoughts (claim spans marked when given);
//! - [`strip::strip_figure`]: frames over time with each step's action and label;
//! - [`animate::write_gif`]: the episode as a GIF;
//! - [`plot::plot_figure`]: `eval --plot`, per-scene and per-split bars with the evaluator's
//!   intervals and the NE and stop-time distributions.
//!
//! Where this sits among the modules: docs/architecture.md, "Module map". The same inputs
//! give the same bytes: numbers are written at fixed precision, nothing
//! depends on the clock, the machine or its fonts.

pub mod animate;
pub mod claims;
pub mod font;
pub mod output;
pub mod panels;
pub mod plot;
pub mod render;
pub mod source;
pub mod step;
pub mod strip;
pub mod svg;
pub mod theme;
pub mod wrap;

pub use output::{Figure, Format};
pub use source::{DepthChoice, EpisodeData, FigureRun};
pub use step::{Panels, StepOptions, step_figure};
pub use theme::Look;
pub use wrap::Mark;
