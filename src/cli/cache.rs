//! `agrivln cache`: what the cache holds, and emptying or trimming it.

use std::path::Path;
use std::process::ExitCode;

use anyhow::bail;

use agrivln_core::fsio::{self, human_bytes};
use agrivln_synth::cache_budget::{self, DEFAULT_BUDGET, ENV, GROUND_TRUTH_DIR};
use agrivln_synth::cache_root;

/// Where ONNX estimates made ahead by `run --estimator PRESET` land below the cache root.
const ESTIMATES_DIR: &str = "depth";

/// Arguments of `agrivln cache`.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
The cache is $AGRIVLN_CACHE, else $XDG_CACHE_HOME/agrivln, else ~/.cache/agrivln. It holds:
  ground-truth/  exact depth of synthetic episodes (about 0.9 MB a frame), rendered again on
                 demand in about 50 ms: capped by a budget (AGRIVLN_CACHE_MAX or --cache-max,
                 like 4G or 500M; default 4G), least recently used files removed first.
  depth/         ONNX depth estimated ahead by `run --estimator PRESET`: minutes to hours to
                 recompute, so never evicted; `cache clear --all` removes it.")]
pub struct CacheArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: CacheCommand,
}

/// `cache` subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum CacheCommand {
    /// Show where the cache is, what it holds and its budget.
    Info,
    /// Remove the ground-truth depth (and leftovers of killed processes).
    Clear {
        /// Also remove ONNX estimates (expensive to recompute) and everything else.
        #[arg(long)]
        all: bool,
    },
    /// Evict least recently used ground-truth files now, down to the budget.
    Trim {
        /// The size to trim to (like 2G, 500M); default: the budget.
        #[arg(long, value_name = "SIZE", value_parser = parse_size)]
        max: Option<u64>,
    },
}

fn parse_size(s: &str) -> Result<u64, String> {
    cache_budget::parse_size(s)
}

/// Runs the command.
pub fn run(a: CacheArgs) -> anyhow::Result<ExitCode> {
    let root = cache_root();
    if root.exists() && !root.is_dir() {
        bail!(
            "{}: the cache is a file, not a folder: remove it or point AGRIVLN_CACHE at a folder",
            root.display()
        );
    }
    match a.command {
        CacheCommand::Info => info(&root),
        CacheCommand::Clear { all } => clear(&root, all),
        CacheCommand::Trim { max } => {
            let target = match max {
                Some(m) => m,
                None => cache_budget::budget().map_err(anyhow::Error::msg)?,
            };
            let t = cache_budget::trim(&root.join(GROUND_TRUTH_DIR), target);
            agrivln_core::outln!(
                "removed {} file{} ({}) of ground-truth depth from {}; {} left (target {})",
                t.files,
                plural(t.files),
                human_bytes(t.freed),
                root.join(GROUND_TRUTH_DIR).display(),
                human_bytes(t.left),
                human_bytes(target)
            );
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn plural(n: usize) -> &'static str {
    if n == 1 { "" } else { "s" }
}

fn budget_source() -> &'static str {
    if cache_budget::overridden() {
        return "--cache-max";
    }
    match std::env::var(ENV) {
        Ok(v) if !v.trim().is_empty() => ENV,
        _ => "default",
    }
}

/// Leftovers of killed processes anywhere below `dir`.
fn leftovers_below(dir: &Path) -> fsio::Leftovers {
    let mut found = fsio::stale_temps(dir);
    if let Ok(list) = std::fs::read_dir(dir) {
        for ent in list.flatten() {
            let is_temp = ent
                .file_name()
                .to_str()
                .and_then(fsio::temp_owner)
                .is_some();
            if !is_temp && ent.file_type().is_ok_and(|t| t.is_dir()) {
                found.extend(leftovers_below(&ent.path()));
            }
        }
    }
    found
}

fn info(root: &Path) -> anyhow::Result<ExitCode> {
    let budget = cache_budget::budget().map_err(anyhow::Error::msg)?;
    agrivln_core::outln!("cache: {}", root.display());
    if !root.is_dir() {
        agrivln_core::outln!("  empty (the folder is made on first use)");
    }
    let (gt, gt_files) = cache_budget::usage(&root.join(GROUND_TRUTH_DIR));
    agrivln_core::outln!(
        "ground-truth/: {} in {gt_files} file{} of {} budget ({}{}); least recently used files are removed past it",
        human_bytes(gt),
        plural(gt_files),
        human_bytes(budget),
        budget_source(),
        if budget == DEFAULT_BUDGET && budget_source() == "default" {
            ", set AGRIVLN_CACHE_MAX or --cache-max to change it"
        } else {
            ""
        }
    );
    let estimates = root.join(ESTIMATES_DIR);
    let mut folders: Vec<_> = std::fs::read_dir(&estimates)
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
        .map(|e| e.path())
        .collect();
    folders.sort();
    let sizes: Vec<(u64, usize)> = folders.iter().map(|f| cache_budget::usage(f)).collect();
    agrivln_core::outln!(
        "depth/: {} of ONNX estimates in {} folder{}, never evicted (expensive to recompute; `agrivln cache clear --all` removes them)",
        human_bytes(sizes.iter().map(|s| s.0).sum()),
        folders.len(),
        plural(folders.len())
    );
    for (f, (bytes, n)) in folders.iter().zip(&sizes) {
        agrivln_core::outln!(
            "  {}: {} in {n} file{}",
            f.file_name().unwrap_or_default().to_string_lossy(),
            human_bytes(*bytes),
            plural(*n)
        );
    }
    let left = leftovers_below(root);
    if !left.is_empty() {
        agrivln_core::outln!(
            "{} left by interrupted agrivln processes: `agrivln cache clear` removes them",
            left.describe()
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// Files agrivln writes into its cache folders: depth arrays, maps, meta.json and
/// temporary files. `clear` removes only these, so a cache root pointed at the wrong folder
/// (a dataset, a home) loses nothing else.
fn is_cache_file(name: &str) -> bool {
    name.ends_with(".npz")
        || name.ends_with(".png")
        || name == "meta.json"
        || name.ends_with(".tmp-agrivln")
}

/// Removes the cache files below `dir` (links are not followed) and then the folders left
/// empty; returns bytes and files removed and how many other files were left.
fn remove_cache_files(dir: &Path) -> anyhow::Result<(u64, usize, usize)> {
    let mut out = (0u64, 0usize, 0usize);
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(out);
    };
    for ent in entries.flatten() {
        let p = ent.path();
        let Ok(t) = ent.file_type() else { continue };
        if t.is_dir() {
            let (b, n, f) = remove_cache_files(&p)?;
            out = (out.0 + b, out.1 + n, out.2 + f);
            // Only succeeds when nothing is left in it.
            let _ = std::fs::remove_dir(&p);
        } else if is_cache_file(&ent.file_name().to_string_lossy()) {
            let len = ent.metadata().map_or(0, |m| m.len());
            std::fs::remove_file(&p)
                .map_err(|e| anyhow::anyhow!("{}: cannot be removed ({e})", p.display()))?;
            out = (out.0 + len, out.1 + 1, out.2);
        } else {
            out.2 += 1;
        }
    }
    Ok(out)
}

fn clear(root: &Path, all: bool) -> anyhow::Result<ExitCode> {
    if !root.is_dir() {
        agrivln_core::outln!("{}: the cache is empty", root.display());
        return Ok(ExitCode::SUCCESS);
    }
    let mut dirs = vec![root.join(GROUND_TRUTH_DIR)];
    if all {
        dirs.push(root.join(ESTIMATES_DIR));
    }
    let mut freed = (0u64, 0usize, 0usize);
    for d in &dirs {
        let (b, n, f) = remove_cache_files(d)?;
        let _ = std::fs::remove_dir(d);
        freed = (freed.0 + b, freed.1 + n, freed.2 + f);
    }
    let left = leftovers_below(root);
    for (p, _) in &left.items {
        let _ = std::fs::remove_dir_all(p).or_else(|_| std::fs::remove_file(p));
    }
    agrivln_core::outln!(
        "removed {} in {} file{} of {} from {}{}",
        human_bytes(freed.0),
        freed.1,
        plural(freed.1),
        if all {
            "ground-truth depth and ONNX estimates"
        } else {
            "ground-truth depth"
        },
        root.display(),
        if left.is_empty() {
            String::new()
        } else {
            format!(" and {} of interrupted processes", left.describe())
        }
    );
    if freed.2 > 0 {
        agrivln_core::outln!(
            "left {} file{} that agrivln did not write (only .npz, .png and meta.json files are removed)",
            freed.2,
            plural(freed.2)
        );
    }
    if !all {
        let (kept, _) = cache_budget::usage(&root.join(ESTIMATES_DIR));
        if kept > 0 {
            agrivln_core::outln!(
                "kept {} of ONNX estimates in {} (expensive to recompute): pass --all to remove them too",
                human_bytes(kept),
                root.join(ESTIMATES_DIR).display()
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
