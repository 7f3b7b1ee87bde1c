//! `agrivln cache`: what the cache holds, and emptying or trimming it.

use std::path::Path;
use std::process::ExitCode;

use anyhow::bail;

use agrivln_core::fsio::{self, human_bytes};
use agrivln_synth::cache_budget::{self, DEFAULT_BUDGET, ENV, GROUND_TRUTH_DIR};
use agrivln_synth::cache_root;
use agrivln_synth::cache_tag::{self, ESTIMATES_DIR, MARKER, Standing};

/// Arguments of `agrivln cache`.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
The cache is $AGRIVLN_CACHE, else $XDG_CACHE_HOME/agrivln, else ~/.cache/agrivln. It holds:
  ground-truth/  exact depth of synthetic episodes (about 0.9 MB a frame), rendered again on
                 demand in a fraction of a second: capped by a budget (AGRIVLN_CACHE_MAX or
                 --cache-max, like 4G or 500M; default 4G), least recently used files
                 removed first.
  depth/         ONNX depth estimated ahead by `run --estimator PRESET`: minutes to hours to
                 recompute, so never evicted; `cache clear --all` removes it.
The cache marks its root with CACHEDIR.TAG (https://bford.info/cachedir/; backup tools skip
it). `clear` and `trim` remove only files the cache writes, never follow links (a link is
removed itself, not what it points to), and refuse a folder without the mark unless it holds
only the cache's own layout (an earlier version's cache, then marked) or --adopt is given.
A cache that cannot be written (a full disk) is one warning; commands go on without it.")]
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
        /// Treat the folder as agrivln's cache although it has no CACHEDIR.TAG and holds
        /// other files (writes the tag first); still only the cache's own files go.
        #[arg(long)]
        adopt: bool,
    },
    /// Evict least recently used ground-truth files now, down to the budget.
    Trim {
        /// The size to trim to (like 2G, 500M); default: the budget.
        #[arg(long, value_name = "SIZE", value_parser = parse_size)]
        max: Option<u64>,
        /// As for `clear`: treat an unmarked folder as the cache.
        #[arg(long)]
        adopt: bool,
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
        CacheCommand::Clear { all, adopt } => clear(&root, all, adopt),
        CacheCommand::Trim { max, adopt } => {
            let target = match max {
                Some(m) => m,
                None => cache_budget::budget().map_err(anyhow::Error::msg)?,
            };
            guard(&root, adopt)?;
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

/// Whether `p` is a folder itself, not a link to one.
fn real_dir(p: &Path) -> bool {
    std::fs::symlink_metadata(p).is_ok_and(|m| m.is_dir())
}

/// Leftovers of killed processes in the cache: at its root and below its two folders
/// (a root that is some other folder by mistake is not searched through).
fn leftovers_of(root: &Path) -> fsio::Leftovers {
    let mut found = fsio::stale_temps(root);
    for d in [GROUND_TRUTH_DIR, ESTIMATES_DIR] {
        if real_dir(&root.join(d)) {
            found.extend(leftovers_below(&root.join(d)));
        }
    }
    found
}

/// Leftovers of killed processes anywhere below `dir` (links not followed).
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
    match cache_tag::standing(root) {
        Standing::Absent => {
            agrivln_core::outln!("  empty (the folder is made on first use)")
        }
        Standing::Marked => {}
        Standing::Adoptable => agrivln_core::outln!(
            "  no {MARKER} yet (an earlier version's cache, holding only the cache's own files): the next write or `agrivln cache clear` marks it"
        ),
        Standing::Foreign(what) => agrivln_core::outln!(
            "  not marked as agrivln's cache: no {MARKER} of agrivln's, and it {what}; `cache clear` and `cache trim` refuse it (pass --adopt if it really is the cache)"
        ),
    }
    for d in [GROUND_TRUTH_DIR, ESTIMATES_DIR] {
        let p = root.join(d);
        if let Ok(target) = std::fs::read_link(&p) {
            agrivln_core::outln!(
                "  {d}/ is a link to {}: the cache never follows links, so nothing there is counted, trimmed or cleared (`cache clear` removes the link itself)",
                target.display()
            );
        }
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
    let listed = real_dir(&estimates).then(|| std::fs::read_dir(&estimates));
    let mut folders: Vec<_> = listed
        .into_iter()
        .flatten()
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
    let left = leftovers_of(root);
    if !left.is_empty() {
        agrivln_core::outln!(
            "{} left by interrupted agrivln processes: `agrivln cache clear` removes them",
            left.describe()
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// Files agrivln writes into its cache folders: the depth arrays and maps eviction knows
/// (`cache_budget::is_cached_file`) and the ONNX estimates' meta.json. `clear` removes only
/// these (and temporary files of dead writers), so a cache root pointed at the wrong folder
/// (a dataset, a home) loses nothing else.
fn is_cache_file(name: &str) -> bool {
    cache_budget::is_cached_file(name) || name == "meta.json"
}

/// What [`remove_cache_files`] did.
#[derive(Debug, Default, Clone, Copy)]
struct Removed {
    bytes: u64,
    files: usize,
    /// Links removed themselves (what they point to is left alone).
    links: usize,
    /// Files left because agrivln did not write them.
    others: usize,
}

impl Removed {
    fn add(&mut self, o: Removed) {
        self.bytes += o.bytes;
        self.files += o.files;
        self.links += o.links;
        self.others += o.others;
    }
}

fn remove(p: &Path) -> anyhow::Result<()> {
    match std::fs::remove_file(p) {
        // Evicted or cleared by another process meanwhile: gone all the same.
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            bail!("{}: cannot be removed ({e})", p.display())
        }
        _ => Ok(()),
    }
}

/// Removes the cache files below `dir` and then the folders left empty. Links are never
/// followed, `dir` itself included: a link is removed, never what it points to (a user's
/// pictures behind a linked `ground-truth/`). Temporary files of running writers stay,
/// or their rename would fail.
fn remove_cache_files(dir: &Path) -> anyhow::Result<Removed> {
    let mut out = Removed::default();
    let Ok(meta) = std::fs::symlink_metadata(dir) else {
        return Ok(out);
    };
    if meta.file_type().is_symlink() {
        remove(dir)?;
        out.links += 1;
        return Ok(out);
    }
    if !meta.is_dir() {
        return Ok(out);
    }
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(out);
    };
    let stale: Vec<_> = fsio::stale_temps(dir)
        .items
        .into_iter()
        .map(|(p, _)| p)
        .collect();
    for ent in entries.flatten() {
        let p = ent.path();
        let name = ent.file_name().to_string_lossy().into_owned();
        let Ok(t) = ent.file_type() else { continue };
        if t.is_symlink() {
            remove(&p)?;
            out.links += 1;
        } else if fsio::temp_owner(&name).is_some() {
            if stale.contains(&p) {
                let len = ent.metadata().map_or(0, |m| m.len());
                let _ = std::fs::remove_dir_all(&p).or_else(|_| std::fs::remove_file(&p));
                out.bytes += len;
                out.files += 1;
            }
        } else if t.is_dir() {
            out.add(remove_cache_files(&p)?);
            // Only succeeds when nothing is left in it.
            let _ = std::fs::remove_dir(&p);
        } else if t.is_file() && is_cache_file(&name) {
            let len = ent.metadata().map_or(0, |m| m.len());
            remove(&p)?;
            out.bytes += len;
            out.files += 1;
        } else {
            out.others += 1;
        }
    }
    Ok(out)
}

/// Refuses to remove anything below a root that is not known to be the cache (see
/// `agrivln_synth::cache_tag`); marks an earlier version's cache, or any folder with
/// `--adopt`.
fn guard(root: &Path, adopt: bool) -> anyhow::Result<()> {
    match cache_tag::standing(root) {
        Standing::Absent | Standing::Marked => return Ok(()),
        Standing::Adoptable => {}
        Standing::Foreign(_) if adopt => {}
        Standing::Foreign(what) => bail!(
            "{}: not known to be agrivln's cache, so nothing was removed: it has no {MARKER} of agrivln's and it {what}; if AGRIVLN_CACHE (or XDG_CACHE_HOME) points here by mistake, point it at the cache, and if this really is an earlier agrivln's cache, pass --adopt",
            root.display()
        ),
    }
    cache_tag::mark(root).map_err(|e| {
        anyhow::anyhow!("{e}; the cache is marked with this file before anything is removed")
    })?;
    agrivln_core::say!("{}: marked as agrivln's cache ({MARKER})", root.display());
    Ok(())
}

fn clear(root: &Path, all: bool, adopt: bool) -> anyhow::Result<ExitCode> {
    if !root.is_dir() {
        agrivln_core::outln!("{}: the cache is empty", root.display());
        return Ok(ExitCode::SUCCESS);
    }
    guard(root, adopt)?;
    let mut dirs = vec![root.join(GROUND_TRUTH_DIR)];
    if all {
        dirs.push(root.join(ESTIMATES_DIR));
    }
    let mut freed = Removed::default();
    for d in &dirs {
        freed.add(remove_cache_files(d)?);
        let _ = std::fs::remove_dir(d);
    }
    let left = leftovers_of(root);
    for (p, _) in &left.items {
        let _ = std::fs::remove_dir_all(p).or_else(|_| std::fs::remove_file(p));
    }
    agrivln_core::outln!(
        "removed {} in {} file{} of {} from {}{}{}",
        human_bytes(freed.bytes),
        freed.files,
        plural(freed.files),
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
        },
        if freed.links == 0 {
            String::new()
        } else {
            format!(
                ", and {} link{} (the links themselves; what they point to was not touched)",
                freed.links,
                plural(freed.links)
            )
        }
    );
    if freed.others > 0 {
        agrivln_core::outln!(
            "left {} file{} that agrivln did not write (only .npz, .png and meta.json files are removed)",
            freed.others,
            plural(freed.others)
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
