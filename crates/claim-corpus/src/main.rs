//! `claim-corpus`: generates the labelled corpus of depth-claim thoughts and grades the
//! misalignment finder on it.

use std::process::ExitCode;

use clap::Parser;

use agrivln_claim_corpus::report::{self, Format};
use agrivln_claim_corpus::{Corpus, REGRESSION_SEED, check, score, show};

/// Grades the misalignment finder (`agrivln misalign`) on a labelled corpus of thoughts.
///
/// The corpus is written from synthetic frames with distractors (a plant, post or crate
/// beside the stop while the target stays ahead): every phrasing family of
/// crates/claim-corpus/data/families.toml is filled from every frame, and each number of
/// each thought is labelled — a depth claim with the object it names and whether its value
/// really is that object's (aligned), another object's or in another part of the view
/// (misaligned), or a correct negation; or a number that is no depth claim (a lens, a
/// time, a step, a cell index). The finder runs on each thought with the frame's truth and
/// once without; its findings are matched to labels by overlap with the number.
///
/// Reported, overall and per style and family: recall (claims with a finding), precision
/// (findings on a claim), misaligned claims flagged as a mismatch, aligned claims flagged
/// (false alarms), negations flagged (should be none), and misaligned claims flagged
/// without the truth.
#[derive(Parser, Debug)]
#[command(
    name = "claim-corpus",
    version,
    after_help = "Examples:\n  claim-corpus                          the scores as a table\n  claim-corpus --format markdown        the table of crates/claim-corpus/README.md\n  claim-corpus --family negation-not-at each thought of a family and what was found\n  claim-corpus --seed 2                 a held-out corpus"
)]
struct Args {
    /// Corpus seed: 1 is the regression corpus the tests use; any other seed draws other
    /// frames and fillers, a held-out check.
    #[arg(long, default_value_t = REGRESSION_SEED)]
    seed: u64,
    /// Output format of the scores.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    format: Format,
    /// Print each thought of this family with its labels and the finder's findings.
    #[arg(long, value_name = "NAME")]
    family: Option<String>,
    /// List the families (name, style, what each covers) and exit.
    #[arg(long)]
    list: bool,
    /// Print the labelled corpus as JSON lines, one thought a line, instead of scores.
    #[arg(long)]
    corpus: bool,
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(&args) {
        Ok(out) => {
            print!("{out}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("claim-corpus: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(args: &Args) -> Result<String, String> {
    if args.list {
        let fs = agrivln_claim_corpus::family::builtin()?;
        return Ok(fs
            .iter()
            .map(|f| format!("{:<30} {:<8} {}\n", f.name, f.style.name(), f.covers))
            .collect());
    }
    let corpus = Corpus::generate(args.seed)?;
    let problems = check::check(&corpus);
    if !problems.is_empty() {
        return Err(format!(
            "{} labels disagree with their frames, the first: {}",
            problems.len(),
            problems[0]
        ));
    }
    if args.corpus {
        let mut out = String::new();
        for t in &corpus.thoughts {
            let line = serde_json::to_string(t).map_err(|e| e.to_string())?;
            out.push_str(&line);
            out.push('\n');
        }
        return Ok(out);
    }
    if let Some(name) = &args.family {
        if corpus.family(name).is_none() {
            return Err(format!(
                "there is no family {name:?}; `claim-corpus --list` names the {} families",
                corpus.families.len()
            ));
        }
        return Ok(show::family(&corpus, name));
    }
    Ok(report::render(&corpus, &score(&corpus), args.format))
}
