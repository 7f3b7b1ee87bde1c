//! npz compatibility with numpy without Python: the fixtures were written by numpy
//! (tools/make_npz_fixtures.py), and the files we write use numpy's layout.

use std::io::Read;
use std::path::Path;

use agrivln_depth::npz::{encode_depth, read_depth, write_depth};
use ndarray::Array2;

fn expected() -> Array2<f32> {
    Array2::from_shape_fn((3, 8), |(y, x)| y as f32 + x as f32 / 8.0)
}

#[test]
fn reads_numpy_savez_and_savez_compressed() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/depth");
    for name in ["numpy_savez.npz", "numpy_savez_compressed.npz"] {
        assert_eq!(read_depth(&dir.join(name)).unwrap(), expected(), "{name}");
    }
}

#[test]
fn writes_numpys_layout() {
    let d = Array2::from_shape_fn((360, 640), |(y, x)| (y * 640 + x) as f32 / 7.0);
    let bytes = encode_depth(&d);
    // A zip with one member `depth.npy`: NPY v1 header, little-endian float32, C order.
    let mut zip = zip_entry(&bytes);
    assert_eq!(&zip[..6], b"\x93NUMPY");
    let header_len = u16::from_le_bytes([zip[8], zip[9]]) as usize;
    let header = String::from_utf8(zip[10..10 + header_len].to_vec()).unwrap();
    assert!(header.contains("'descr': '<f4'"), "{header}");
    assert!(header.contains("'fortran_order': False"), "{header}");
    assert!(header.contains("'shape': (360, 640)"), "{header}");
    assert_eq!(
        (10 + header_len) % 64,
        0,
        "numpy aligns the data to 64 bytes"
    );
    let data = zip.split_off(10 + header_len);
    assert_eq!(data.len(), 360 * 640 * 4);
    assert_eq!(
        f32::from_le_bytes(data[4..8].try_into().unwrap()),
        d[[0, 1]]
    );
    // …and it reads back.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("frame_0'0.npz");
    write_depth(&p, &d).unwrap();
    assert_eq!(read_depth(&p).unwrap(), d);
}

/// The single member of a zip archive, decompressed.
fn zip_entry(bytes: &[u8]) -> Vec<u8> {
    let mut z = zip::ZipArchive::new(std::io::Cursor::new(bytes)).unwrap();
    assert_eq!(z.len(), 1);
    let mut f = z.by_index(0).unwrap();
    assert_eq!(f.name(), "depth.npy");
    let mut out = Vec::new();
    f.read_to_end(&mut out).unwrap();
    out
}
