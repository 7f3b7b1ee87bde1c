//! Depth post-processing at 360×640: the depth map from an npz file against the reference's
//! matplotlib render of the same files in the same run (`tools/bench_matplotlib.py`, in its
//! own process), then the parts: map render, matrix sampling, npz write + read (compressed, as
//! the reference caches; and plain).

#[path = "support/matplotlib_side.rs"]
mod matplotlib_side;

use std::hint::black_box;
use std::io::Cursor;

use agrivln_depth::Colormap;
use agrivln_depth::map::{encode_png, render_depth_map};
use agrivln_depth::matrix::DepthMatrix;
use agrivln_depth::npz::{encode_depth, read_depth, write_depth};
use criterion::{Criterion, criterion_group, criterion_main};
use ndarray::Array2;
use ndarray_npy::{NpzReader, NpzWriter};

/// A plausible outdoor depth: ground rising to a horizon, some texture, sky at 80 m.
fn scene() -> Array2<f32> {
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    Array2::from_shape_fn((360, 640), |(y, x)| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        let noise = (state >> 40) as f32 / (1u64 << 24) as f32;
        if y < 140 {
            80.0
        } else {
            let ground = 1.5 * 220.0 / (y as f32 - 139.0);
            ground + 0.3 * noise + 0.002 * x as f32
        }
    })
}

fn benches(c: &mut Criterion) {
    matplotlib_side::side_by_side(c);
    let d = scene();
    c.bench_function("depth_map_render_png_360x640", |b| {
        b.iter(|| encode_png(&render_depth_map(black_box(&d), Colormap::TURBO_R)))
    });
    c.bench_function("depth_map_render_only_360x640", |b| {
        b.iter(|| render_depth_map(black_box(&d), Colormap::TURBO_R))
    });
    c.bench_function("depth_matrix_16x9", |b| {
        b.iter(|| DepthMatrix::sample(black_box(&d), 16, 9).unwrap())
    });
    c.bench_function("depth_matrix_64x36_prompt_text", |b| {
        b.iter(|| {
            DepthMatrix::sample(black_box(&d), 64, 36)
                .unwrap()
                .to_prompt_text()
        })
    });
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("frame_0'0.npz");
    c.bench_function("npz_write_read_360x640", |b| {
        b.iter(|| {
            write_depth(&p, black_box(&d)).unwrap();
            read_depth(&p).unwrap()
        })
    });
    c.bench_function("npz_encode_decode_plain_360x640", |b| {
        b.iter(|| {
            let mut buf = Cursor::new(Vec::new());
            let mut w = NpzWriter::new(&mut buf);
            w.add_array("depth", black_box(&d)).unwrap();
            w.finish().unwrap();
            let mut r = NpzReader::new(Cursor::new(buf.into_inner())).unwrap();
            let back: Array2<f32> = r.by_name("depth").unwrap();
            back
        })
    });
    c.bench_function("npz_encode_decode_compressed_360x640", |b| {
        b.iter(|| {
            let mut buf = Cursor::new(Vec::new());
            let mut w = NpzWriter::new_compressed(&mut buf);
            w.add_array("depth", black_box(&d)).unwrap();
            w.finish().unwrap();
            let mut r = NpzReader::new(Cursor::new(buf.into_inner())).unwrap();
            let back: Array2<f32> = r.by_name("depth").unwrap();
            back
        })
    });
    c.bench_function("npz_encode_only_360x640", |b| {
        b.iter(|| encode_depth(black_box(&d)))
    });
}

criterion_group!(depth, benches);
criterion_main!(depth);
