//! The claim finder on one long thought: `agrivln_claims::analyse` on thoughts of 1 MB and
//! 2 MB in the shapes that stress it (many claims in one sentence, one claim in a sentence
//! without punctuation, a Markdown table, a bullet list, prose with corrections), against a
//! printed 16×9 matrix. The target: 1 MB in at most 1 s, and linear (2 MB in about
//! twice the time).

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

criterion_group!(benches, bench);
criterion_main!(benches);
