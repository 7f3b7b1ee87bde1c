//! The command line: clap definitions and dispatch.

pub mod annotate;
mod args;
mod cache;
mod check;
mod depth;
mod eval;
mod figure;
mod ground;
mod marks;
mod misalign;
mod numbers;
mod prompts;
pub mod run;
pub(crate) mod signals;
mod synth;
pub mod view;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// agrivln: inspect, run and evaluate agricultural Vision-and-Language Navigation (A2A).
#[derive(Debug, Parser)]
#[command(name = "agrivln", version, about, long_about = None)]
pub struct Cli {
    /// What to do (default: `view episodes --run sample-runs/depth-rule` on the first
    /// episode, when both folders are in the current directory; else `view episodes`).
    #[command(subcommand)]
    pub command: Option<Command>,
    /// Size budget of the ground-truth depth cache, like 4G or 500M (default: $AGRIVLN_CACHE_MAX, else 4G).
    #[arg(long, global = true, value_name = "SIZE", value_parser = agrivln_synth::cache_budget::parse_size)]
    pub cache_max: Option<u64>,
    /// How the default view looks (`agrivln --protocol sixel` is `agrivln view --protocol
    /// sixel`).
    #[command(flatten)]
    pub display: view::DisplayArgs,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Validate an A2A dataset (and run folders): every problem with file and entry.
    Check(check::CheckArgs),
    /// Score run folders exactly as the A2A reference does (SR, NE, ISR, tokens) and print
    /// the paper's tables.
    Eval(eval::EvalArgs),
    /// Write synthetic A2A episodes (six scenes, exact depth) for demos and tests.
    Synth(synth::SynthArgs),
    /// Monocular depth: estimate (ONNX via tract or ONNX Runtime), render maps, print
    /// matrices, score against ground truth.
    Depth(depth::DepthArgs),
    /// Inspect episodes and runs in the terminal: frames, depth, thoughts, timeline
    /// (the default command).
    View(view::ViewArgs),
    /// Run a method (VLM or baseline) over a dataset, writing a run folder step by step.
    Run(Box<run::RunArgs>),
    /// Annotate episodes by hand for the human baseline: one action per frame, saved at
    /// once as a run folder, resumable.
    Annotate(annotate::AnnotateArgs),
    /// Prompt folders for `run --prompts`: `prompts import REF_DIR --out DIR` reads the
    /// reference implementation's texts from your own checkout.
    Prompts(prompts::PromptsArgs),
    /// The agrivln cache (ground-truth depth, ONNX estimates): `info`, `clear`, `trim`.
    Cache(cache::CacheArgs),
    /// Figures for papers and slides: a step (frame, depth map, matrix, thought, action vs
    /// label), a strip of steps, or the episode as a GIF; SVG or PNG.
    Figure(Box<figure::FigureArgs>),
    /// Find misalignment: which matrix cells each depth claim of a run's thoughts cites,
    /// what is really there, and which failures followed a mismatch.
    Misalign(misalign::MisalignArgs),
    /// Object marks for episodes without label maps: where a named object is on a frame,
    /// read by `misalign` (`marks add`, `list`, `remove`).
    Marks(marks::MarksArgs),
}

/// Parses the arguments, runs the command and maps failures to one clear line on stderr.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    // Checked before any work, so a bad value is one sentence at once, not a surprise later.
    match cli.cache_max {
        Some(b) => agrivln_synth::cache_budget::set_budget(b),
        None => {
            if let Err(e) = agrivln_synth::cache_budget::budget() {
                agrivln_core::say!("error: {e}");
                return ExitCode::from(2);
            }
        }
    }
    let result = match cli.command {
        Some(Command::Check(a)) => check::run(a),
        Some(Command::Eval(a)) => eval::run(a),
        Some(Command::View(a)) => view::run(a),
        Some(Command::Synth(a)) => synth::run(a),
        Some(Command::Depth(a)) => depth::run(a),
        Some(Command::Run(a)) => run::run(*a),
        Some(Command::Annotate(a)) => annotate::run(a),
        Some(Command::Prompts(a)) => prompts::run(a),
        Some(Command::Cache(a)) => cache::run(a),
        Some(Command::Figure(a)) => figure::run(*a),
        Some(Command::Misalign(a)) => misalign::run(a),
        Some(Command::Marks(a)) => marks::run(a),
        None => view::run(view::ViewArgs::first_look(cli.display)),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            agrivln_core::say!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}
