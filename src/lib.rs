//! agrivln: a terminal tool for agricultural Vision-and-Language Navigation research on the
//! A2A benchmark — dataset and run formats, the exact A2A evaluator, and the command line.

pub mod agent;
pub mod annotate;
pub mod batch;
pub mod check;
pub mod cli;
pub mod depth;
pub mod episode;
pub mod eval;
pub mod fsio;
pub mod jpeg;
pub mod notice;
pub mod numeric;
pub mod problem;
pub mod pyfloat;
pub mod run;
pub mod stats;
pub mod synth;
pub mod tui;
