//! Writes an A2A-sized dataset and run tree for benchmarking the evaluator:
//! `cargo run --release --example a2a_scale -- OUT [EPISODES] [STEPS]` (default 1,560 × 60,
//! the size of the whole benchmark). The same generator feeds `benches/eval.rs`.

#[path = "../benches/support/scale.rs"]
mod scale;

fn main() {
    let mut args = std::env::args().skip(1);
    let Some(out) = args.next() else {
        eprintln!("usage: a2a_scale OUT [EPISODES] [STEPS]");
        std::process::exit(2);
    };
    let episodes = args.next().and_then(|s| s.parse().ok()).unwrap_or(1560);
    let steps = args.next().and_then(|s| s.parse().ok()).unwrap_or(60);
    let t = std::time::Instant::now();
    scale::write_tree(std::path::Path::new(&out), episodes, steps);
    eprintln!(
        "wrote {episodes} episodes × {steps} steps to {out}/dataset and {out}/runs/scale-run in {:.1} s",
        t.elapsed().as_secs_f64()
    );
}
