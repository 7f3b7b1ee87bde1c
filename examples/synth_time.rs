//! Renders the bench's frame plus depth per scene and prints a hash of each, so CPU work
//! can be measured on a busy machine and output changes spotted:
//!
//! `RAYON_NUM_THREADS=1 perf stat -e task-clock target/release/examples/synth_time [scene|all] [iterations] [png dir]`
//!
//! (or under `valgrind --tool=callgrind` for instruction counts). With `SPLIT=1` it also
//! times primary and shadow rays separately.
use agrivln_core::episode::{Place, TimeKey};
use agrivln_synth::{FRAME_SIZE, SynthEpisode, SynthSpec};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let which = args.get(1).cloned().unwrap_or_else(|| "all".into());
    let iters: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let out = args.get(3).cloned();
    for place in Place::ALL {
        if which != "all" && which != place.as_str() {
            continue;
        }
        let ep = SynthEpisode::generate(SynthSpec::derive(1, place, 1)).unwrap();
        let key = TimeKey::from_step(5);
        if std::env::var("SPLIT").is_ok() {
            split(&ep, key);
        }
        let t = std::time::Instant::now();
        let (mut img, mut d) = (None, None);
        for _ in 0..iters {
            img = Some(ep.frame(key, FRAME_SIZE.0, FRAME_SIZE.1));
            d = Some(ep.depth(key));
        }
        let dt = t.elapsed().as_secs_f64() / iters as f64;
        let img = img.unwrap();
        let d = d.unwrap();
        let h = img
            .as_raw()
            .iter()
            .fold(0u64, |a, &b| a.wrapping_mul(31).wrapping_add(b as u64));
        let hd = d.iter().fold(0u64, |a, &b| {
            a.wrapping_mul(31).wrapping_add(b.to_bits() as u64)
        });
        println!(
            "{} {:.1} ms rgb {:016x} depth {:016x}",
            place.as_str(),
            dt * 1e3,
            h,
            hd
        );
        if let Some(dir) = &out {
            img.save(format!("{dir}/{}.png", place.as_str())).unwrap();
        }
    }
}

/// Times the colour frame's primary rays and its shadow rays on their own.
fn split(ep: &SynthEpisode, key: TimeKey) {
    use agrivln_synth::geometry::Ray;
    let sc = &ep.scene;
    let cam = ep.camera(key);
    let rays = cam.rays(FRAME_SIZE.0, FRAME_SIZE.1);
    let t = std::time::Instant::now();
    let mut hits = Vec::new();
    let mut nobj = 0;
    let mut nground = 0;
    for y in 0..FRAME_SIZE.1 {
        for x in 0..FRAME_SIZE.0 {
            let (r, _) = rays.ray(x, y);
            if let Some(h) = sc.intersect(&r) {
                match h.surface {
                    agrivln_synth::scene::Surface::Ground => nground += 1,
                    _ => nobj += 1,
                }
                if h.t < 40.0 && h.n.dot(sc.sky.sun) > 0.0 {
                    hits.push((r.at(h.t), h.n));
                }
            }
        }
    }
    let tp = t.elapsed();
    let t = std::time::Instant::now();
    let mut occ = 0;
    for &(p, n) in &hits {
        if sc.occluded(&Ray::new(p + n * 2e-3, sc.sky.sun), 60.0) {
            occ += 1;
        }
    }
    let ts = t.elapsed();
    eprintln!(
        "objects {} primary {:?} (obj {} ground {}) shadow {:?} ({} rays, {} occluded)",
        sc.objects.len(),
        tp,
        nobj,
        nground,
        ts,
        hits.len(),
        occ
    );
}
