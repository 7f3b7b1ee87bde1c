//! How long a figure takes: a step figure of a shipped episode (1280×720 frame, 360×640
//! depth) as SVG and as PNG at its natural size, a five-step strip as PNG, and one
//! animation frame. Depth comes from an npz folder, as after `agrivln depth run`, so the
//! numbers are the figure's own (no ray casting).
//!
//! The `figure_cli` group times the command itself, `agrivln figure episodes --run
//! sample-runs/depth-rule --episode farm_1 --at 2'4 --out step.png` (claims marked, as by
//! default): process start, the episode, the run and its exact depth read, the matrices the
//! run's model was sent rebuilt for the claims; once with the ground-truth cache warm, and
//! once with an empty cache, so the step's depth and label maps are ray cast first.

use std::path::{Path, PathBuf};

use criterion::{Criterion, criterion_group, criterion_main};
use ndarray::Array2;

use agrivln_core::episode::TimeKey;
use agrivln_figure::animate::{AnimateOptions, frame_figure};
use agrivln_figure::strip::{StripOptions, strip_figure};
use agrivln_figure::{EpisodeData, StepOptions, step_figure};

fn setup(tmp: &Path) -> EpisodeData {
    let episodes = Path::new(env!("CARGO_MANIFEST_DIR")).join("episodes");
    let depth = tmp.join("depth");
    for i in 0..28 {
        let key = TimeKey::from_step(i);
        let d = Array2::from_shape_fn((360, 640), |(y, x)| 0.5 + (x * 7 + y * 3 + i) as f32 * 0.01);
        agrivln_depth::npz::write_depth(&depth.join("farm_1").join(format!("frame_{key}.npz")), &d)
            .unwrap();
    }
    std::fs::write(depth.join("meta.json"), r#"{"units": "metres"}"#).unwrap();
    let runs: Vec<PathBuf> = Vec::new();
    EpisodeData::load(&episodes, &runs, "farm_1", Some(&depth), None, None).unwrap()
}

fn bench(c: &mut Criterion) {
    let tmp = tempfile::tempdir().unwrap();
    let data = setup(tmp.path());
    let key: TimeKey = "2'4".parse().unwrap();
    let opts = StepOptions::default();
    let mut g = c.benchmark_group("figure");
    g.sample_size(20);
    g.bench_function("step_svg", |b| {
        b.iter(|| step_figure(&data, key, &opts).unwrap().svg(None).len())
    });
    g.bench_function("step_png", |b| {
        b.iter(|| {
            step_figure(&data, key, &opts)
                .unwrap()
                .png(None)
                .unwrap()
                .len()
        })
    });
    let keys: Vec<TimeKey> = ["0'0", "1'2", "2'4", "3'6", "4'8"]
        .iter()
        .map(|k| k.parse().unwrap())
        .collect();
    let sopts = StripOptions {
        depth_row: true,
        ..Default::default()
    };
    g.bench_function("strip5_png", |b| {
        b.iter(|| {
            strip_figure(&data, &keys, &sopts)
                .unwrap()
                .png(None)
                .unwrap()
                .len()
        })
    });
    let inputs = data.inputs(key).unwrap();
    let aopts = AnimateOptions::default();
    g.bench_function("animation_frame", |b| {
        b.iter(|| {
            frame_figure(&data, &inputs, &aopts)
                .pixmap(Some(640))
                .unwrap()
                .width()
        })
    });
    g.finish();
}

fn figure_command(cache: &Path, out: &Path) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_agrivln"))
        .current_dir(root)
        .args([
            "figure",
            "episodes",
            "--run",
            "sample-runs/depth-rule",
            "--episode",
        ])
        .args(["farm_1", "--at", "2'4", "--out"])
        .arg(out)
        .env("AGRIVLN_CACHE", cache)
        .stderr(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(status.success(), "agrivln figure failed");
}

fn bench_cli(c: &mut Criterion) {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("step.png");
    let warm = tmp.path().join("warm-cache");
    figure_command(&warm, &out);
    let mut g = c.benchmark_group("figure_cli");
    g.sample_size(10);
    g.bench_function("step_png_cache_warm", |b| {
        b.iter(|| figure_command(&warm, &out))
    });
    g.bench_function("step_png_cache_empty", |b| {
        b.iter_batched(
            || tempfile::tempdir_in(tmp.path()).unwrap(),
            |cold| figure_command(cold.path(), &out),
            criterion::BatchSize::PerIteration,
        )
    });
    g.finish();
}

criterion_group!(benches, bench, bench_cli);
criterion_main!(benches);
