//! The command line: clap definitions and dispatch.

mod check;
mod eval;
mod run;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// agrivln: inspect, run and evaluate agricultural Vision-and-Language Navigation (A2A).
#[derive(Debug, Parser)]
#[command(name = "agrivln", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Validate an A2A dataset (and run folders): every problem with file and entry.
    Check(check::CheckArgs),
    /// Score run folders exactly as the A2A reference does (SR, NE, ISR, tokens) and print
    /// the paper's tables.
    Eval(eval::EvalArgs),
    /// Run a method (VLM or baseline) over a dataset, writing a run folder step by step.
    Run(Box<run::RunArgs>),
}

/// Parses the arguments, runs the command and maps failures to one clear line on stderr.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Check(a) => check::run(a),
        Command::Eval(a) => eval::run(a),
        Command::Run(a) => run::run(*a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}
