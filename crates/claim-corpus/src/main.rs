//! `claim-corpus`: generates the labelled corpus of depth-claim thoughts and grades the
//! misalignment finder on it.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Parser;

use agrivln_claim_corpus::report::{self, Format};
use agrivln_claim_corpus::{Corpus, REGRESSION_SEED, check, rank, score, show};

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
    args_conflicts_with_subcommands = true,
    after_help = "Examples:\n  claim-corpus                          the scores as a table\n  claim-corpus --format markdown        the table of crates/claim-corpus/README.md\n  claim-corpus --family negation-not-at each thought of a family and what was found\n  claim-corpus --seed 2                 a held-out corpus\n  claim-corpus rank                     how misalign ranks its cases"
)]
struct Args {
    #[command(subcommand)]
    command: Option<Command>,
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

#[derive(clap::Subcommand, Debug)]
enum Command {
    /// Grades how `agrivln misalign` ranks its cases: writes a synthetic dataset with
    /// distractors and an MDE run on it where each episode is one scenario with a known
    /// cause (a STOP short of the target after a misaligned claim, one after aligned claims,
    /// a successful STOP after a misaligned claim, a wrong action after one and repeat
    /// STOPs, no STOP, no claims), runs the finder on them as `agrivln misalign --format
    /// json` does, and prints how many of the failing misaligned STOPs rank in the top
    /// tier, precision@k (k: their number), @5 and @10, and where each ranks.
    Rank(RankArgs),
}

#[derive(clap::Args, Debug)]
struct RankArgs {
    /// Draw seed: 1 is the regression draw the tests use; any other a held-out one.
    #[arg(long, default_value_t = REGRESSION_SEED)]
    seed: u64,
    /// Episodes to write.
    #[arg(long, default_value_t = rank::DEFAULT_EPISODES as u64, value_parser = clap::value_parser!(u64).range(1..=rank::MAX_EPISODES as u64))]
    episodes: u64,
    /// Keep the dataset and the run in DIR (a new or empty folder) instead of a temporary
    /// folder, to open them with `agrivln misalign` or the viewer.
    #[arg(long, value_name = "DIR")]
    keep: Option<PathBuf>,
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
    if let Some(Command::Rank(r)) = &args.command {
        return rank_run(r);
    }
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

fn rank_run(a: &RankArgs) -> Result<String, String> {
    let (root, temporary) = match &a.keep {
        Some(d) => {
            if d.exists() && !d.is_dir() {
                return Err(format!(
                    "{} is not a folder; name a new or empty folder for --keep",
                    d.display()
                ));
            }
            if std::fs::read_dir(d).is_ok_and(|mut e| e.next().is_some()) {
                return Err(format!(
                    "{} is not empty; name a new or empty folder for --keep",
                    d.display()
                ));
            }
            (d.clone(), false)
        }
        None => (
            std::env::temp_dir().join(format!("claim-corpus-rank-{}", std::process::id())),
            true,
        ),
    };
    let out = rank_in(&root, a);
    if temporary {
        let _ = std::fs::remove_dir_all(&root);
    }
    out
}

fn rank_in(root: &Path, a: &RankArgs) -> Result<String, String> {
    let made = rank::write(root, a.seed, a.episodes as usize)?;
    let report = rank::misalign_json(&made)?;
    let figures = rank::measure(&made, &report)?;
    let mut s = rank::render(&figures);
    if a.keep.is_some() {
        s.push_str(&format!(
            "\nKept in {}: agrivln misalign --dataset {} --run {} --format json --limit 0 gives the report these figures come from; scenarios.json says what each episode was made to show.\n",
            root.display(),
            made.dataset.display(),
            made.run.display()
        ));
    }
    Ok(s)
}
