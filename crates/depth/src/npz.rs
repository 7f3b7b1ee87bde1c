//! Depth arrays in numpy's npz format: one H×W float array under key `depth`, as the
//! reference depth caches store them (float32; float16 and float64 are read too).
//!
//! Reading goes through our own `.npy` parser (crates/depth/src/npy.rs) rather than ndarray-npy's
//! reader, which allocates whatever the header claims: the claimed shape is checked against
//! the zip entry's size first.

use std::io::{Cursor, Read};
use std::path::Path;

use ndarray::Array2;
use ndarray_npy::NpzWriter;

use super::npy;
pub use super::npy::DepthArray;
use agrivln_core::fsio::{self, FileError};

/// The array name the reference uses.
pub const KEY: &str = "depth";

/// What the fix for a file without a readable `depth` array is.
const WRITE_IT: &str = "write it with numpy.savez(f, depth=array)";

/// Reads the `depth` array of an npz file as float32 (maps, scores, the viewer).
pub fn read_depth(path: &Path) -> Result<Array2<f32>, FileError> {
    read_depth_array(path).map(DepthArray::into_f32)
}

/// Reads the `depth` array of an npz file in the type it is stored in.
pub fn read_depth_array(path: &Path) -> Result<DepthArray, FileError> {
    let bytes = fsio::read_bytes(path, fsio::FileKind::Npz)?;
    decode_depth(&bytes).map_err(|what| FileError::new(path, what))
}

/// Decodes the `depth` array of npz bytes; the error is a sentence without the path.
pub(crate) fn decode_depth(bytes: &[u8]) -> Result<DepthArray, String> {
    let mut zip = zip::ZipArchive::new(Cursor::new(bytes))
        .map_err(|e| format!("is not an npz file (not a zip archive: {e}): {WRITE_IT}"))?;
    let name = [format!("{KEY}.npy"), KEY.to_string()]
        .into_iter()
        .find(|n| zip.index_for_name(n).is_some());
    let Some(name) = name else {
        let mut found: Vec<String> = zip
            .file_names()
            .take(20)
            .map(|n| n.strip_suffix(".npy").unwrap_or(n).to_string())
            .collect();
        found.sort();
        let found = if found.is_empty() {
            "it holds no arrays".to_string()
        } else {
            format!("it holds {}", found.join(", "))
        };
        return Err(format!(
            "has no array named \"{KEY}\" ({found}): {WRITE_IT}"
        ));
    };
    let mut entry = zip.by_name(&name).map_err(|e| {
        format!("entry {name} cannot be opened ({e}): {WRITE_IT} or numpy.savez_compressed")
    })?;
    let in_entry = |what: String| format!("entry {name} {what}");
    let size = entry.size();
    let packed = entry.compressed_size();
    let mut head = Vec::with_capacity(npy::PREAMBLE);
    read_some(&mut entry, &mut head, npy::PREAMBLE as u64).map_err(&in_entry)?;
    let offset = npy::header_len(&head).map_err(&in_entry)?;
    let more = offset.saturating_sub(head.len()) as u64;
    read_some(&mut entry, &mut head, more).map_err(&in_entry)?;
    let header = npy::parse_header(&head).map_err(&in_entry)?;
    let data_len = size.saturating_sub(offset as u64);
    let (height, width, float) =
        npy::check(&header, data_len, fsio::FileKind::Npz.limit()).map_err(&in_entry)?;
    // `size` is checked against the header, not against the bytes: both can lie together
    // about a deflated entry, so memory is reserved only up to the bytes the file really
    // has and grows with what actually inflates.
    let mut data = head.split_off(offset.min(head.len()));
    data.reserve(data_len.min(packed).min(bytes.len() as u64) as usize);
    let rest = (data_len + 1).saturating_sub(data.len() as u64);
    read_some(&mut entry, &mut data, rest).map_err(&in_entry)?;
    if data.len() as u64 != data_len {
        return Err(in_entry(format!(
            "holds {} bytes of array data where its header and size promise {data_len}: the file is damaged; write it again",
            data.len()
        )));
    }
    Ok(npy::decode(&header, height, width, float, &data))
}

/// Appends up to `n` bytes of `r` to `buf`.
fn read_some(r: &mut impl Read, buf: &mut Vec<u8>, n: u64) -> Result<(), String> {
    r.take(n)
        .read_to_end(buf)
        .map(drop)
        .map_err(|e| format!("cannot be read ({e}): the file is damaged; write it again"))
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
                .starts_with("is not an npz file")
        );
    }
}
