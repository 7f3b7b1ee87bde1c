//! The claim finder on one long thought, and on a labelled run against the evaluator.
//!
//! - `agrivln_claims::analyse` on thoughts of 1 MB and 2 MB in the shapes that stress it
//!   (many claims in one sentence, one claim in a sentence without punctuation, a Markdown
//!   table, a bullet list, prose with corrections), against a printed 16×9 matrix: 1 MB in
//!   at most 1 s, and linear (2 MB in about twice the time).
//! - `misalign` (`find_run` and the report) on the shipped synthetic episodes with the
//!   sample run (176 steps, 528 claims, label maps as object truth), warm, beside `eval` of
//!   the same run (`evaluate_run`, nothing written) in the same process: the issue asks for
//!   at most 3× eval's time.

use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};

fn matrix() -> Vec<Vec<f64>> {
    (0..9)
        .map(|r| {
            (0..16)
                .map(|c| ((r * 16 + c) as f64 * 0.37 % 20.0 * 100.0).round() / 100.0)
                .collect()
        })
        .collect()
}

/// `unit` repeated to `bytes`.
fn fill(unit: &str, bytes: usize) -> String {
    unit.repeat(bytes / unit.len() + 1)
}

fn shapes(bytes: usize) -> Vec<(&'static str, String)> {
    vec![
        (
            "claims",
            fill(
                "The post is 0.37 m ahead, the crate 0.74 m on the left. ",
                bytes,
            ),
        ),
        ("one-sentence", {
            let mut s = String::from("The minimum depth is 0.37 m ");
            s.push_str(&fill("and the field goes on with rows of crops ", bytes));
            s
        }),
        ("table", {
            let mut s = String::from("| Object | Position | Depth (m) |\n|---|---|---|\n");
            s.push_str(&fill(
                "| crate | left | 0.74 |\n| target person | centre | 1.11 |\n",
                bytes,
            ));
            s
        }),
        (
            "bullets",
            fill(
                "- **Target:** the farmer\n- **Position:** top\n- **Depth:** 1.11 m\n",
                bytes,
            ),
        ),
        (
            "corrections",
            fill(
                "At first I thought the 0.37 m reading was the farmer, but looking again it belongs to the box ahead. The blue tank is not at 0.74 m; that value is the track. ",
                bytes,
            ),
        ),
    ]
}

fn bench(c: &mut Criterion) {
    let m = matrix();
    let mut g = c.benchmark_group("claims_long_thought");
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    for mb in [1usize, 2] {
        for (name, text) in shapes(mb << 20) {
            g.bench_with_input(BenchmarkId::new(name, format!("{mb}MB")), &text, |b, t| {
                b.iter(|| agrivln_claims::analyse(t, &m, None).len())
            });
        }
    }
    g.finish();
}

fn bench_labelled_run(c: &mut Criterion) {
    use agrivln_claims::finder::{FindOptions, find_run};
    use agrivln_core::episode::{Dataset, Episode};
    use agrivln_core::run::RunDir;
    use agrivln_eval::{EvalOptions, evaluate_run};

    let cache = tempfile::tempdir().unwrap();
    // SAFETY: set before any thread of this process reads the environment.
    unsafe { std::env::set_var("AGRIVLN_CACHE", cache.path()) };
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let (ds, _) = Dataset::discover(&root.join("episodes")).unwrap();
    let load = || -> Vec<Episode> { ds.load_all().into_iter().map(|r| r.unwrap().0).collect() };
    let run_root = root.join("sample-runs/depth-rule");
    let run = RunDir::new(&run_root);
    let misalign = || {
        let r = find_run(&load(), &run_root, &FindOptions::default()).unwrap();
        let out = agrivln_claims::report::render(
            std::slice::from_ref(&r),
            agrivln_claims::report::Format::Table,
            agrivln_claims::report::Listing::default(),
        );
        assert!(out.contains("528"), "{out}");
        out.len()
    };
    let eval = || {
        let ev = evaluate_run(&load(), &run, &EvalOptions::default());
        assert!(ev.errors.is_empty());
        ev.splits.all.map(|a| a.sr)
    };
    // The ground truth rendered and its frames summarised once, as after a first pass.
    misalign();
    let mut g = c.benchmark_group("labelled run, warm");
    g.sample_size(20).measurement_time(Duration::from_secs(10));
    g.bench_function("eval", |b| b.iter(eval));
    g.bench_function("misalign", |b| b.iter(misalign));
    g.finish();
}

criterion_group!(benches, bench, bench_labelled_run);
criterion_main!(benches);
