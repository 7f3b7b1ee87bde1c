//! `agrivln synth`: writes synthetic A2A episodes (and optionally their exact depth).

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressStyle};

use agrivln_core::episode::{EpisodeId, Place};
use agrivln_core::fsio;
use agrivln_synth::writer::{
    DEFAULT_JPEG_QUALITY, WriteOptions, check_depth_root, write_depth_folder, write_depth_meta,
    write_episode,
};
use agrivln_synth::{SynthEpisode, SynthSpec};

/// Arguments of `agrivln synth`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "The same arguments always give byte-identical files. Each episode's info.json records its recipe under \"synth\", so its exact depth can be rebuilt later."
)]
pub struct SynthArgs {
    /// Folder to write the episodes into ({place}_{id}/info.json, label.json, frames/).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Scenes to generate, comma-separated.
    #[arg(long, value_delimiter = ',', value_parser = parse_place, default_value = "farm,greenhouse,forest,mountain,garden,village")]
    pub scenes: Vec<Place>,
    /// Episodes per scene.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub per_scene: u32,
    /// Seed of the whole run.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Also write exact depth for every frame: DIR/{place}_{id}/frame_{a}'{b}.npz, and
    /// DIR/meta.json (metres, ground truth) so `run --estimator cache --depth-dir DIR` reads it.
    #[arg(long, value_name = "DIR")]
    pub depth: Option<PathBuf>,
    /// JPEG quality of the frames (1-100).
    #[arg(long, default_value_t = DEFAULT_JPEG_QUALITY, value_parser = clap::value_parser!(u8).range(1..=100))]
    pub quality: u8,
    /// Write into non-empty folders, replacing episodes with the same names.
    #[arg(long)]
    pub force: bool,
    /// Place two near objects (a plant, a post or a crate, 0.3-1.5 m ahead of the stop, 35-44°
    /// off the axis) at the edges of the view while the target stays ahead, so the
    /// smallest depth values sit away from the target: a probe for misalignment (see
    /// `agrivln misalign`). info.json records them under "distractors".
    #[arg(long)]
    pub distractors: bool,
}

fn parse_place(s: &str) -> Result<Place, String> {
    s.trim().parse()
}

/// Runs the command.
pub fn run(a: SynthArgs) -> anyhow::Result<ExitCode> {
    ensure_writable(&a.out, a.force)?;
    if let Some(d) = &a.depth {
        ensure_writable(d, a.force)?;
        check_depth_root(d)?;
    }
    // Each scene once, in the order given (`garden,farm,garden` is garden and farm).
    let mut scenes = Vec::new();
    for &p in &a.scenes {
        if !scenes.contains(&p) {
            scenes.push(p);
        }
    }
    let mut jobs = Vec::new();
    for &place in &scenes {
        for i in 1..=a.per_scene {
            let id = EpisodeId { place, num: i };
            let spec = SynthSpec {
                distractors: a.distractors,
                ..SynthSpec::derive(a.seed, place, i)
            };
            let ep = SynthEpisode::generate(spec).map_err(anyhow::Error::msg)?;
            jobs.push((id, ep));
        }
    }
    let per_episode = if a.depth.is_some() { 2 } else { 1 };
    let total: usize = jobs.iter().map(|(_, e)| e.keys().len() * per_episode).sum();
    let tty = std::io::stderr().is_terminal();
    let bar = if tty {
        let b = ProgressBar::new(total as u64);
        b.set_style(
            ProgressStyle::with_template("{msg:>14} [{bar:30}] {pos}/{len} frames, {eta} left")
                .expect("static progress template")
                .progress_chars("=> "),
        );
        b
    } else {
        ProgressBar::hidden()
    };
    let started = Instant::now();
    let opts = WriteOptions {
        jpeg_quality: a.quality,
        ..WriteOptions::default()
    };
    let tick = || bar.inc(1);
    // What a killed synth left: half-written episode folders under temporary names.
    for root in std::iter::once(&a.out).chain(&a.depth) {
        let swept = fsio::sweep_stale_temps(root);
        if !swept.is_empty() {
            agrivln_core::say!(
                "{}: removed {} left by interrupted agrivln processes",
                root.display(),
                swept.describe()
            );
        }
    }
    for (id, ep) in &jobs {
        bar.set_message(id.to_string());
        // Each episode is written under a temporary name and renamed into place whole, so
        // a killed synth never leaves a half-written episode (and replaces no stale frames
        // of an older, longer one).
        let dir = a.out.join(id.to_string());
        let tmp = fsio::temp_name(&dir);
        let frames = write_episode(&tmp, ep, &opts, &tick).inspect_err(|_| remove(&tmp))?;
        fsio::replace_dir(&tmp, &dir)?;
        if let Some(depth_root) = &a.depth {
            let ddir = depth_root.join(id.to_string());
            let tmp = fsio::temp_name(&ddir);
            write_depth_folder(&tmp, ep, &tick).inspect_err(|_| remove(&tmp))?;
            fsio::replace_dir(&tmp, &ddir)?;
        }
        if !tty {
            agrivln_core::say!(
                "synth: {id}: {frames} frames, {} complexity, {:.3} m ({:.1} s elapsed)",
                ep.spec.complexity.as_str(),
                ep.trajectory.length(),
                started.elapsed().as_secs_f64()
            );
        }
    }
    bar.finish_and_clear();
    if let Some(depth_root) = &a.depth {
        // Last, so a folder labelled as exact depth holds every episode it was written for.
        write_depth_meta(
            depth_root,
            jobs.iter().map(|(_, e)| e.keys().len()).sum::<usize>(),
        )?;
    }
    agrivln_core::outln!(
        "wrote {} episode{} ({} frames) to {}{}",
        jobs.len(),
        if jobs.len() == 1 { "" } else { "s" },
        jobs.iter().map(|(_, e)| e.keys().len()).sum::<usize>(),
        a.out.display(),
        a.depth
            .as_ref()
            .map(|d| format!(", depth to {}", d.display()))
            .unwrap_or_default()
    );
    Ok(ExitCode::SUCCESS)
}

/// Refuses a non-empty folder unless `force`; a file in the way is always an error.
fn ensure_writable(dir: &Path, force: bool) -> anyhow::Result<()> {
    match std::fs::read_dir(dir) {
        Ok(mut entries) => {
            if entries.next().is_some() && !force {
                bail!(
                    "{} is not empty: pass --force to write into it (episodes with the same names are replaced)",
                    dir.display()
                );
            }
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(_) if dir.exists() => bail!(
            "{} exists and is not a folder: choose another path",
            dir.display()
        ),
        Err(e) => Err(e).with_context(|| format!("{} cannot be read", dir.display())),
    }
}

/// Removes a half-written temporary folder after a failure (best effort: the error that
/// caused it is what gets reported).
fn remove(tmp: &Path) {
    let _ = std::fs::remove_dir_all(tmp);
}
