//! The printed matrix of an npz depth frame read from only the rows the matrix samples.
//!
//! A run's depth is 360×640 float arrays stored uncompressed (what `agrivln depth run` and
//! `numpy.savez` write); the matrix needs 9 of those rows (16×9), so reading the rest (0.9
//! MB a frame, 80 GB for the whole benchmark) is what made the finder slow. The header is
//! checked with the same rules as the full reader (`depth::npy`); any file this path does
//! not take as it is — compressed, Fortran order, another size (the runner resizes those)
//! — is read by the full reader instead, so values and messages are the runner's.

use std::fs::File;
use std::os::unix::fs::FileExt;
use std::path::Path;

use agrivln_core::fsio::{self, FileKind};
use agrivln_core::pyfloat;
use agrivln_depth::matrix::sample_positions;
use agrivln_depth::npy::{self, Float};
use agrivln_depth::{DepthMatrix, MatrixSize};

/// The frame size the prompt's matrix is sampled from without resizing.
const FRAME: (usize, usize) = (360, 640);

/// The matrix of the npz file at `path`, or `None` when the full reader must read it.
pub fn matrix(path: &Path, size: MatrixSize) -> Option<DepthMatrix> {
    let meta = std::fs::symlink_metadata(path)
        .and_then(|m| {
            if m.is_symlink() {
                std::fs::metadata(path)
            } else {
                Ok(m)
            }
        })
        .ok()?;
    fsio::check_regular(path, &meta).ok()?;
    fsio::check_size(path, meta.len(), FileKind::Npz).ok()?;
    let file = File::open(path).ok()?;
    let mut zip = zip::ZipArchive::new(&file).ok()?;
    let index = ["depth.npy", "depth"]
        .iter()
        .find_map(|n| zip.index_for_name(n))?;
    let (start, entry_len) = {
        let e = zip.by_index_raw(index).ok()?;
        if e.compression() != zip::CompressionMethod::Stored || e.compressed_size() != e.size() {
            return None;
        }
        (e.data_start(), e.size())
    };
    let mut pre = [0u8; npy::PREAMBLE];
    file.read_exact_at(&mut pre, start).ok()?;
    let offset = npy::header_len(&pre).ok()?;
    let mut head = vec![0u8; offset.min(10_016)];
    file.read_exact_at(&mut head, start).ok()?;
    let h = npy::parse_header(&head).ok()?;
    let data_len = entry_len.checked_sub(offset as u64)?;
    let (height, width, float) = npy::check(&h, data_len, FileKind::Npz.limit()).ok()?;
    if (height, width) != FRAME || h.fortran_order {
        return None;
    }
    let item = match float {
        Float::F16 => 2,
        Float::F32 => 4,
        Float::F64 => 8,
    };
    let xs = sample_positions(width, size.cols, width);
    let ys = sample_positions(width, size.cols, height);
    if xs.len() != size.cols || ys.len() != size.rows {
        return None;
    }
    let (x0, x1) = (*xs.first()?, *xs.last()?);
    let mut row = vec![0u8; (x1 - x0 + 1) * item];
    let data = start + offset as u64;
    let mut values = Vec::with_capacity(ys.len());
    for &y in &ys {
        file.read_exact_at(&mut row, data + ((y * width + x0) * item) as u64)
            .ok()?;
        let be = h.big_endian;
        values.push(
            xs.iter()
                .map(|&x| {
                    let b = &row[(x - x0) * item..(x - x0 + 1) * item];
                    // As the full reader widens: float16 to float32, float32 to float64
                    // for the rounding; float64 is rounded as stored.
                    let v: f64 = match float {
                        Float::F16 => {
                            let u = [b[0], b[1]];
                            let u = if be {
                                u16::from_be_bytes(u)
                            } else {
                                u16::from_le_bytes(u)
                            };
                            f64::from(npy::f16_to_f32(u))
                        }
                        Float::F32 => {
                            let u = [b[0], b[1], b[2], b[3]];
                            f64::from(if be {
                                f32::from_be_bytes(u)
                            } else {
                                f32::from_le_bytes(u)
                            })
                        }
                        Float::F64 => {
                            let u: [u8; 8] = b.try_into().expect("8 bytes");
                            if be {
                                f64::from_be_bytes(u)
                            } else {
                                f64::from_le_bytes(u)
                            }
                        }
                    };
                    pyfloat::round(v, 2)
                })
                .collect(),
        );
    }
    Some(DepthMatrix { values })
}
