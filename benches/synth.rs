//! Benchmark: one 1280×720 colour frame plus its 360×640 exact depth, per scene.
//! Target: ≤ 250 ms on 2 cores.
//!
//! `synth_depth_640x360` times the exact depth alone, what the ground-truth cache renders
//! again when a file is missing (docs/commands.md, "`agrivln cache`").

use std::hint::black_box;

use agrivln_core::episode::{Place, TimeKey};
use agrivln_synth::{FRAME_SIZE, SynthEpisode, SynthSpec};
use criterion::{Criterion, criterion_group, criterion_main};

fn frame_and_depth(c: &mut Criterion) {
    let mut g = c.benchmark_group("synth_frame_1280x720_plus_depth_640x360");
    g.sample_size(10);
    g.measurement_time(std::time::Duration::from_secs(6));
    for place in Place::ALL {
        let ep = SynthEpisode::generate(SynthSpec::derive(1, place, 1)).expect("current version");
        let key = TimeKey::from_step(5);
        g.bench_function(place.as_str(), |b| {
            b.iter(|| {
                let img = ep.frame(key, FRAME_SIZE.0, FRAME_SIZE.1);
                let depth = ep.depth(key);
                black_box((img, depth))
            })
        });
    }
    g.finish();
}

fn depth_only(c: &mut Criterion) {
    let mut g = c.benchmark_group("synth_depth_640x360");
    g.sample_size(10);
    g.measurement_time(std::time::Duration::from_secs(4));
    for place in Place::ALL {
        let ep = SynthEpisode::generate(SynthSpec::derive(1, place, 1)).expect("current version");
        let key = TimeKey::from_step(5);
        g.bench_function(place.as_str(), |b| b.iter(|| black_box(ep.depth(key))));
    }
    g.finish();
}

criterion_group!(benches, frame_and_depth, depth_only);
criterion_main!(benches);
