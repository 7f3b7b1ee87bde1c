//! Evaluating the whole A2A benchmark size (1,560 episodes × 60 steps) from disk, as
//! `agrivln eval --write-evaluate` does: load labels and run files, score, write
//! evaluate.json and the judges.
//!
//! Three cases: a first evaluation (judges still "null", no evaluate.json: every
//! predict.json is rewritten), writing every evaluate.json of a run whose judges are
//! current, and a re-evaluation of an already evaluated run (files compared, left alone).

use std::path::Path;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};

use agrivln_core::episode::{Dataset, Episode};
use agrivln_core::run::RunDir;
use agrivln_eval::{EvalOptions, evaluate_run};

#[path = "support/scale.rs"]
mod scale;

#[path = "../tests/suite/common/mod.rs"]
mod common;
use common::copy_dir;

fn load(root: &Path) -> Vec<Episode> {
    let (ds, _) = Dataset::discover(root).unwrap();
    ds.load_all().into_iter().map(|r| r.unwrap().0).collect()
}

fn evaluate(ds_root: &Path, run: &RunDir) -> f64 {
    let episodes = load(ds_root);
    let opts = EvalOptions {
        write_evaluate: true,
        ..Default::default()
    };
    let ev = evaluate_run(&episodes, run, &opts);
    assert!(ev.errors.is_empty());
    ev.splits.all.unwrap().sr
}

fn bench_eval(c: &mut Criterion) {
    let pristine = tempfile::tempdir().unwrap();
    scale::write_tree(pristine.path(), 1560, 60);
    let work = tempfile::tempdir().unwrap();
    let ds_root = pristine.path().join("dataset");
    let run_root = work.path().join("scale-run");
    let run = RunDir::new(&run_root);
    let mut g = c.benchmark_group("eval 1560 episodes x 60 steps");
    g.sample_size(10);
    g.bench_function("first evaluation (rewrites every predict.json)", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                // Restore the unevaluated run; the copy is not timed.
                let _ = std::fs::remove_dir_all(&run_root);
                copy_dir(&pristine.path().join("runs/scale-run"), &run_root);
                // A run being evaluated was written long before: its files are on disk, not
                // waiting in the page cache to be written while we measure.
                let _ = std::process::Command::new("sync").status();
                let t = Instant::now();
                std::hint::black_box(evaluate(&ds_root, &run));
                total += t.elapsed();
            }
            total
        })
    });
    g.bench_function(
        "writing every evaluate.json (judges already current)",
        |b| {
            evaluate(&ds_root, &run);
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                for _ in 0..iters {
                    for e in std::fs::read_dir(&run_root).unwrap() {
                        let _ = std::fs::remove_file(e.unwrap().path().join("evaluate.json"));
                    }
                    let _ = std::process::Command::new("sync").status();
                    let t = Instant::now();
                    std::hint::black_box(evaluate(&ds_root, &run));
                    total += t.elapsed();
                }
                total
            })
        },
    );
    g.bench_function("re-evaluation (files already current)", |b| {
        evaluate(&ds_root, &run);
        b.iter(|| evaluate(&ds_root, &run))
    });
    g.finish();
}

criterion_group!(benches, bench_eval);
criterion_main!(benches);
