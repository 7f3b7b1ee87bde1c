//! `agrivln figure`: a step as a publication figure, a strip of steps, or the episode as a
//! GIF, from a dataset and its runs.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::bail;

use agrivln_core::episode::TimeKey;
use agrivln_depth::MatrixSize;
use agrivln_figure::animate::{AnimateOptions, write_gif};
use agrivln_figure::strip::{StripOptions, strip_figure};
use agrivln_figure::{EpisodeData, Format, Look, Panels, StepOptions, step_figure};

/// Arguments of `agrivln figure`.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Examples:
  agrivln figure episodes --run runs/a --episode farm_1 --at \"2'4\" --out step.png
  agrivln figure episodes --run runs/a --run runs/b --episode farm_1 --strip --every 5 --strip-depth --out strip.svg
  agrivln figure episodes --run runs/a --episode farm_1 --animate farm_1.gif --speed 2

SVG keeps text as text and embeds the frame (JPEG, unchanged) and the depth map (PNG); PNG is
that same SVG rendered with the font shipped with agrivln, so figures look the same on every
machine. At the natural width (the default) the depth map of a step figure is exactly the
PNG `agrivln depth render` writes, pixel for pixel. The same inputs give the same bytes.
Depth: --depth-dir DIR (npz from `agrivln depth run`, or a reference cache), else the exact depth
of synthetic episodes.")]
pub struct FigureArgs {
    /// The A2A dataset (a folder of {place}_{id} episodes, or one episode folder).
    #[arg(value_name = "DATASET")]
    pub dataset: PathBuf,
    /// A run folder whose actions, judges and thoughts to show; repeat for several.
    #[arg(long = "run", short, value_name = "RUN")]
    pub runs: Vec<PathBuf>,
    /// The episode, e.g. farm_1.
    #[arg(long, value_name = "ID")]
    pub episode: String,
    /// The step of a step figure, a time key like 2'4 (quote it in the shell).
    #[arg(long, value_name = "A'B", conflicts_with_all = ["strip"])]
    pub at: Option<TimeKey>,
    /// A strip: a row of frames over time, each with its action and label.
    #[arg(long, requires = "out")]
    pub strip: bool,
    /// The strip's steps, comma-separated time keys like 0'0,2'4,5'2.
    #[arg(
        long,
        value_name = "KEYS",
        value_delimiter = ',',
        requires = "strip",
        conflicts_with = "every"
    )]
    pub times: Vec<TimeKey>,
    /// The strip's (or the animation's) steps: every N-th step from 0'0 (N ≥ 1).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub every: Option<u32>,
    /// Add the depth maps as a second row of the strip.
    #[arg(long, requires = "strip")]
    pub strip_depth: bool,
    /// The figure to write: FILE.png or FILE.svg.
    #[arg(long, value_name = "FILE", required_unless_present = "animate")]
    pub out: Option<PathBuf>,
    /// Write the episode as an animation (frame | depth map | matrix, action caption).
    #[arg(long, value_name = "FILE.gif")]
    pub animate: Option<PathBuf>,
    /// Animation speed: 1 plays the steps in real time (0.2 s each), 2 twice as fast.
    #[arg(long, default_value_t = 1.0, value_parser = parse_speed)]
    pub speed: f32,
    /// Panels of a step figure, comma-separated: frame, depth, matrix, actions, thought, or all.
    #[arg(long, value_name = "LIST", default_value = "all")]
    pub panels: Panels,
    /// Width: pixels for PNG and GIF, points for SVG (default: the natural size, one pixel
    /// or point per unit; 64 to 8192).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(64..=8192))]
    pub width: Option<u32>,
    /// Light (papers) or dark (slides).
    #[arg(long, value_enum, default_value_t = Look::Light)]
    pub theme: Look,
    /// Body font size in figure units (titles and captions scale from it; 6 to 60).
    #[arg(long, default_value_t = 18.0, value_parser = parse_font)]
    pub font_size: f32,
    /// The depth matrix size: 16x9 (default), 32x18 or 64x36.
    #[arg(long, default_value = "16x9", value_parser = parse_matrix)]
    pub matrix: MatrixSize,
    /// Depth arrays: DIR/{place}_{id}/frame_{a}'{b}.npz, or DIR/{estimator}/output/… with
    /// --estimator. Without it, synthetic episodes show their exact depth.
    #[arg(long = "depth-dir", visible_alias = "depth", value_name = "DIR")]
    pub depth: Option<PathBuf>,
    /// The estimator whose cache under --depth-dir to show.
    #[arg(long, value_name = "NAME")]
    pub estimator: Option<String>,
    /// Units of --depth-dir values when its folder has no meta.json (as `agrivln run --units`):
    /// metres or relative.
    #[arg(long, value_name = "UNITS", value_parser = crate::cli::depth::parse_units)]
    pub units: Option<agrivln_depth::Units>,
    /// Do not mark the depth claims in the thoughts. By default a step figure colours each
    /// claim by the misalignment finder's verdict against the matrix that run's model was
    /// sent (as `agrivln misalign` does): green consistent, orange region mismatch, red
    /// object mismatch, ochre ambiguous, grey unresolved.
    #[arg(long)]
    pub no_claims: bool,
}

fn parse_speed(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if (0.1..=20.0).contains(&v) => Ok(v),
        _ => Err(format!(
            "{s:?} is not a speed: give a number from 0.1 to 20 (1 = real time)"
        )),
    }
}

fn parse_font(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if (6.0..=60.0).contains(&v) => Ok(v),
        _ => Err(format!(
            "{s:?} is not a font size: give a number from 6 to 60"
        )),
    }
}

fn parse_matrix(s: &str) -> Result<MatrixSize, String> {
    let m: MatrixSize = s.parse()?;
    if m.cols > 64 || m.rows > 36 {
        return Err(format!(
            "{s:?}: a figure draws matrices up to 64x36 (16x9, 32x18 or 64x36)"
        ));
    }
    Ok(m)
}

/// Runs the command.
pub fn run(a: FigureArgs) -> anyhow::Result<ExitCode> {
    // Bad names are refused before any work.
    let format = a
        .out
        .as_deref()
        .map(|o| Format::of(o, "--out"))
        .transpose()?;
    if let Some(g) = &a.animate
        && !g
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("gif"))
    {
        bail!(
            "--animate {}: an animation is a GIF; name the file .gif",
            g.display()
        );
    }
    for p in a.out.iter().chain(a.animate.iter()) {
        agrivln_figure::output::check_target(p)?;
    }
    if a.out.is_some() && !a.strip && a.at.is_none() {
        bail!("--out needs --at A'B (the step to draw) or --strip (with --times or --every)");
    }
    if a.every.is_some() && !a.strip && a.animate.is_none() {
        bail!("--every N picks the steps of a --strip or an --animate; add one of them");
    }
    if a.strip && a.times.is_empty() && a.every.is_none() {
        bail!("--strip needs its steps: --times 0'0,2'4,… or --every N");
    }
    let data = EpisodeData::load(
        &a.dataset,
        &a.runs,
        &a.episode,
        a.depth.as_deref(),
        a.estimator.as_deref(),
        a.units,
    )?;
    if let (Some(out), Some(format)) = (&a.out, format) {
        let fig = if a.strip {
            let keys = match a.every {
                Some(n) => data
                    .episode
                    .step_keys()
                    .into_iter()
                    .step_by(n as usize)
                    .collect(),
                None => a.times.clone(),
            };
            let opts = StripOptions {
                look: a.theme,
                font_size: a.font_size,
                depth_row: a.strip_depth,
            };
            strip_figure(&data, &keys, &opts)?
        } else {
            let key = a.at.expect("checked above");
            let claims = if a.no_claims {
                Vec::new()
            } else {
                let (marks, notes) = agrivln_figure::claims::claim_marks(&data, &a.runs, key);
                for n in notes {
                    agrivln_core::say!("note: {n}");
                }
                marks
            };
            let opts = StepOptions {
                panels: a.panels,
                look: a.theme,
                font_size: a.font_size,
                matrix: a.matrix,
                claims,
            };
            step_figure(&data, key, &opts)?
        };
        let bytes = fig.bytes(format, a.width)?;
        agrivln_figure::output::write_bytes(out, &bytes)?;
        agrivln_core::say!("wrote {}", out.display());
    }
    if let Some(gif) = &a.animate {
        let opts = AnimateOptions {
            look: a.theme,
            font_size: a.font_size,
            matrix: a.matrix,
            speed: a.speed,
            width: a.width,
            every: if a.strip {
                1
            } else {
                a.every.unwrap_or(1) as usize
            },
        };
        let n = write_gif(&data, &opts, gif, &mut |i, n| {
            if i == n || i % 10 == 0 {
                agrivln_core::say!("animation: frame {i} of {n}");
            }
        })?;
        agrivln_core::say!("wrote {} ({n} frames)", gif.display());
    }
    Ok(ExitCode::SUCCESS)
}
