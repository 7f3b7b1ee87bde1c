//! Runner benchmarks: per-step overhead without the model (prompt build, base64 of a
//! 1280×720 JPEG and a PNG map, reply parsing, atomic writes), and batch throughput against
//! the test server answering after 200 ms with 8 episodes in flight on one endpoint
//! (ideal: 40 steps/s). Also prints resident memory over a 500-episode batch.

#[path = "../tests/support/vlm_server.rs"]
mod vlm_server;

use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use agrivln::agent::inputs::{DepthInputs, DepthUnits};
use agrivln::agent::policy::{Policy, Vlm};
use agrivln::agent::prompt::{Representation, Templates};
use agrivln::agent::subtasks::SubtaskStates;
use agrivln::agent::vlm::{ChatClient, ChatOptions, Endpoint, RetryPolicy, Timeouts, ollama};
use agrivln::agent::{Cancel, LoopOptions};
use agrivln::batch::{BatchConfig, Lane, StlSource, run_batch};
use agrivln::episode::{Episode, EpisodeId, TimeKey};
use agrivln::run::dir::{write_log, write_predictions, write_tokens};
use agrivln::run::{Prediction, Subtask, TokenEntry};
use criterion::{Criterion, criterion_group, criterion_main};
use serde_json::json;

/// Depth from memory: a fixed 9×16 matrix and a fixed PNG.
struct MemDepth {
    png: Vec<u8>,
}

impl DepthInputs for MemDepth {
    fn matrix(
        &self,
        _: &Episode,
        _: TimeKey,
        cols: usize,
        rows: usize,
    ) -> anyhow::Result<Vec<Vec<f32>>> {
        Ok((0..rows)
            .map(|r| (0..cols).map(|c| (r * cols + c) as f32 * 0.37).collect())
            .collect())
    }
    fn map_png(&self, _: &Episode, _: TimeKey) -> anyhow::Result<Vec<u8>> {
        Ok(self.png.clone())
    }
    fn units(&self) -> DepthUnits {
        DepthUnits::Metres
    }
}

fn write_episode(root: &Path, name: &str, stop: f64, w: u32, h: u32) -> Episode {
    let dir = root.join(name);
    std::fs::create_dir_all(dir.join("frames")).unwrap();
    std::fs::write(
        dir.join("info.json"),
        json!({"instruction": "Walk to the gate and stop.", "length": 8.0}).to_string(),
    )
    .unwrap();
    std::fs::write(dir.join("label.json"), json!([{"action": "[FORWARD]", "time_range": [0.0, stop]}, {"action": "[STOP]", "time_range": [stop, stop + 1.0]}]).to_string()).unwrap();
    // Gradients with light noise: about the size of a real 1280×720 field frame.
    let mut seed = 7u32;
    let img = image::RgbImage::from_fn(w, h, |x, y| {
        seed = seed.wrapping_mul(1_103_515_245).wrapping_add(12_345);
        let n = (seed >> 28) as u8;
        image::Rgb([
            ((x / 5) as u8).wrapping_add(n),
            ((y / 3) as u8).wrapping_add(n),
            ((x + y) / 8) as u8,
        ])
    });
    let mut jpeg = std::io::Cursor::new(Vec::new());
    img.write_to(&mut jpeg, image::ImageFormat::Jpeg).unwrap();
    for k in agrivln::episode::episode::step_keys(stop) {
        std::fs::write(dir.join("frames").join(k.frame_name()), jpeg.get_ref()).unwrap();
    }
    let id: EpisodeId = name.parse().unwrap();
    Episode::load(id, &dir).unwrap().0
}

fn map_png() -> Vec<u8> {
    let img = image::RgbImage::from_fn(640, 360, |x, y| {
        image::Rgb([(x % 256) as u8, (y % 256) as u8, ((x + y) % 256) as u8])
    });
    let mut png = std::io::Cursor::new(Vec::new());
    img.write_to(&mut png, image::ImageFormat::Png).unwrap();
    png.into_inner()
}

fn stl() -> Vec<Subtask> {
    (1..=3)
        .map(|i| serde_json::from_value(json!({"step": i, "subtask": "Walk along the row of vines", "start_condition": "always", "end_condition": "the shed is reached"})).unwrap())
        .collect()
}

fn client(url: &str) -> ChatClient {
    ChatClient::new(
        Endpoint::parse(url, None, None).unwrap(),
        ChatOptions::default(),
        Timeouts::default(),
        RetryPolicy::default(),
    )
    .unwrap()
}

fn per_step(c: &mut Criterion) {
    let d = tempfile::tempdir().unwrap();
    let ep = write_episode(d.path(), "farm_1", 6.0, 1280, 720);
    let vlm = Vlm {
        client: client("ollama://127.0.0.1:9/m"),
        templates: Arc::new(Templates::default()),
        representation: Representation::Hybrid,
        depth: Arc::new(MemDepth { png: map_png() }),
        size: (16, 9),
        max_image_side: None,
    };
    let stl = stl();
    let out = d.path().join("run/farm_1");
    std::fs::create_dir_all(&out).unwrap();
    let reply = "<thought> The row of vines continues straight ahead; the shed is still far. </thought>\n<action> [FORWARD] </action>\n<state> Subtask NO.1 changes from pending to doing. </state>";
    // Thirty steps of history, as in the middle of an episode.
    let mut preds: Vec<Prediction> = Vec::new();
    let mut log = Vec::new();
    let mut tokens = Vec::new();
    let mut states = SubtaskStates::initial(&stl);
    for i in 0..30 {
        let k = TimeKey::from_step(i);
        let mut p = Prediction::new(k, Some("[FORWARD]"));
        p.thought =
            Some("The row of vines continues straight ahead; the shed is still far.".into());
        p.extra.insert("raw_reply".into(), reply.into());
        preds.push(p);
        log.push(states.log_entry(k));
        tokens.push(TokenEntry {
            place: "farm".into(),
            time: k.to_string(),
            token_prompt: Some(2200),
            token_completion: Some(190),
            extra: Default::default(),
        });
    }
    let key = TimeKey::from_step(30);
    println!(
        "frame: {} bytes of JPEG (1280×720); map: {} bytes of PNG (640×360)",
        std::fs::metadata(ep.frame_path(key)).unwrap().len(),
        map_png().len()
    );
    c.bench_function(
        "step overhead (hybrid: JPEG 1280x720 + PNG map, prompt, base64, parse, 3 atomic writes)",
        |b| {
            b.iter(|| {
                let prepared = vlm.prepare(&ep, key).unwrap();
                let messages = vlm.messages(&stl, &states, &prepared);
                let body = serde_json::to_vec(&ollama::body(
                    "qwen2.5vl:32b",
                    &messages,
                    &ChatOptions::default(),
                ))
                .unwrap();
                std::hint::black_box(body.len());
                let r = agrivln::agent::reply::parse(reply);
                let mut s = states.clone();
                s.apply(r.state.as_deref());
                let mut p = preds.clone();
                let mut pred = Prediction::new(key, r.action.as_deref());
                pred.thought = r.thought;
                pred.extra.insert("raw_reply".into(), reply.into());
                p.push(pred);
                let mut l = log.clone();
                l.push(s.log_entry(key.next_step()));
                let mut t = tokens.clone();
                t.push(TokenEntry {
                    place: "farm".into(),
                    time: key.to_string(),
                    token_prompt: Some(2200),
                    token_completion: Some(190),
                    extra: Default::default(),
                });
                write_tokens(&out, &t).unwrap();
                write_log(&out, &l).unwrap();
                write_predictions(&out, &p).unwrap();
            })
        },
    );
    // The same work split in two, to see where the time goes.
    c.bench_function("step part: prepare + prompt + base64 JSON body", |b| {
        b.iter(|| {
            let prepared = vlm.prepare(&ep, key).unwrap();
            let messages = vlm.messages(&stl, &states, &prepared);
            std::hint::black_box(
                ollama::body("qwen2.5vl:32b", &messages, &ChatOptions::default()).len(),
            );
        })
    });
    c.bench_function(
        "step part: parse + 3 atomic writes (31-step history)",
        |b| {
            b.iter(|| {
                let r = agrivln::agent::reply::parse(reply);
                let mut p = preds.clone();
                p.push(Prediction::new(key, r.action.as_deref()));
                write_tokens(&out, &tokens).unwrap();
                write_log(&out, &log).unwrap();
                write_predictions(&out, &p).unwrap();
            })
        },
    );
    states.apply(Some("x"));
}

/// Runs a batch of `n` episodes (`stop` s each) against `srv` and returns steps and time.
fn batch(
    srv: &vlm_server::Server,
    root: &Path,
    episodes: &[Arc<Episode>],
    concurrency: usize,
    out: &str,
) -> (u64, Duration) {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let policy: Arc<dyn Policy> = Arc::new(Vlm {
        client: client(&srv.ollama("m")),
        templates: Arc::new(Templates::default()),
        representation: Representation::None,
        depth: Arc::new(agrivln::agent::NoDepth),
        size: (16, 9),
        max_image_side: None,
    });
    let cfg = BatchConfig {
        out: root.join(out),
        method: "agrivln".into(),
        loop_opts: LoopOptions::default(),
        stl: StlSource::Empty,
        lanes: vec![Lane {
            policy,
            concurrency,
        }],
        quiet: true,
        manifest: None,
        adopt: false,
        steal_locks: false,
    };
    let t = Instant::now();
    let s = rt
        .block_on(run_batch(episodes.to_vec(), cfg, Cancel::never(), None))
        .unwrap();
    assert!(s.failed.is_empty(), "{:?}", s.failed);
    (s.totals.steps, t.elapsed())
}

fn rss_kb() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
        })
        .unwrap_or(0)
}

fn throughput(c: &mut Criterion) {
    // AGRIVLN_BENCH_DIR puts the dataset and runs elsewhere (e.g. /dev/shm, to take disk
    // contention out of the number).
    let d = match std::env::var_os("AGRIVLN_BENCH_DIR") {
        Some(p) => tempfile::tempdir_in(p).unwrap(),
        None => tempfile::tempdir().unwrap(),
    };
    // 16 episodes × 11 steps (T_stop 1.8 s), 1280×720 frames.
    let eps: Vec<Arc<Episode>> = (1..=16)
        .map(|i| {
            Arc::new(write_episode(
                &d.path().join("ds"),
                &format!("farm_{i}"),
                1.8,
                1280,
                720,
            ))
        })
        .collect();
    let srv = vlm_server::Server::start();
    srv.record
        .store(false, std::sync::atomic::Ordering::Relaxed);
    srv.set_default(|_| {
        let mut a = vlm_server::Answer::ok(vlm_server::FORWARD);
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
                let (steps, t) = batch(&srv, d.path(), &eps, 8, &format!("run{round}"));
                rates.push(steps as f64 / t.as_secs_f64());
                total += t;
            }
            total
        })
    });
    g.finish();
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

    // Memory over 500 episodes: the model answers at once; RSS after 100 and after 500.
    let fast = vlm_server::Server::start();
    fast.record
        .store(false, std::sync::atomic::Ordering::Relaxed);
    let small: Vec<Arc<Episode>> = (1..=500)
        .map(|i| {
            Arc::new(write_episode(
                &d.path().join("ds500"),
                &format!("garden_{i}"),
                0.6,
                64,
                36,
            ))
        })
        .collect();
    let (_, _) = batch(&fast, d.path(), &small[..100], 8, "mem100");
    let after100 = rss_kb();
    let (steps, t) = batch(&fast, d.path(), &small, 8, "mem500");
    let after500 = rss_kb();
    println!(
        "memory: RSS {after100} kB after a 100-episode batch, {after500} kB after a 500-episode batch ({steps} steps in {:.1} s)",
        t.as_secs_f64()
    );
}

criterion_group!(benches, per_step, throughput);
criterion_main!(benches);
