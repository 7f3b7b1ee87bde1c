//! Intervals and paired tests at the benchmark's size: 1,560 episodes (260 per scene, half
//! of high complexity) × 8 runs, every split (low, high, all, six scenes), 10,000 resamples,
//! each run compared with the first. Target: 0.5 s on the project's 2-core machine.

use criterion::{Criterion, criterion_group, criterion_main};

use agrivln_core::episode::{Complexity, EpisodeId, Place};
use agrivln_core::run::StopType;
use agrivln_eval::stats::Rng;
use agrivln_eval::uncertainty::{UncertaintyOptions, compute};
use agrivln_eval::{EpisodeScore, RunEvaluation, Splits};

fn run(r: u64) -> RunEvaluation {
    let mut rng = Rng::new(r, 0);
    let scores: Vec<EpisodeScore> = (0..1560u32)
        .map(|i| {
            let sr = (rng.below(100) < 20 + 2 * r as u32) as u8;
            let total = 2 + (i % 2) as usize;
            EpisodeScore {
                id: EpisodeId {
                    place: Place::ALL[(i % 6) as usize],
                    num: i / 6 + 1,
                },
                complexity: if i % 2 == 1 {
                    Complexity::High
                } else {
                    Complexity::Low
                },
                subtask_count: total,
                kind: if sr == 1 {
                    StopType::ValidStop
                } else {
                    StopType::Deviation
                },
                stop_t: 10.0,
                sr,
                ne: if sr == 1 {
                    0.0
                } else {
                    rng.below(9000) as f64 / 1000.0
                },
                isr: (i64::from(rng.below(total as u32 + 1)), total),
                label_stop_time: 10.0,
                steps: 60,
                judges: Vec::new(),
                tokens_prompt: None,
                tokens_completion: None,
                missing: false,
                failed_steps: 0,
                reference_fails: None,
            }
        })
        .collect();
    RunEvaluation {
        name: format!("run-{r}"),
        root: format!("run-{r}").into(),
        folders: vec![format!("run-{r}").into()],
        splits: Splits::of(&scores),
        scores,
        missing: Vec::new(),
        no_predictions: Vec::new(),
        unknown: Vec::new(),
        errors: Vec::new(),
        write_failures: 0,
        swept: Default::default(),
        warnings: Vec::new(),
        interrupted: false,
    }
}

fn bench(c: &mut Criterion) {
    let runs: Vec<RunEvaluation> = (0..8).map(run).collect();
    let opts = UncertaintyOptions::default();
    let mut g = c.benchmark_group("uncertainty");
    g.sample_size(10);
    g.bench_function("1560 episodes x 8 runs, all splits, baseline", |b| {
        b.iter(|| compute(&runs, Some(0), &opts))
    });
    g.bench_function("1560 episodes x 8 runs, all splits, intervals only", |b| {
        b.iter(|| compute(&runs, None, &opts))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
