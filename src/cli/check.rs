//! `agrivln check`.

use std::path::PathBuf;
use std::process::ExitCode;

use crate::check::{CheckOptions, check};
use crate::problem::Severity;

/// Arguments of `agrivln check`.
#[derive(Debug, clap::Args)]
#[command(after_help = "Exit status: 0 when no errors were found (warnings allowed), 1 otherwise.")]
pub struct CheckArgs {
    /// The dataset: a folder of {place}_{id} episode folders, or one episode folder.
    pub dataset: PathBuf,
    /// Also check a run folder (repeatable): STL, log, predict, token and evaluate files.
    #[arg(long = "run", value_name = "RUN")]
    pub runs: Vec<PathBuf>,
    /// Decode every frame fully (slow) instead of checking JPEG markers and size.
    #[arg(long)]
    pub decode: bool,
    /// Print errors only, not warnings.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Runs the command.
pub fn run(a: CheckArgs) -> anyhow::Result<ExitCode> {
    let runs: Vec<&std::path::Path> = a.runs.iter().map(PathBuf::as_path).collect();
    let report = check(
        &a.dataset,
        &runs,
        CheckOptions {
            decode_frames: a.decode,
        },
    )?;
    for p in &report.problems.items {
        if !(a.quiet && p.severity == Severity::Warning) {
            println!("{p}");
        }
    }
    let errors = report.problems.errors();
    let warnings = report.problems.warnings();
    let mut summary = format!(
        "checked {} episode{}, {} frame{}",
        report.episodes,
        plural(report.episodes),
        report.frames,
        plural(report.frames)
    );
    if report.runs > 0 {
        summary.push_str(&format!(
            ", {} run{} ({} episode folder{})",
            report.runs,
            plural(report.runs),
            report.run_episodes,
            plural(report.run_episodes)
        ));
    }
    summary.push_str(&format!(
        ": {errors} error{}, {warnings} warning{}",
        plural(errors),
        plural(warnings)
    ));
    println!("{summary}");
    Ok(if errors > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

fn plural(n: usize) -> &'static str {
    if n == 1 { "" } else { "s" }
}
