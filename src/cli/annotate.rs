//! `agrivln annotate`: the viewer in annotation mode, for the human baseline.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::bail;
use ratatui_image::picker::ProtocolType;

use super::view::{DepthSourceArgs, DisplayArgs, ImagesFor, ViewConfig, interactive};
use agrivln_agent::annotate::Session;
use agrivln_agent::batch::shard;
use agrivln_tui::App;
use agrivln_tui::annotation::Annotation;

/// Arguments of `agrivln annotate`.
#[derive(Debug, Clone, clap::Args)]
#[command(after_help = "\
Keys: 1/w/↑ FORWARD, 2/a LEFT ROTATE, 3/d RIGHT ROTATE, 4/s STOP (then y to confirm),
t note for the step, u undo, z zoom the frame, ? help, q quit. Every step is saved at once;
run the same command again to resume. Remap keys in the [annotate] section of
~/.config/agrivln/keys.toml or with --keys PATH.

Marking objects: c puts a cursor on the frame's matrix cells (the action keys wait until
it is off again), arrows/hjkl move it, space adds or removes its cell, enter names the
object and saves the mark for this frame in DATASET/.agrivln-marks/EPISODE.json (what
`agrivln marks` and `agrivln misalign` read), X removes the saved marks on the cell, esc
ends. Saved marks are drawn on the frame when you come back to it.

Score the result with `agrivln eval --dataset DATASET --run RUN` (the Human row), and compare
two annotators (or an annotator and a model) with `agrivln eval --agreement RUN_A RUN_B`.")]
pub struct AnnotateArgs {
    /// The A2A dataset (a folder of {place}_{id} episodes, or one episode folder).
    #[arg(value_name = "DATASET")]
    pub dataset: PathBuf,
    /// Who annotates: stored with every step, so a folder is never continued by someone else.
    #[arg(long, value_name = "NAME")]
    pub annotator: String,
    /// The run folder to write (created if missing; resumed if it holds your steps).
    #[arg(long, value_name = "RUN")]
    pub out: PathBuf,
    /// Only episodes whose {place}_{id} matches (repeatable), e.g. 'farm_*'.
    #[arg(long = "episodes", value_name = "GLOB")]
    pub episodes: Vec<String>,
    /// Show the depth map beside the frame (ground truth of synthetic episodes, or --depth).
    #[arg(long)]
    pub show_depth: bool,
    /// Show the ground truth while annotating: the labels on a timeline and the metrics.
    #[arg(long)]
    pub reveal: bool,
    /// Where the depth for --show-depth comes from, as in `agrivln view`.
    #[command(flatten)]
    pub depth: DepthSourceArgs,
    /// How the terminal UI looks and reacts.
    #[command(flatten)]
    pub display: DisplayArgs,
}

impl AnnotateArgs {
    /// The checks that need no terminal, and the viewer's configuration (no runs: nothing
    /// the annotator should not see).
    fn resolve(&self) -> anyhow::Result<ViewConfig> {
        if self.annotator.trim().is_empty() {
            bail!("--annotator must name the annotator, e.g. --annotator alice");
        }
        let c = ViewConfig::resolve(
            &self.dataset,
            &[],
            &self.depth,
            &self.display,
            Some(agrivln_depth::MatrixSize::DEFAULT),
            None,
        )?;
        shard::globs(&self.episodes)?;
        Ok(c)
    }
}

/// Loads the dataset, opens (or resumes) the session and builds the app in annotation mode
/// (without a terminal; tests use this too).
pub fn build(a: &AnnotateArgs, protocol: ProtocolType, images: ImagesFor) -> anyhow::Result<App> {
    let c = a.resolve()?;
    let mut app = super::view::build(&c, protocol, images)?;
    let globs = shard::globs(&a.episodes)?;
    let chosen: Vec<_> = app
        .episodes()
        .loaded
        .iter()
        .filter(|e| globs.as_ref().is_none_or(|g| g.is_match(e.id.to_string())))
        .cloned()
        .collect();
    if chosen.is_empty() {
        bail!(
            "no episode of {} matches --episodes {}",
            a.dataset.display(),
            a.episodes.join(" ")
        );
    }
    let session = Session::open(chosen, &a.out, a.annotator.trim())?;
    app.start_annotation(Annotation::new(session, a.show_depth, a.reveal));
    Ok(app)
}

/// Runs the command.
pub fn run(a: AnnotateArgs) -> anyhow::Result<ExitCode> {
    a.resolve()?;
    // The app (and the session) is built before the terminal is taken over, so a folder
    // that cannot be used is reported as a plain error.
    interactive(
        "agrivln annotate",
        a.display.protocol,
        &crate::cli::signals::Watch::start()?,
        |protocol, _, images, _| build(&a, protocol, images),
    )
}
