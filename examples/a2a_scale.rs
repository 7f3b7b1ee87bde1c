//! Writes an A2A-sized dataset and run tree for benchmarking the evaluator and the
//! inspector: `cargo run --release --example a2a_scale -- OUT [EPISODES] [STEPS] [RUNS]`
//! (default 1,560 × 60 × 1 run, the size of the whole benchmark). The same generator feeds
//! `benches/eval.rs` and `benches/tui.rs`; runs after the first are `runs/scale-run-2` …
//! copies of the first, so `agrivln view OUT/dataset --run OUT/runs/scale-run …` opens
//! the whole benchmark with several runs.

#[path = "../benches/support/scale.rs"]
mod scale;

fn main() {
    let mut args = std::env::args().skip(1);
    let Some(out) = args.next() else {
        eprintln!("usage: a2a_scale OUT [EPISODES] [STEPS] [RUNS]");
        std::process::exit(2);
    };
    let episodes = args.next().and_then(|s| s.parse().ok()).unwrap_or(1560);
    let steps = args.next().and_then(|s| s.parse().ok()).unwrap_or(60);
    if steps < 3 {
        eprintln!(
            "a2a_scale: STEPS must be at least 3 (a step before the stop and the 0.4 s after it)"
        );
        std::process::exit(2);
    }
    let runs: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(1);
    let t = std::time::Instant::now();
    let root = std::path::Path::new(&out);
    scale::write_tree(root, episodes, steps);
    for k in 2..=runs {
        copy_dir(
            &root.join("runs/scale-run"),
            &root.join(format!("runs/scale-run-{k}")),
        );
    }
    eprintln!(
        "wrote {episodes} episodes × {steps} steps to {out}/dataset and {runs} run(s) under {out}/runs in {:.1} s",
        t.elapsed().as_secs_f64()
    );
}

fn copy_dir(from: &std::path::Path, to: &std::path::Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let dest = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &dest);
        } else {
            std::fs::copy(e.path(), dest).unwrap();
        }
    }
}
