//! `agrivln misalign`: which cells each depth claim of a run's thoughts points at, what is
//! really there, and which failures followed a mismatch.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::bail;

use agrivln_claims::finder::{FindOptions, find_run};
use agrivln_claims::report::{Format, Listing, render};
use agrivln_claims::source::Override;
use agrivln_core::episode::{Dataset, Episode};
use agrivln_depth::MatrixSize;

/// Arguments of `agrivln misalign`.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Each step's thought (its raw reply when it has none) is read for depth claims:
numbers with a length unit (0.44 m, 44 cm, four metres, half a metre,
1.27-to-1.49 meters, between 2 and 3 m), bounds (less than 1 m, more than 5
m), and numbers without a unit after the word depth, after a direction (left
3.21), under a table header such as Depth (m), or that the printed matrix
holds (the minimum value of 0.54 …). Each is attached to the region words
beside it (left, right, ahead/right ahead/in front, top, bottom, corners, row
3, column 5, cell (3, 8) or [3][8], counted from 0 or 1 as the matrix's shape
and values allow) and to the object the thought names for it: in its clause,
after a connective (0.44 m, so the person ahead …), or in a next sentence that
refers back (This means the stump …). An object the thought denies the value
to (the tank is not at 0.54 m) is not its object; a correction that follows
is.

Each claim is resolved against the matrix the model was sent at that step,
rebuilt from the run's depth source (run.json) with the prompt's sampling and
rounding: the cells printing the value or lying in the range or bound; for a
value written with fewer decimals (~1.1 m) every cell it may be the rounding
of, the named region's first; else the cells holding the nearest value within
max(0.05 m, 5%), marked ≈. Regions: a 3×3 partition of the matrix, and ahead =
the centre columns. Cells are written (row,col) counted from 1, in every
output.

Verdicts: consistent; region mismatch (the named region holds none of the
matched cells); object mismatch (synthetic episodes: the named object is in
view and no cited cell shows it); ambiguous (the value lies in 5 or more of
the 9 regions and nothing narrows it); unresolved (no cell holds the value).
Cases are ranked: the STOP that ended a failed episode (SR 0) with a mismatch
in its thought, then other wrong actions after a mismatch before the episode
was decided, then other mismatches (successful episodes, repeat STOPs), then
ambiguous and unresolved claims; within a tier the larger navigation error
first.

Runs without run.json (the reference tools') on synthetic episodes are read
against their exact depth; otherwise pass --depth-dir (and --matrix when it
was not 16x9).")]
pub struct MisalignArgs {
    /// The dataset the runs were made on.
    #[arg(long, short, value_name = "DATASET")]
    pub dataset: PathBuf,
    /// A run folder; repeat for several.
    #[arg(long = "run", short, value_name = "RUN", required = true, num_args = 1..)]
    pub runs: Vec<PathBuf>,
    /// Output format.
    #[arg(long, short, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    /// How many cases to list, worst first (0: all).
    #[arg(long, value_name = "N", default_value_t = 20)]
    pub limit: usize,
    /// Only episodes whose `{place}_{id}` matches (shell-style, e.g. 'farm_*'); repeatable.
    #[arg(long, value_name = "GLOB")]
    pub episodes: Vec<String>,
    /// The npz folder the runs read their depth from, instead of run.json's.
    #[arg(long, visible_alias = "depth", value_name = "DIR")]
    pub depth_dir: Option<PathBuf>,
    /// The matrix size the prompts printed, instead of run.json's (16x9, 32x18, 64x36).
    #[arg(long, value_name = "COLSxROWS")]
    pub matrix: Option<MatrixSize>,
    /// List every claim, consistent ones too (after the cases), with its cited cells.
    #[arg(long)]
    pub all: bool,
    /// For each case listed: the clause, the words read as value, region and object, the
    /// cells matched, and why the verdict followed.
    #[arg(long)]
    pub explain: bool,
    /// The object marks folder (`agrivln marks`), instead of DATASET/.agrivln-marks: the
    /// object truth of episodes without label maps.
    #[arg(long, value_name = "DIR")]
    pub marks: Option<PathBuf>,
    /// Ask this vision-language model where each object a claim names is, on frames with
    /// neither label maps nor a mark of it (ollama://HOST:PORT/MODEL or
    /// openai://HOST:PORT/v1/MODEL; the key from the environment as for `run --vlm`). Its
    /// answers are kept in the marks folder under grounded/, so each is asked once.
    #[arg(long, value_name = "ADDRESS")]
    pub grounder: Option<String>,
    /// Seconds a --grounder question may take, retries included; a question that takes
    /// longer is warned about and asked again next time.
    #[arg(long, value_name = "SECS", default_value_t = 120, requires = "grounder", value_parser = clap::value_parser!(u64).range(1..=3600))]
    pub grounder_timeout: u64,
    /// The protocol of an http(s):// --grounder address.
    #[arg(long, value_enum, value_name = "API", requires = "grounder")]
    pub grounder_api: Option<agrivln_agent::vlm::Api>,
    /// No progress lines on stderr.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Runs the command.
pub fn run(a: MisalignArgs) -> anyhow::Result<ExitCode> {
    let (dataset, notes) = Dataset::discover(&a.dataset)?;
    for n in notes {
        agrivln_core::say!("{n}");
    }
    let globs = agrivln_agent::batch::shard::globs(&a.episodes)?;
    let chosen = agrivln_agent::batch::shard::select(&dataset.episodes, globs.as_ref(), None);
    if chosen.is_empty() {
        bail!(
            "{}: no episodes{}; pass a folder of {{place}}_{{id}} episodes",
            a.dataset.display(),
            if a.episodes.is_empty() {
                String::new()
            } else {
                format!(" match --episodes {}", a.episodes.join(" "))
            }
        );
    }
    let subset = Dataset {
        root: dataset.root.clone(),
        episodes: chosen,
    };
    let mut failed = false;
    let mut episodes: Vec<Episode> = Vec::new();
    for r in subset.load_all() {
        match r {
            Ok((e, _)) => episodes.push(e),
            Err(e) => {
                agrivln_core::say!("error: {e} (episode left out)");
                failed = true;
            }
        }
    }
    let marks_folder = a
        .marks
        .clone()
        .unwrap_or_else(|| super::marks::default_folder(&a.dataset));
    let grounder = match &a.grounder {
        Some(g) => Some(agrivln_agent::vlm::Endpoint::parse(
            g,
            a.grounder_api,
            agrivln_agent::vlm::Endpoint::key_from_env(),
        )?),
        None => None,
    };
    let mut opts = FindOptions {
        over: Override {
            depth_dir: a.depth_dir.clone(),
            matrix: a.matrix,
        },
        progress: !a.quiet,
        marks: Some(marks_folder.clone()),
        grounded: None,
    };
    let mut runs = Vec::new();
    if let Some(g) = grounder {
        let folder = agrivln_claims::grounding::cache_folder(&marks_folder, &g.model);
        let first: Vec<_> = a
            .runs
            .iter()
            .map(|root| find_run(&episodes, root, &opts))
            .collect::<anyhow::Result<_>>()?;
        let timeout = std::time::Duration::from_secs(a.grounder_timeout);
        super::ground::ground(&first, &episodes, g, &folder, timeout, !a.quiet)?;
        opts.grounded = Some(folder);
    }
    for root in &a.runs {
        let r = find_run(&episodes, root, &opts)?;
        for e in &r.errors {
            agrivln_core::say!("error: {e}");
            failed = true;
        }
        if !r.missing.is_empty() {
            agrivln_core::say!(
                "{}: no predictions for {} episode(s): {}",
                r.name,
                r.missing.len(),
                r.missing
                    .iter()
                    .take(10)
                    .map(|m| m.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        runs.push(r);
    }
    let listing = Listing {
        limit: a.limit,
        all: a.all,
        explain: a.explain,
    };
    agrivln_core::out!("{}", render(&runs, a.format, listing));
    Ok(if failed {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}
