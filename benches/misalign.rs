//! `agrivln misalign` at the size of the whole A2A benchmark: 1,560 episodes × 60 steps
//! (93,600 thoughts, each with a depth claim) of an `mde-matrix` run whose depth is an npz
//! cache, as a Depth Pro run's is. Timed: loading the dataset, rebuilding every step's
//! matrix from its npz file, extracting, resolving and judging the claims, and the report.
//!
//! The tree is `benches/support/scale.rs`'s (labels, info, STL, log, token), with
//! predict.json rewritten to carry claims and a depth folder of 360×640 float32 npz files.
//! Sixty distinct frames are hard-linked into every episode's folder (93,600 files would
//! take 86 GB), so the reads come from the page cache: the figure is the finder's own
//! cost, not the disk's.

use std::path::Path;
use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use ndarray::Array2;
use serde_json::json;

use agrivln_claims::finder::{FindOptions, find_run};
use agrivln_claims::report::{Format, render};
use agrivln_core::episode::{Dataset, Episode, TimeKey};
use agrivln_core::run::RunManifest;
use agrivln_depth::npz::write_depth;
use agrivln_depth::{DepthMatrix, MatrixSize};

#[path = "support/scale.rs"]
mod scale;

const EPISODES: usize = 1560;
const STEPS: usize = 60;

/// A frame: ground rising towards the bottom, a near object in a corner, noise.
fn frame(i: usize) -> Array2<f32> {
    Array2::from_shape_fn((360, 640), |(y, x)| {
        let ground = if y > 180 {
            0.38 * 300.0 / (y - 170) as f32
        } else {
            80.0
        };
        let corner = (x < 140 && y < 200).then_some(0.3 + i as f32 * 0.02);
        let noise = ((x * 31 + y * 17 + i * 7) % 97) as f32 * 0.001;
        corner.unwrap_or(ground.min(80.0)) + noise
    })
}

fn setup(root: &Path) {
    scale::write_tree(root, EPISODES, STEPS);
    let frames = root.join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    let mut matrices = Vec::new();
    for i in 0..STEPS {
        let f = frame(i);
        write_depth(&frames.join(format!("{i}.npz")), &f).unwrap();
        matrices.push(DepthMatrix::sample_size(&f, MatrixSize::DEFAULT).unwrap());
    }
    let depth = root.join("depth");
    let run = root.join("runs/scale-run");
    let (ds, _) = Dataset::discover(&root.join("dataset")).unwrap();
    for e in &ds.episodes {
        let dir = depth.join(e.id.to_string());
        std::fs::create_dir_all(&dir).unwrap();
        let mut preds = Vec::with_capacity(STEPS);
        for (i, m) in matrices.iter().enumerate() {
            let key = TimeKey::from_step(i);
            std::fs::hard_link(
                frames.join(format!("{i}.npz")),
                dir.join(format!("frame_{key}.npz")),
            )
            .unwrap();
            let near = m
                .values
                .iter()
                .flatten()
                .copied()
                .fold(f64::INFINITY, f64::min);
            let centre = m.values[4][8];
            let thought = format!(
                "The subtask is still in progress. The closest depth value is approximately {near} meters, the person straight ahead, while the path in the centre reads {centre} m, so I keep walking. Seeing the object is not reaching it."
            );
            let action = if i + 3 >= STEPS {
                "[STOP]"
            } else {
                "[FORWARD]"
            };
            preds.push(
                json!({"time": key.to_string(), "action": action, "thought": thought,
                              "state": "Subtask NO.1 keeps state of doing.", "judge": "null"}),
            );
        }
        std::fs::write(
            run.join(e.id.to_string()).join("predict.json"),
            serde_json::to_vec_pretty(&preds).unwrap(),
        )
        .unwrap();
    }
    std::fs::write(depth.join("meta.json"), r#"{"units": "metres"}"#).unwrap();
    let mut m = RunManifest::new("mde-matrix");
    m.representation = Some("matrix".into());
    m.estimator = Some("cache".into());
    m.depth_source = Some(depth.display().to_string());
    m.matrix = Some("16x9".into());
    agrivln_core::fsio::write_json(&RunManifest::path(&run), &m, 2).unwrap();
}

fn once(root: &Path) -> usize {
    let (ds, _) = Dataset::discover(&root.join("dataset")).unwrap();
    let episodes: Vec<Episode> = ds.load_all().into_iter().map(|r| r.unwrap().0).collect();
    let r = find_run(
        &episodes,
        &root.join("runs/scale-run"),
        &FindOptions::default(),
    )
    .unwrap();
    assert!(r.errors.is_empty(), "{:?}", &r.errors[..1]);
    let claims: usize = r
        .episodes
        .iter()
        .flat_map(|e| &e.claimed)
        .map(|s| s.findings.len())
        .sum();
    let out = render(
        std::slice::from_ref(&r),
        Format::Table,
        agrivln_claims::report::Listing {
            limit: 20,
            ..Default::default()
        },
    );
    assert!(out.contains("scale-run"));
    claims
}

fn bench_misalign(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let t = Instant::now();
    setup(dir.path());
    eprintln!("tree written in {:.1} s", t.elapsed().as_secs_f64());
    // Two claims per step, every one resolved against its step's matrix.
    assert_eq!(once(dir.path()), 2 * EPISODES * STEPS);
    let mut g = c.benchmark_group("misalign 1560 episodes x 60 steps");
    g.sample_size(10);
    g.bench_function("npz cache run, a claim in every thought", |b| {
        b.iter(|| once(dir.path()))
    });
    g.finish();
}

/// One thought that repeats a claim until it is 0.12 MB, then 1.2 MB: the second must take
/// about ten times the first (linear; docs/limits.md asks at most 1 s per MB). Each
/// number once lower-cased the rest of the thought and looked its sentence up by a scan,
/// which made 1.2 MB take a minute.
fn bench_long_thought(c: &mut Criterion) {
    let mut g = c.benchmark_group("extract one long thought");
    g.sample_size(10);
    for repeats in [5_000usize, 50_000] {
        let thought = "The post is 0.97 m ahead, so I keep going. ".repeat(repeats);
        let mb = thought.len() as f64 / 1e6;
        g.bench_function(format!("{mb:.2} MB"), |b| {
            b.iter(|| {
                let claims = agrivln_claims::extract(&thought, &[]);
                assert_eq!(claims.len(), repeats);
                claims.len()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench_misalign, bench_long_thought);
criterion_main!(benches);
