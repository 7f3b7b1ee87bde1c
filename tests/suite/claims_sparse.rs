//! The finder's row reader gives exactly the matrix the full npz reader (the runner's)
//! gives, for every float type and byte order numpy writes, and leaves to the full reader
//! what it does not take as it is.

use std::io::Write;

use agrivln_claims::sparse;
use agrivln_depth::npz::read_depth_array;
use agrivln_depth::{DepthMatrix, MatrixSize};

fn npy(descr: &str, fortran: bool, shape: &str, data: &[u8]) -> Vec<u8> {
    let mut text = format!(
        "{{'descr': '{descr}', 'fortran_order': {}, 'shape': {shape}, }}",
        if fortran { "True" } else { "False" }
    );
    while (10 + text.len() + 1) % 64 != 0 {
        text.push(' ');
    }
    text.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((text.len() as u16).to_le_bytes());
    out.extend(text.as_bytes());
    out.extend(data);
    out
}

fn npz(member: Vec<u8>, deflate: bool) -> Vec<u8> {
    let mut w = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let method = if deflate {
        zip::CompressionMethod::Deflated
    } else {
        zip::CompressionMethod::Stored
    };
    let opts = zip::write::SimpleFileOptions::default().compression_method(method);
    // Another array first, as numpy.savez(f, other=…, depth=…) writes.
    w.start_file("other.npy", opts).unwrap();
    w.write_all(&npy("<f4", false, "(1, 1)", &[0; 4])).unwrap();
    w.start_file("depth.npy", opts).unwrap();
    w.write_all(&member).unwrap();
    w.finish().unwrap().into_inner()
}

/// Values with many decimals, some on rounding edges (x.xx5).
fn value(y: usize, x: usize) -> f64 {
    0.3 + (y * 640 + x) as f64 * 0.000_137 + if x % 7 == 0 { 0.005 } else { 0.0 }
}

fn data(descr: &str, fortran: bool) -> Vec<u8> {
    let mut out = Vec::new();
    let cells: Vec<(usize, usize)> = if fortran {
        (0..640)
            .flat_map(|x| (0..360).map(move |y| (y, x)))
            .collect()
    } else {
        (0..360)
            .flat_map(|y| (0..640).map(move |x| (y, x)))
            .collect()
    };
    for (y, x) in cells {
        let v = value(y, x);
        match descr {
            "<f4" => out.extend((v as f32).to_le_bytes()),
            ">f4" => out.extend((v as f32).to_be_bytes()),
            "<f8" => out.extend(v.to_le_bytes()),
            ">f8" => out.extend(v.to_be_bytes()),
            // float16 of small values: exact halves of the pattern.
            "<f2" => out.extend(half(v).to_le_bytes()),
            _ => unreachable!(),
        }
    }
    out
}

/// A float16 near `v` (normal range, truncated mantissa).
fn half(v: f64) -> u16 {
    let b = (v as f32).to_bits();
    let exp = ((b >> 23) & 0xff) as i32 - 127 + 15;
    (((b >> 16) & 0x8000) | ((exp as u32) << 10) | ((b >> 13) & 0x3ff)) as u16
}

#[test]
fn rows_read_alone_give_the_full_readers_matrix() {
    let d = tempfile::tempdir().unwrap();
    for size in ["16x9", "32x18", "64x36"] {
        let size: MatrixSize = size.parse().unwrap();
        for descr in ["<f4", ">f4", "<f8", ">f8", "<f2"] {
            let p = d.path().join(format!("{}-{size}.npz", &descr[1..]));
            std::fs::write(
                &p,
                npz(npy(descr, false, "(360, 640)", &data(descr, false)), false),
            )
            .unwrap();
            let full = DepthMatrix::sample_array(&read_depth_array(&p).unwrap(), size).unwrap();
            let fast = sparse::matrix(&p, size).expect("a stored C-order frame is read by rows");
            assert_eq!(fast, full, "{descr} {size}");
        }
    }
}

#[test]
fn leaves_other_files_to_the_full_reader() {
    let d = tempfile::tempdir().unwrap();
    let size = MatrixSize::DEFAULT;
    let cases = [
        (
            "deflated",
            npz(npy("<f4", false, "(360, 640)", &data("<f4", false)), true),
        ),
        (
            "fortran",
            npz(npy("<f4", true, "(360, 640)", &data("<f4", true)), false),
        ),
        (
            "small",
            npz(npy("<f4", false, "(36, 64)", &[0; 36 * 64 * 4]), false),
        ),
        (
            "lying",
            npz(npy("<f4", false, "(360, 640)", &[0; 1024]), false),
        ),
        (
            "integers",
            npz(npy("<i4", false, "(360, 640)", &[0; 360 * 640 * 4]), false),
        ),
        ("not a zip", b"PK nonsense".to_vec()),
    ];
    for (name, bytes) in cases {
        let p = d.path().join(format!("{name}.npz"));
        std::fs::write(&p, bytes).unwrap();
        assert!(sparse::matrix(&p, size).is_none(), "{name}");
    }
    assert!(sparse::matrix(&d.path().join("absent.npz"), size).is_none());
    assert!(sparse::matrix(d.path(), size).is_none());
}
