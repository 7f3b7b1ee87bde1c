//! The depth map from file to file, agrivln against matplotlib on the same real frames in the
//! same run: per frame, read the npz, percentiles, normalise, turbo_r, encode the PNG and
//! write it. agrivln's side is the code `agrivln depth render` runs, timed here; matplotlib's
//! is `tools/bench_matplotlib.py` in its own Python process. The frames are npz files as
//! docs/a2a-format.md describes them under "Depth folders".
//!
//! The Python side needs numpy and matplotlib: `AGRIVLN_MATPLOTLIB_PYTHON`, else
//! `target/mpl-venv/bin/python3` (`tools/bench_depth` makes it), else `python3`. Without
//! them the comparison prints how to get them and the agrivln side still runs.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use agrivln_core::episode::{Dataset, TimeKey};
use agrivln_depth::Colormap;
use agrivln_depth::map::write_depth_map;
use agrivln_depth::npz::{read_depth, write_depth};
use agrivln_synth::SyntheticTruth;
use criterion::Criterion;

const ROUNDS: usize = 10;

/// Exact depth (360×640, metres) of two frames of each shipped episode: six scenes.
fn write_frames(dir: &Path) -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("episodes");
    let (ds, _) = Dataset::discover(&root).unwrap();
    let truth = SyntheticTruth::new();
    std::fs::create_dir_all(dir).unwrap();
    let mut out = Vec::new();
    for ep in &ds.episodes {
        for step in [0, 10] {
            let key = TimeKey::from_step(step);
            let d = truth.depth(&ep.dir, key).unwrap();
            let p = dir.join(format!("{}_{}.npz", ep.id, step));
            write_depth(&p, &d).unwrap();
            out.push(p);
        }
    }
    out
}

fn render(npz: &Path, png: &Path) {
    let d = read_depth(npz).unwrap();
    write_depth_map(png, &d, Colormap::TURBO_R).unwrap();
}

fn png_out(out: &Path, npz: &Path) -> PathBuf {
    out.join(npz.file_stem().unwrap()).with_extension("png")
}

/// A Python with numpy and matplotlib, if there is one.
fn python() -> Option<PathBuf> {
    let venv = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/mpl-venv/bin/python3");
    let candidates: Vec<PathBuf> = match std::env::var_os("AGRIVLN_MATPLOTLIB_PYTHON") {
        Some(p) => vec![p.into()],
        None => vec![venv, "python3".into()],
    };
    candidates.into_iter().find(|p| {
        Command::new(p)
            .args(["-c", "import numpy, matplotlib"])
            .output()
            .is_ok_and(|o| o.status.success())
    })
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Pixels that differ between our map and matplotlib's, and frames whose size differs.
fn compare_pixels(ours: &[PathBuf], theirs: &[PathBuf]) -> (usize, u64) {
    let mut size_mismatch = 0;
    let mut differing = 0u64;
    for (a, b) in ours.iter().zip(theirs) {
        let a = image::open(a).unwrap().to_rgb8();
        let b = image::open(b).unwrap().to_rgb8();
        if a.dimensions() != b.dimensions() {
            size_mismatch += 1;
            continue;
        }
        differing += a.pixels().zip(b.pixels()).filter(|(p, q)| p != q).count() as u64;
    }
    (size_mismatch, differing)
}

pub fn side_by_side(c: &mut Criterion) {
    let tmp = tempfile::tempdir().unwrap();
    let frames = write_frames(&tmp.path().join("frames"));
    let ours_dir = tmp.path().join("agrivln");
    std::fs::create_dir_all(&ours_dir).unwrap();
    let ours: Vec<PathBuf> = frames.iter().map(|f| png_out(&ours_dir, f)).collect();
    let n = frames.len();

    let mut i = 0;
    c.bench_function(
        "depth_map_npz_file_to_png_file_360x640 (read + percentiles + turbo_r + PNG + write, real frames)",
        |b| {
            b.iter(|| {
                render(&frames[i % n], &ours[i % n]);
                i += 1;
            })
        },
    );
    // The same loop as the Python side: warm-up round, then ROUNDS rounds over every frame.
    for (f, p) in frames.iter().zip(&ours) {
        render(f, p);
    }
    let mut times = Vec::with_capacity(ROUNDS * n);
    for _ in 0..ROUNDS {
        for (f, p) in frames.iter().zip(&ours) {
            let t = Instant::now();
            render(f, p);
            times.push(t.elapsed().as_secs_f64() * 1000.0);
        }
    }
    let our_min = times.iter().copied().fold(f64::INFINITY, f64::min);
    let our_median = median(&mut times);
    let our_bytes: Vec<u64> = ours
        .iter()
        .map(|p| std::fs::metadata(p).unwrap().len())
        .collect();
    let mean_kb = |b: &[u64]| b.iter().sum::<u64>() as f64 / b.len() as f64 / 1000.0;
    println!(
        "depth map, {n} real frames (6 scenes), npz file to PNG file: agrivln median {our_median:.2} ms, min {our_min:.2} ms per frame; PNG {:.1} kB mean",
        mean_kb(&our_bytes)
    );

    let Some(py) = python() else {
        println!(
            "matplotlib side skipped: no Python with numpy and matplotlib (make one with `tools/bench_depth`, or set AGRIVLN_MATPLOTLIB_PYTHON)"
        );
        return;
    };
    let theirs_dir = tmp.path().join("matplotlib");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/bench_matplotlib.py");
    let o = Command::new(&py)
        .arg(&script)
        .arg("--frames")
        .arg(tmp.path().join("frames"))
        .arg("--out")
        .arg(&theirs_dir)
        .args(["--rounds", &ROUNDS.to_string()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let their_median = r["median_ms"].as_f64().unwrap();
    let their_min = r["min_ms"].as_f64().unwrap();
    let their_bytes: Vec<u64> = r["png_bytes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    // The script sorts the frames by name; so do we, to pair the files.
    let mut pairs: Vec<(PathBuf, PathBuf)> = frames
        .iter()
        .zip(&ours)
        .map(|(f, p)| (p.clone(), png_out(&theirs_dir, f)))
        .collect();
    pairs.sort();
    let (a, b): (Vec<_>, Vec<_>) = pairs.into_iter().unzip();
    let (size_mismatch, differing) = compare_pixels(&a, &b);
    println!(
        "depth map, the same frames, matplotlib {} / numpy {} ({}): median {their_median:.1} ms, min {their_min:.1} ms per frame; PNG {:.1} kB mean",
        r["matplotlib"].as_str().unwrap_or("?"),
        r["numpy"].as_str().unwrap_or("?"),
        py.display(),
        mean_kb(&their_bytes)
    );
    println!(
        "depth map ratio: agrivln is {:.1}× faster by medians, {:.1}× by minimums; our PNG is {:.2}× matplotlib's size; pixels: {differing} differ over {n} frames ({size_mismatch} frames of another size)",
        their_median / our_median,
        their_min / our_min,
        mean_kb(&our_bytes) / mean_kb(&their_bytes)
    );
}
