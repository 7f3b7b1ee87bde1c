//! `agrivln check`.

use std::path::PathBuf;
use std::process::ExitCode;

use agrivln_core::check::{CheckOptions, check};
use agrivln_core::problem::Severity;

/// Arguments of `agrivln check`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Bounds beyond the A2A format: label times from 0 to 3600 s (one hour), the [STOP] \
segment last; info.json `length` -1 or 0 (unknown) or up to 10000 m. info.json, label.json and \
frames must be regular files (JSON up to 256 MiB, frames up to 64 MiB); only an absent frame is \
\"missing\".

Exit status: 0 when no errors were found (warnings allowed), 1 otherwise."
)]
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
            // Problems quote file content; stdout may be a terminal.
            agrivln_core::outln!("{}", agrivln_core::text::visible_lines(&p.to_string()));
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
    agrivln_core::outln!("{summary}");
    Ok(if errors > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

fn plural(n: usize) -> &'static str {
    if n == 1 { "" } else { "s" }
}

#[cfg(test)]
mod tests {
    use super::*;
    use agrivln_core::episode::info::MAX_LENGTH_METRES;
    use agrivln_core::episode::timekey::MAX_SECONDS;
    use agrivln_core::fsio::FileKind;

    #[test]
    fn the_help_gives_the_bounds_the_code_uses() {
        let mut cmd = <CheckArgs as clap::Args>::augment_args(clap::Command::new("check"));
        let help = cmd.render_long_help().to_string();
        let help = help.split_whitespace().collect::<Vec<_>>().join(" ");
        for bound in [
            format!("0 to {MAX_SECONDS} s"),
            format!("up to {MAX_LENGTH_METRES} m"),
            format!("JSON up to {} MiB", FileKind::Json.limit() >> 20),
            format!("frames up to {} MiB", FileKind::Jpeg.limit() >> 20),
        ] {
            assert!(help.contains(&bound), "{bound:?} not in\n{help}");
        }
    }
}
