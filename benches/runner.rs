//! Runner benchmarks, all through the code `agrivln run` uses, against the scripted chat
//! server of the tests (real HTTP on 127.0.0.1, TCP_NODELAY as Ollama and vLLM set it):
//!
//! - the step, per method (mde-hybrid, mde-matrix, agrivln's frame-only), over the shipped
//!   episodes with a warm ground-truth depth cache: frame read, npz read, matrix sampling,
//!   percentiles, turbo_r colouring and PNG encode of the map, prompt, base64 JSON body, the
//!   streamed reply, its parsing and the three atomic writes; one episode at a time, the
//!   server answering at once, so batch time ÷ steps is what the runner adds to the model;
//! - batch throughput with 8 episodes in flight against a server answering after 200 ms
//!   (ideal: 40 steps/s);
//! - memory at the benchmark's scale: `agrivln run --method mde-hybrid` (the binary) over
//!   1,560 episodes of 1280×720 frames and 360×640 depth, its resident memory sampled while
//!   it runs and its peak compared with a run over a tenth of them.
//!
//! The path timed is the one docs/architecture.md describes under "Data flow"; the files
//! written are those of docs/a2a-format.md, "Run folders".

#[path = "support/runner_data.rs"]
mod runner_data;
#[path = "../tests/suite/support/vlm_server.rs"]
mod vlm_server;

use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use agrivln_agent::batch::{BatchConfig, Lane, StlSource, run_batch};
use agrivln_agent::inputs::DepthInputs;
use agrivln_agent::mde::EstimatorInputs;
use agrivln_agent::policy::{Policy, Vlm};
use agrivln_agent::prompt::{Representation, Templates};
use agrivln_agent::vlm::{ChatClient, ChatOptions, Endpoint, RetryPolicy, Timeouts};
use agrivln_agent::{Cancel, LoopOptions};
use agrivln_core::episode::Episode;
use agrivln_depth::{Estimator, Units};
use agrivln_synth::SyntheticEstimator;
use criterion::{Criterion, criterion_group, criterion_main};

fn client(url: &str) -> ChatClient {
    ChatClient::new(
        Endpoint::parse(url, None, None).unwrap(),
        ChatOptions::default(),
        Timeouts::default(),
        RetryPolicy::default(),
    )
    .unwrap()
}

/// One batch as `agrivln run` builds it (src/cli/run.rs): one lane, depth from `depth`, the
/// subtask lists asked of the same server (`stl` None) or taken from an earlier run (as
/// `--stl-from`). Returns steps and wall time.
fn batch(
    srv: &vlm_server::Server,
    out: &Path,
    episodes: &[Arc<Episode>],
    representation: Representation,
    depth: Arc<dyn DepthInputs>,
    stl: Option<&Path>,
) -> (u64, Duration) {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let templates = Arc::new(Templates::default());
    let policy: Arc<dyn Policy> = Arc::new(Vlm {
        client: client(&srv.ollama("m")),
        templates: templates.clone(),
        representation,
        depth,
        size: (16, 9),
        max_image_side: None,
    });
    let cfg = BatchConfig {
        out: out.to_path_buf(),
        method: "bench".into(),
        loop_opts: LoopOptions::default(),
        stl: match stl {
            Some(run) => StlSource::From(run.to_path_buf()),
            None => StlSource::Llm(Arc::new(client(&srv.ollama("m"))), templates),
        },
        lanes: vec![Lane {
            policy,
            concurrency: 1,
        }],
        quiet: true,
        manifest: None,
        adopt: false,
        steal_locks: false,
        wait_for_locks: false,
        lock_timing: Default::default(),
    };
    let t = Instant::now();
    let s = rt
        .block_on(run_batch(episodes.to_vec(), cfg, Cancel::never(), None))
        .unwrap();
    assert!(s.failed.is_empty(), "{:?}", s.failed);
    assert_eq!(s.finished, episodes.len());
    (s.totals.steps, t.elapsed())
}

/// Ground truth of the shipped (synthetic) episodes, read from the cache once rendered.
fn ground_truth() -> Arc<dyn DepthInputs> {
    Arc::new(EstimatorInputs::new(
        SyntheticEstimator::new().preparer(),
        Units::Metres,
    ))
}

fn per_step(c: &mut Criterion) {
    let tmp = runner_data::bench_dir();
    // A cache of the bench's own, warmed below: what a second run of the same episodes sees.
    // Set before any thread starts.
    unsafe { std::env::set_var("AGRIVLN_CACHE", tmp.path().join("cache")) };
    let episodes = runner_data::shipped_episodes();
    // The warm-up run asks the server for the subtask lists (it must read the requests to
    // tell those apart); the timed runs take them from it, as `--stl-from` does, and the
    // server no longer parses what it is sent.
    let srv = vlm_server::Server::start();
    let warm = tmp.path().join("warm");
    let (steps, t) = batch(
        &srv,
        &warm,
        &episodes,
        Representation::Hybrid,
        ground_truth(),
        None,
    );
    srv.record
        .store(false, std::sync::atomic::Ordering::Relaxed);
    srv.requests.lock().unwrap().clear();
    println!(
        "runner step: {} shipped episodes, {steps} steps of 1280×720 frames; depth cache warmed in {:.1} s",
        episodes.len(),
        t.as_secs_f64()
    );
    let methods = [
        ("mde-hybrid", Representation::Hybrid),
        ("mde-matrix", Representation::Matrix),
        ("agrivln (frame only)", Representation::None),
    ];
    let mut g = c.benchmark_group("runner step");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(100))
        .measurement_time(Duration::from_secs(8));
    let mut report = Vec::new();
    for (name, rep) in methods {
        let mut per_step_ms = Vec::new();
        let mut round = 0;
        g.bench_function(
            format!("{name}: shipped episodes, warm depth cache, concurrency 1 (one batch)"),
            |b| {
                b.iter_custom(|iters| {
                    let mut total = Duration::ZERO;
                    for _ in 0..iters {
                        round += 1;
                        let out = tmp.path().join(format!("{name}-{round}"));
                        let (steps, t) =
                            batch(&srv, &out, &episodes, rep, ground_truth(), Some(&warm));
                        per_step_ms.push(t.as_secs_f64() * 1000.0 / steps as f64);
                        total += t;
                        let _ = std::fs::remove_dir_all(&out);
                    }
                    total
                })
            },
        );
        per_step_ms.sort_by(f64::total_cmp);
        report.push((name, per_step_ms));
    }
    g.finish();
    // A filter on the command line (`cargo bench --bench runner -- memory`) leaves some
    // groups without samples.
    for (name, ms) in report.into_iter().filter(|(_, ms)| !ms.is_empty()) {
        println!(
            "runner step, {name}: {:.2} ms per step best, {:.2} ms median over {} batches (batch time ÷ steps)",
            ms[0],
            ms[ms.len() / 2],
            ms.len()
        );
    }
}

fn throughput(c: &mut Criterion) {
    let tmp = runner_data::bench_dir();
    // 16 episodes × 11 steps (T_stop 1.8 s), 1280×720 frames.
    let eps = runner_data::copies_of_a_real_frame(&tmp.path().join("ds"), 16, 1.8);
    let srv = vlm_server::Server::start();
    srv.record
        .store(false, std::sync::atomic::Ordering::Relaxed);
    srv.set_default(|r| {
        let mut a = vlm_server::default_answer(r);
        a.delay = Duration::from_millis(200);
        a
    });
    let mut g = c.benchmark_group("throughput");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(100))
        .measurement_time(Duration::from_secs(20));
    let mut round = 0;
    let mut rates = Vec::new();
    g.bench_function("16 episodes, 200 ms model, concurrency 8", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                round += 1;
                let (steps, t) = batch_frames(&srv, &tmp.path().join(format!("run{round}")), &eps);
                rates.push(steps as f64 / t.as_secs_f64());
                total += t;
            }
            total
        })
    });
    g.finish();
    if rates.is_empty() {
        return;
    }
    let mean = rates.iter().sum::<f64>() / rates.len() as f64;
    println!(
        "throughput: {mean:.1} steps/s over {} batches = {:.0}% of the ideal 40 steps/s",
        rates.len(),
        mean / 40.0 * 100.0
    );
    // On a loaded machine a 200 ms timer fires late; the server's real delay bounds what
    // any client can reach, so report against that too.
    let timer = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    let t = Instant::now();
    for _ in 0..5 {
        timer.block_on(async { tokio::time::sleep(Duration::from_millis(200)).await });
    }
    let real = t.elapsed().as_secs_f64() / 5.0;
    let ideal = 8.0 / real;
    println!(
        "timer check: a 200 ms sleep takes {:.0} ms here, so the server allows at most {ideal:.1} steps/s; achieved {:.0}% of that",
        real * 1000.0,
        mean / ideal * 100.0
    );
}

/// The throughput batch: frame-only, subtask lists from the (slow) server too, so only
/// the steps are counted against the ideal.
fn batch_frames(srv: &vlm_server::Server, out: &Path, eps: &[Arc<Episode>]) -> (u64, Duration) {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let policy: Arc<dyn Policy> = Arc::new(Vlm {
        client: client(&srv.ollama("m")),
        templates: Arc::new(Templates::default()),
        representation: Representation::None,
        depth: Arc::new(agrivln_agent::NoDepth),
        size: (16, 9),
        max_image_side: None,
    });
    let cfg = BatchConfig {
        out: out.to_path_buf(),
        method: "agrivln".into(),
        loop_opts: LoopOptions::default(),
        stl: StlSource::Empty,
        lanes: vec![Lane {
            policy,
            concurrency: 8,
        }],
        quiet: true,
        manifest: None,
        adopt: false,
        steal_locks: false,
        wait_for_locks: false,
        lock_timing: Default::default(),
    };
    let t = Instant::now();
    let s = rt
        .block_on(run_batch(eps.to_vec(), cfg, Cancel::never(), None))
        .unwrap();
    assert!(s.failed.is_empty(), "{:?}", s.failed);
    (s.totals.steps, t.elapsed())
}

/// Memory at the benchmark's size, through the binary (not a criterion timing: one run of
/// each size, the numbers printed).
fn memory(_: &mut Criterion) {
    if std::env::var_os("AGRIVLN_BENCH_SKIP_MEMORY").is_some() {
        println!("memory: skipped (AGRIVLN_BENCH_SKIP_MEMORY)");
        return;
    }
    let tmp = runner_data::bench_dir();
    let t = Instant::now();
    let (full, tenth) = runner_data::benchmark_scale(tmp.path(), 1560);
    println!(
        "memory: wrote {} + {} episodes × {} steps (1280×720 frames and 360×640 npz, hard links of one of each) in {:.1} s",
        full.episodes,
        tenth.episodes,
        full.steps_per_episode,
        t.elapsed().as_secs_f64()
    );
    let srv = vlm_server::Server::start();
    srv.record
        .store(false, std::sync::atomic::Ordering::Relaxed);
    let url = srv.ollama("m");
    let small = runner_data::run_binary(&url, &tenth, tmp.path(), "tenth");
    let big = runner_data::run_binary(&url, &full, tmp.path(), "full");
    println!(
        "memory, agrivln run --method mde-hybrid --concurrency 8, {} episodes: peak RSS {} kB ({} steps in {:.1} s)",
        tenth.episodes,
        small.peak_kb,
        small.steps,
        small.wall.as_secs_f64()
    );
    println!(
        "memory, the same, {} episodes: peak RSS {} kB ({} steps in {:.1} s); RSS at 10% / 50% / 90% of the run: {} / {} / {} kB",
        full.episodes,
        big.peak_kb,
        big.steps,
        big.wall.as_secs_f64(),
        big.rss_at(0.1),
        big.rss_at(0.5),
        big.rss_at(0.9)
    );
    let fifth = full.episodes / 5;
    println!(
        "memory run pace: {:.1} episodes/s over its first fifth, {:.1} over its last (the machine's other load moves both)",
        big.rate_between(0, fifth),
        big.rate_between(full.episodes - fifth, full.episodes)
    );
}

criterion_group!(benches, per_step, throughput, memory);
criterion_main!(benches);
