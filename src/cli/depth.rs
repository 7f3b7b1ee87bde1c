//! `agrivln depth`: estimate, render, print and score depth.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::{Args, Subcommand};

use agrivln_core::episode::Dataset;
use agrivln_depth::cache::{DepthStore, NpzEstimator, ground_truth_source};
use agrivln_depth::map::write_depth_map;
use agrivln_depth::matrix::{DepthMatrix, MatrixSize};
use agrivln_depth::npz::{read_depth, read_depth_array};
use agrivln_depth::onnx::{OnnxEstimator, OnnxOptions, Provider};
use agrivln_depth::preset::{OutputKind, PRESET_NAMES, Preset};
use agrivln_depth::run::{RunOptions, run_depth};
use agrivln_depth::score::{Alignment, ScoreOptions, score};
use agrivln_depth::{Colormap, Estimator, Units};

/// Arguments of `agrivln depth`.
#[derive(Debug, Args)]
pub struct DepthArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: DepthCommand,
}

/// `depth` subcommands.
#[derive(Debug, Subcommand)]
pub enum DepthCommand {
    /// Estimate depth for every frame of a dataset (resumes: cached frames are skipped).
    Run(Box<RunArgs>),
    /// Render one depth map PNG exactly as the runner sends it to the VLM.
    Render(RenderArgs),
    /// Print the depth matrix exactly as it goes into the prompt.
    Matrix(MatrixArgs),
    /// Score estimated depth against ground truth (AbsRel, RMSE, δ<1.25).
    Score(ScoreArgs),
}

/// Arguments of `depth run`.
#[derive(Debug, Args)]
#[command(
    after_help = "Estimators: depth-anything-v2, depth-anything-v2-metric-indoor, depth-anything-v2-metric-outdoor, depth-pro, pixel-perfect-depth and custom (ONNX models, need --model); ground-truth (synthetic episodes: rendered on demand and cached, or read from --depth-dir) and cache (npz folders, need --depth-dir).\nOutput: OUT/{place}_{id}/frame_{a}'{b}.npz (key depth, float32 360×640), .png maps with --maps, OUT/meta.json. Use --out {estimator}/output for the reference layout."
)]
pub struct RunArgs {
    /// The dataset: a folder of {place}_{id} episode folders, or one episode folder.
    pub dataset: PathBuf,
    /// A model preset, custom, ground-truth or cache.
    #[arg(long)]
    pub estimator: String,
    /// The ONNX model file (ONNX estimators).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// The ONNX backend.
    #[command(flatten)]
    pub onnx: crate::cli::args::OnnxBackendArgs,
    /// ONNX Runtime execution provider (repeatable, in priority order): cuda or tensorrt.
    /// Loading fails if one is unavailable; there is no silent fall-back to the CPU.
    #[arg(long = "ep", value_name = "PROVIDER")]
    pub providers: Vec<Provider>,
    /// Intra-op threads for ONNX Runtime (1 to 1024).
    #[arg(long, value_name = "N", value_parser = crate::cli::numbers::threads)]
    pub threads: Option<usize>,
    /// custom: read the preset from a TOML file (fields of a preset; see docs/depth.md, "Estimators and presets").
    #[arg(long, value_name = "FILE")]
    pub preset_file: Option<PathBuf>,
    /// custom: the input name (default: the model's only input).
    #[arg(long)]
    pub input_name: Option<String>,
    /// custom: network input size HxW used when the model's dims are dynamic (each side 1
    /// to 8192).
    #[arg(long, value_name = "HxW", value_parser = parse_hw)]
    pub input_size: Option<(usize, usize)>,
    /// custom: per-channel mean R,G,B (after scaling to [0, 1]).
    #[arg(long, value_parser = parse_triple)]
    pub mean: Option<[f32; 3]>,
    /// custom: per-channel std R,G,B (each greater than 0).
    #[arg(long, value_parser = parse_std)]
    pub std: Option<[f32; 3]>,
    /// custom: what the output holds: relative, metres or inverse-depth-focal.
    #[arg(long, value_parser = parse_output)]
    pub output: Option<OutputKind>,
    /// ground-truth / cache: the folder of npz files (either layout).
    #[arg(long, visible_alias = "depth", value_name = "DIR")]
    pub depth_dir: Option<PathBuf>,
    /// cache: the estimator folder in the reference layout DIR/{NAME}/output.
    #[arg(long, value_name = "NAME")]
    pub cache_name: Option<String>,
    /// cache: units when the folder has no meta.json (metres or relative).
    #[arg(long, value_parser = parse_units)]
    pub units: Option<Units>,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write depth map PNGs beside the npz files.
    #[arg(long)]
    pub maps: bool,
    /// Colormap of the maps.
    #[arg(long, default_value = "turbo_r")]
    pub colormap: Colormap,
    /// No progress output.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Arguments of `depth render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// The depth npz (key `depth`).
    pub input: PathBuf,
    /// The PNG to write.
    pub output: PathBuf,
    /// turbo_r (matplotlib's exact table), turbo, viridis, magma, inferno, plasma, spectral,
    /// greys; any may end in _r.
    #[arg(long, default_value = "turbo_r")]
    pub colormap: Colormap,
}

/// Arguments of `depth matrix`.
#[derive(Debug, Args)]
pub struct MatrixArgs {
    /// The depth npz (key `depth`).
    pub input: PathBuf,
    /// Matrix size COLSxROWS: 16x9 (default), 32x18 or 64x36.
    #[arg(long, default_value = "16x9")]
    pub size: MatrixSize,
}

/// Arguments of `depth score`.
#[derive(Debug, Args)]
pub struct ScoreArgs {
    /// The estimated depth folder (written by `depth run`, or a reference cache).
    pub dir: PathBuf,
    /// Score only the episodes of this dataset.
    #[arg(long)]
    pub dataset: Option<PathBuf>,
    /// Ground-truth depth folder (DIR/{place}_{id}/frame_{a}'{b}.npz, metres).
    #[arg(long, value_name = "DIR")]
    pub truth: Option<PathBuf>,
    /// Alignment: auto (none for metres, disparity for relative), none, depth or disparity.
    #[arg(long, default_value = "auto")]
    pub align: String,
    /// Truth at or above this many metres is sky and ignored (greater than 0, at most 100000).
    #[arg(long, default_value_t = 80.0, value_name = "M", value_parser = crate::cli::numbers::max_depth)]
    pub max_depth: f32,
    /// Units of the estimates when the folder has no meta.json.
    #[arg(long, value_parser = parse_units)]
    pub units: Option<Units>,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Runs `agrivln depth …`.
pub fn run(a: DepthArgs) -> anyhow::Result<ExitCode> {
    match a.command {
        DepthCommand::Run(a) => run_cmd(*a),
        DepthCommand::Render(a) => {
            let d = read_depth(&a.input)?;
            write_depth_map(&a.output, &d, a.colormap)?;
            Ok(ExitCode::SUCCESS)
        }
        DepthCommand::Matrix(a) => {
            // In the stored type: float64 is rounded as float64, as the reference does.
            let d = read_depth_array(&a.input)?;
            let m = DepthMatrix::sample_array(&d, a.size)
                .with_context(|| a.input.display().to_string())?;
            // `| head` closes stdout early: that is not an error worth a panic.
            use std::io::Write;
            let mut out = std::io::stdout().lock();
            match writeln!(out, "{}", m.to_prompt_text()) {
                Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {
                    return Ok(ExitCode::SUCCESS);
                }
                r => r?,
            }
            // The text has no unit; say on stderr when the folder's meta.json marks it relative.
            let root = a.input.parent().and_then(|p| p.parent());
            // Only a note: a broken meta.json is reported by the commands that rely on it.
            if let Some(meta) = root.and_then(|r| DepthStore::flat(r).meta().ok().flatten()) {
                agrivln_core::say!("note: {}", meta.units.describe());
            }
            Ok(ExitCode::SUCCESS)
        }
        DepthCommand::Score(a) => score_cmd(a),
    }
}

fn run_cmd(a: RunArgs) -> anyhow::Result<ExitCode> {
    let (dataset, _warnings) = Dataset::discover(&a.dataset)?;
    let mut estimator = make_estimator(&a)?;
    let watch = crate::cli::signals::Watch::start()?;
    watch.on_stop(|what, _| {
        agrivln_core::say!(
            "\n{what}: stopping after the frame in flight (a second signal quits at once)"
        )
    });
    let summary = run_depth(
        &dataset,
        estimator.as_mut(),
        &RunOptions {
            out: a.out.clone(),
            maps: a.maps,
            colormap: a.colormap,
            progress: !a.quiet,
            stop: Some(watch.flag()),
        },
    )?;
    if let Some(code) = watch.stopped_by() {
        agrivln_core::say!(
            "{}: stopped with {} frames estimated and {} left; those written are kept, and the same command goes on from there",
            a.out.display(),
            summary.meta.frames_estimated,
            summary.left
        );
        return Ok(ExitCode::from(code));
    }
    let m = &summary.meta;
    let ms = m
        .mean_ms_per_frame
        .map_or_else(|| "-".into(), |v| format!("{v:.1}"));
    agrivln_core::outln!(
        "{}: {} frames estimated, {} cached; {}; mean {ms} ms/frame",
        a.out.display(),
        m.frames_estimated,
        m.frames_cached,
        m.units.describe()
    );
    Ok(ExitCode::SUCCESS)
}

fn make_estimator(a: &RunArgs) -> anyhow::Result<Box<dyn Estimator>> {
    let need_dir = || {
        a.depth_dir.clone().ok_or_else(|| {
            anyhow::anyhow!(
                "--estimator {} reads npz files: pass --depth-dir DIR",
                a.estimator
            )
        })
    };
    match a.estimator.as_str() {
        // Synthetic episodes carry their exact depth: without a folder it is rendered on
        // demand (and cached), so the shipped episodes need no extra step.
        "ground-truth" => match &a.depth_dir {
            Some(dir) => Ok(Box::new(ground_truth_source(dir)?)),
            None => Ok(Box::new(agrivln_synth::SyntheticEstimator::new())),
        },
        "cache" => Ok(Box::new(NpzEstimator::cache(
            &need_dir()?,
            a.cache_name.as_deref(),
            a.units,
        )?)),
        name => {
            let preset = preset_from_args(name, a)?;
            let model = a.model.clone().ok_or_else(|| {
                anyhow::anyhow!(
                    "--estimator {name} runs an ONNX model: pass --model PATH/TO/model.onnx"
                )
            })?;
            Ok(Box::new(OnnxEstimator::load(OnnxOptions {
                model,
                preset,
                backend: a.onnx.backend,
                ort_lib: a.onnx.ort_lib.clone(),
                providers: a.providers.clone(),
                threads: a.threads,
            })?))
        }
    }
}

/// An ONNX estimator for `agrivln run`: a built-in preset, or custom from a preset file.
pub(crate) fn onnx_estimator(
    name: &str,
    model: PathBuf,
    onnx: &crate::cli::args::OnnxBackendArgs,
    providers: Vec<Provider>,
    preset_file: Option<PathBuf>,
) -> anyhow::Result<Box<dyn Estimator>> {
    let preset = match (name, preset_file) {
        ("custom", Some(f)) => Preset::from_toml_file(&f)?,
        ("custom", None) => {
            bail!("--estimator custom needs --preset-file FILE (input size, mean/std, output)")
        }
        (_, Some(_)) => {
            bail!("--preset-file goes with --estimator custom; the {name} preset is built in")
        }
        (n, None) => Preset::builtin(n).with_context(|| {
            format!(
                "unknown estimator {n:?}: expected ground-truth, cache, custom or one of {}",
                PRESET_NAMES.join(", ")
            )
        })?,
    };
    Ok(Box::new(OnnxEstimator::load(OnnxOptions {
        model,
        preset,
        backend: onnx.backend,
        ort_lib: onnx.ort_lib.clone(),
        providers,
        threads: None,
    })?))
}

fn preset_from_args(name: &str, a: &RunArgs) -> anyhow::Result<Preset> {
    let overrides = a.input_name.is_some()
        || a.input_size.is_some()
        || a.mean.is_some()
        || a.std.is_some()
        || a.output.is_some()
        || a.preset_file.is_some();
    if name != "custom" {
        let Some(p) = Preset::builtin(name) else {
            bail!(
                "unknown estimator {name:?}: expected {}, custom, ground-truth or cache",
                PRESET_NAMES.join(", ")
            );
        };
        if overrides {
            bail!(
                "--input-name/--input-size/--mean/--std/--output/--preset-file go with --estimator custom; the {name} preset fixes them"
            );
        }
        return Ok(p);
    }
    let mut p = match &a.preset_file {
        Some(f) => Preset::from_toml_file(f)?,
        None => {
            let (Some((height, width)), Some(output)) = (a.input_size, a.output) else {
                bail!(
                    "--estimator custom needs --input-size HxW and --output relative|metres|inverse-depth-focal (or --preset-file FILE)"
                );
            };
            Preset {
                name: "custom".into(),
                input_names: Vec::new(),
                height,
                width,
                mean: [0.0; 3],
                std: [1.0; 3],
                output,
                output_name: None,
                max_depth: None,
            }
        }
    };
    if let Some(n) = &a.input_name {
        p.input_names = vec![n.clone()];
    }
    if let Some((h, w)) = a.input_size {
        (p.height, p.width) = (h, w);
    }
    if let Some(m) = a.mean {
        p.mean = m;
    }
    if let Some(s) = a.std {
        p.std = s;
    }
    if let Some(o) = a.output {
        p.output = o;
    }
    p.validate().map_err(anyhow::Error::msg)?;
    Ok(p)
}

fn score_cmd(a: ScoreArgs) -> anyhow::Result<ExitCode> {
    let est = DepthStore::detect(&a.dir, None)?;
    let dataset = a
        .dataset
        .as_deref()
        .map(Dataset::discover)
        .transpose()?
        .map(|d| d.0);
    // Ground truth: a folder when given, else the synthetic episodes' exact depth.
    let truth: Box<dyn agrivln_depth::score::TruthSource> = match (&a.truth, &dataset) {
        (Some(dir), _) => Box::new(ground_truth_source(dir)?.store().clone()),
        (None, Some(ds)) => {
            let set = agrivln_synth::SyntheticTruthSet::new(
                ds.episodes.iter().map(|e| (e.id, e.dir.clone())),
            );
            if set.is_empty() {
                bail!(
                    "{} has no synthetic episodes (made by `agrivln synth`), so there is no ground truth: pass --truth DIR",
                    ds.root.display()
                );
            }
            Box::new(set)
        }
        (None, None) => bail!(
            "pass --dataset DATASET (synthetic episodes carry exact depth) or --truth DIR with ground-truth depth ({{place}}_{{id}}/frame_{{a}}'{{b}}.npz in metres)"
        ),
    };
    let units = match (est.meta()?.map(|m| m.units), a.units) {
        (Some(u), _) | (None, Some(u)) => u,
        (None, None) => bail!(
            "{}: no meta.json says what units the estimates are in; pass --units metres or --units relative",
            est.root.display()
        ),
    };
    let alignment = match a.align.as_str() {
        "auto" => Alignment::default_for(units),
        s => s.parse().map_err(anyhow::Error::msg)?,
    };
    if units == Units::Relative && alignment == Alignment::None {
        bail!(
            "relative estimates cannot be scored as metres: use --align disparity or --align depth"
        );
    }
    let only = dataset
        .as_ref()
        .map(|ds| ds.episodes.iter().map(|e| e.id).collect::<Vec<_>>());
    let opts = ScoreOptions {
        alignment,
        max_depth: a.max_depth,
    };
    let report = score(&est, truth.as_ref(), only.as_deref(), opts)?;
    if a.json {
        agrivln_core::outln!(
            "{}",
            String::from_utf8_lossy(&agrivln_core::fsio::to_json_bytes(&report, 2)).trim_end()
        );
    } else {
        agrivln_core::out!("{report}");
    }
    Ok(ExitCode::SUCCESS)
}

fn parse_hw(s: &str) -> Result<(usize, usize), String> {
    // The network input is allocated from these numbers: 8192 a side is far above every
    // depth model and still a bounded tensor.
    let bad = || format!("{s:?} is not a size: expected HxW such as 518x924, each side 1 to 8192");
    let (h, w) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let (h, w): (usize, usize) = (h.parse().map_err(|_| bad())?, w.parse().map_err(|_| bad())?);
    if !(1..=8192).contains(&h) || !(1..=8192).contains(&w) {
        return Err(bad());
    }
    Ok((h, w))
}

fn parse_triple(s: &str) -> Result<[f32; 3], String> {
    let bad = || format!("{s:?}: expected three finite numbers R,G,B such as 0.485,0.456,0.406");
    let v: Vec<f32> = s
        .split(',')
        .map(|p| p.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| bad())?;
    if v.iter().any(|x| !x.is_finite()) {
        return Err(bad());
    }
    v.try_into().map_err(|_| bad())
}

/// `--std` divides every pixel: zero or a negative spread is refused.
fn parse_std(s: &str) -> Result<[f32; 3], String> {
    let v = parse_triple(s)?;
    if v.iter().any(|x| *x <= 0.0) {
        return Err(format!(
            "{s:?}: expected three numbers greater than 0 such as 0.229,0.224,0.225"
        ));
    }
    Ok(v)
}

fn parse_output(s: &str) -> Result<OutputKind, String> {
    match s {
        "relative" => Ok(OutputKind::Relative),
        "metres" | "meters" => Ok(OutputKind::Metres),
        "inverse-depth-focal" => Ok(OutputKind::InverseDepthFocal),
        _ => Err(format!(
            "{s:?}: expected relative, metres or inverse-depth-focal"
        )),
    }
}

pub(crate) fn parse_units(s: &str) -> Result<Units, String> {
    match s {
        "metres" | "meters" => Ok(Units::Metres),
        "relative" => Ok(Units::Relative),
        _ => Err(format!("{s:?}: expected metres or relative")),
    }
}
