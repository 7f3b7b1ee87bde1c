//! Depth arrays in numpy's npz format: one float32 H×W array under key `depth`, as the
//! reference depth caches store them.

use std::io::Cursor;
use std::path::Path;

use ndarray::Array2;
use ndarray_npy::{NpzReader, NpzWriter};

use crate::fsio::{self, FileError};

/// The array name the reference uses.
pub const KEY: &str = "depth";

/// Reads the `depth` array of an npz file.
pub fn read_depth(path: &Path) -> Result<Array2<f32>, FileError> {
    let bytes = fsio::read_bytes(path, fsio::FileKind::Npz)?;
    let mut npz = NpzReader::new(Cursor::new(bytes))
        .map_err(|e| FileError::new(path, format!("not an npz file ({e})")))?;
    npz.by_name(KEY).map_err(|e| {
        FileError::new(
            path,
            format!("no readable float32 2-D array named \"{KEY}\" ({e}): expected numpy.savez(f, depth=array)"),
        )
    })
}

/// Encodes a depth array as an uncompressed npz (what `numpy.savez` writes). Compression
/// (`savez_compressed`) costs ~15 ms per 360×640 frame for a small saving on noisy depth;
/// uncompressed is ~0.2 ms. numpy and [`read_depth`] read both.
pub fn encode_depth(depth: &Array2<f32>) -> Vec<u8> {
    let mut buf = Cursor::new(Vec::with_capacity(depth.len() * 4 + 512));
    {
        let mut w = NpzWriter::new(&mut buf);
        // Writing to memory cannot fail for a plain f32 array.
        w.add_array(KEY, depth).expect("npz encode in memory");
        w.finish().expect("npz finish in memory");
    }
    buf.into_inner()
}

/// Writes a depth array atomically as npz.
pub fn write_depth(path: &Path, depth: &Array2<f32>) -> Result<(), FileError> {
    fsio::write_atomic(path, &encode_depth(depth))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("frame_0'0.npz");
        let a = Array2::from_shape_fn((360, 640), |(y, x)| (y * 640 + x) as f32 * 0.01);
        write_depth(&p, &a).unwrap();
        assert_eq!(read_depth(&p).unwrap(), a);
    }

    #[test]
    fn explains_bad_files() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.npz");
        std::fs::write(&p, b"nope").unwrap();
        assert!(
            read_depth(&p)
                .unwrap_err()
                .what
                .starts_with("not an npz file")
        );
    }
}
