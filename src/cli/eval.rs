//! `agrivln eval`.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::bail;

use crate::episode::{Dataset, Episode};
use crate::eval::report::{Format, ReportContext, render};
use crate::eval::{EvalOptions, Params, Protocol, evaluate_run};
use crate::run::RunDir;

/// Arguments of `agrivln eval`.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Protocols:
  a2a     exactly the reference evaluator: the stop scan runs from 2.0 s to the label stop, so a
          [STOP] before 2.0 s or after the label stop is never seen, and an episode that never
          stops (no_stop) scores NE 0.
  strict  the same judge and window, but a [STOP] counts at any step, a stop past the label
          stop adds the FORWARD steps taken after it to NE, and no_stop is scored with the
          forward path still ahead of the robot as NE (never a success).

Dataset episodes without a folder in a run count as failures and are named on stderr.")]
pub struct EvalArgs {
    /// The dataset the runs were made on.
    #[arg(long, short, value_name = "DATASET")]
    pub dataset: PathBuf,
    /// A run folder (one {place}_{id} folder per episode); repeat or list several.
    #[arg(long = "run", short, value_name = "RUN", required = true, num_args = 1..)]
    pub runs: Vec<PathBuf>,
    /// Output format.
    #[arg(long, short, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    /// Write evaluate.json into each episode's run folder and fill `judge` in predict.json,
    /// as the reference does.
    #[arg(long)]
    pub write_evaluate: bool,
    /// Evaluation rules.
    #[arg(long, value_enum, default_value_t = Protocol::A2a)]
    pub protocol: Protocol,
}

/// Runs the command.
pub fn run(a: EvalArgs) -> anyhow::Result<ExitCode> {
    let (dataset, notes) = Dataset::discover(&a.dataset)?;
    for n in notes {
        eprintln!("{n}");
    }
    let mut episodes: Vec<Episode> = Vec::with_capacity(dataset.episodes.len());
    let mut bad = Vec::new();
    for r in dataset.load_all() {
        match r {
            Ok((ep, _)) => episodes.push(ep),
            Err(e) => bad.push(e),
        }
    }
    if !bad.is_empty() {
        for e in &bad {
            eprintln!("error: {e}");
        }
        bail!(
            "{} episode{} of {} cannot be evaluated; fix the files above (`agrivln check {}` lists every problem)",
            bad.len(),
            if bad.len() == 1 { "" } else { "s" },
            a.dataset.display(),
            a.dataset.display()
        );
    }
    let opts = EvalOptions {
        protocol: a.protocol,
        write_evaluate: a.write_evaluate,
        params: Params::default(),
    };
    let mut evaluations = Vec::new();
    let mut failed = false;
    for root in &a.runs {
        let run = RunDir::open(root)?;
        let ev = evaluate_run(&episodes, &run, &opts);
        for w in &ev.warnings {
            eprintln!("{w}");
        }
        if !ev.missing.is_empty() {
            eprintln!(
                "warning: {}: no folder for {} of {} dataset episodes, scored as failures: {}",
                root.display(),
                ev.missing.len(),
                episodes.len(),
                list(&ev.missing)
            );
        }
        if !ev.unknown.is_empty() {
            eprintln!(
                "warning: {}: {} episode folder{} not in the dataset, not scored: {}",
                root.display(),
                ev.unknown.len(),
                if ev.unknown.len() == 1 {
                    " is"
                } else {
                    "s are"
                },
                list(&ev.unknown)
            );
        }
        for e in &ev.errors {
            eprintln!("error: {e}");
            failed = true;
        }
        evaluations.push(ev);
    }
    let ctx = ReportContext {
        dataset: a.dataset.display().to_string(),
        protocol: a.protocol,
    };
    print!("{}", render(a.format, &evaluations, &ctx));
    if failed {
        eprintln!(
            "error: some run files could not be read or written (listed above); their episodes were scored as failures"
        );
        return Ok(ExitCode::from(1));
    }
    if a.write_evaluate {
        let n: usize = evaluations
            .iter()
            .map(|e| e.scores.len() - e.missing.len())
            .sum();
        eprintln!(
            "wrote evaluate.json and judges for {n} episode folder{}",
            if n == 1 { "" } else { "s" }
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn list(ids: &[crate::episode::EpisodeId]) -> String {
    const SHOWN: usize = 12;
    let mut s: Vec<String> = ids.iter().take(SHOWN).map(ToString::to_string).collect();
    if ids.len() > SHOWN {
        s.push(format!("… and {} more", ids.len() - SHOWN));
    }
    s.join(", ")
}
