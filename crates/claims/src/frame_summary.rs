//! The finder's summaries of a synthetic episode's frames: for each frame, the matrix its
//! model was sent when the depth is the exact one, and the frame truth from the label map.
//! Building one reads a whole depth map and a whole label map and walks every pixel;
//! reading them back is one small file per episode and matrix size in the ground-truth
//! cache, so a second pass over a run (another `misalign`, the viewer, a figure) costs
//! about what reading the run costs.
//!
//! The file is binary (little endian): numbers parsed from text were most of a warm
//! pass's cost. Anything it does not hold exactly as written here (another version, a
//! shape that disagrees, a count past the bytes left) is no summary, and the frames are
//! built again.

use std::collections::BTreeMap;

use agrivln_core::episode::TimeKey;
use agrivln_depth::MatrixSize;
use agrivln_synth::GroundTruth;

use super::FrameTruth;
use super::truth::TrueObject;

/// Raised whenever what a summary holds is computed differently (the label classes, the
/// sampling, the truth's fields), so a summary of an older version is built again.
const VERSION: u32 = 2;
const MAGIC: &[u8; 8] = b"agvlncs\0";
/// More frames than any episode has (an hour of steps): a count past it is a damaged file.
const MAX_FRAMES: usize = 36_000;
const MAX_TEXT: usize = 4096;

/// One frame's summary.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Frame {
    /// The matrix from the exact depth, as the prompt printed it.
    pub matrix: Vec<Vec<f64>>,
    pub truth: FrameTruth,
}

/// The summaries of one episode at one matrix size.
#[derive(Debug)]
pub(crate) struct Summaries {
    size: MatrixSize,
    frames: BTreeMap<TimeKey, Frame>,
    /// Frames added since the file was read.
    added: bool,
}

fn name(size: MatrixSize) -> String {
    format!("claims-{}x{}.v{VERSION}.bin", size.cols, size.rows)
}

impl Summaries {
    /// The summaries kept for the episode of `gt` at `size`; none when the file is absent
    /// or not whole.
    pub fn load(gt: &GroundTruth, size: MatrixSize) -> Summaries {
        let frames = gt
            .derived(&name(size))
            .and_then(|b| decode(&b, size))
            .unwrap_or_default();
        Summaries {
            size,
            frames,
            added: false,
        }
    }

    pub fn get(&self, key: TimeKey) -> Option<&Frame> {
        self.frames.get(&key)
    }

    pub fn insert(&mut self, key: TimeKey, frame: Frame) {
        self.frames.insert(key, frame);
        self.added = true;
    }

    /// Writes the file again when frames were added (whole, replacing it).
    pub fn keep(&mut self, gt: &GroundTruth) {
        if self.added {
            gt.keep_derived(&name(self.size), &encode(&self.frames, self.size));
            self.added = false;
        }
    }
}

fn encode(frames: &BTreeMap<TimeKey, Frame>, size: MatrixSize) -> Vec<u8> {
    let mut out = Vec::with_capacity(32 + frames.len() * size.rows * size.cols * 12);
    out.extend_from_slice(MAGIC);
    for n in [
        VERSION,
        size.rows as u32,
        size.cols as u32,
        frames.len() as u32,
    ] {
        out.extend_from_slice(&n.to_le_bytes());
    }
    for (key, f) in frames {
        out.extend_from_slice(&key.tenths().to_le_bytes());
        for v in f.matrix.iter().flatten() {
            out.extend_from_slice(&v.to_le_bytes());
        }
        for o in f.truth.cells.iter().flatten() {
            out.extend_from_slice(&o.to_le_bytes());
        }
        out.extend_from_slice(&(f.truth.objects.len() as u32).to_le_bytes());
        for o in &f.truth.objects {
            for s in [&o.class, &o.name] {
                out.extend_from_slice(&(s.len() as u32).to_le_bytes());
                out.extend_from_slice(s.as_bytes());
            }
            out.push(u8::from(o.target));
            out.extend_from_slice(&o.nearest.unwrap_or(f64::NAN).to_le_bytes());
        }
    }
    out
}

/// Reads what [`encode`] wrote; `None` for anything else.
fn decode(bytes: &[u8], size: MatrixSize) -> Option<BTreeMap<TimeKey, Frame>> {
    let mut r = Reader(bytes);
    if r.take(MAGIC.len())? != MAGIC {
        return None;
    }
    let (version, rows, cols) = (r.u32()?, r.u32()? as usize, r.u32()? as usize);
    if version != VERSION || (rows, cols) != (size.rows, size.cols) {
        return None;
    }
    let n = r.u32()? as usize;
    if n > MAX_FRAMES {
        return None;
    }
    let mut frames = BTreeMap::new();
    for _ in 0..n {
        let key = TimeKey::from_tenths(r.u32()?);
        let matrix = (0..rows)
            .map(|_| (0..cols).map(|_| r.f64()).collect::<Option<Vec<f64>>>())
            .collect::<Option<Vec<_>>>()?;
        let cells = (0..rows)
            .map(|_| (0..cols).map(|_| r.u32()).collect::<Option<Vec<u32>>>())
            .collect::<Option<Vec<_>>>()?;
        let count = r.u32()? as usize;
        // Each object takes at least 17 bytes: a count past what is left is damage, and
        // is refused before anything is allocated for it.
        if count > r.0.len() / 17 {
            return None;
        }
        let mut objects = Vec::with_capacity(count);
        for _ in 0..count {
            let (class, name) = (r.text()?, r.text()?);
            let target = match r.take(1)?[0] {
                0 => false,
                1 => true,
                _ => return None,
            };
            let nearest = Some(r.f64()?).filter(|v| !v.is_nan());
            objects.push(TrueObject {
                class,
                name,
                target,
                nearest,
                marked_by: None,
            });
        }
        if cells.iter().flatten().any(|&o| o as usize >= objects.len()) {
            return None;
        }
        frames.insert(
            key,
            Frame {
                matrix,
                truth: FrameTruth { cells, objects },
            },
        );
    }
    r.0.is_empty().then_some(frames)
}

struct Reader<'a>(&'a [u8]);

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let (head, rest) = self.0.split_at_checked(n)?;
        self.0 = rest;
        Some(head)
    }

    fn u32(&mut self) -> Option<u32> {
        Some(u32::from_le_bytes(self.take(4)?.try_into().ok()?))
    }

    fn f64(&mut self) -> Option<f64> {
        Some(f64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }

    fn text(&mut self) -> Option<String> {
        let n = self.u32()? as usize;
        if n > MAX_TEXT {
            return None;
        }
        String::from_utf8(self.take(n)?.to_vec()).ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> (BTreeMap<TimeKey, Frame>, MatrixSize) {
        let size = MatrixSize { cols: 3, rows: 2 };
        let truth = FrameTruth {
            cells: vec![vec![0, 1, 1], vec![0, 0, 1]],
            objects: vec![
                TrueObject {
                    class: "ground".into(),
                    name: "ground".into(),
                    target: false,
                    nearest: Some(0.8),
                    marked_by: None,
                },
                TrueObject {
                    class: "person".into(),
                    name: "the farmer in the red shirt".into(),
                    target: true,
                    nearest: None,
                    marked_by: None,
                },
            ],
        };
        let frame = Frame {
            matrix: vec![vec![1.25, 80.0, 3.5], vec![0.44, 0.5, 2.0]],
            truth,
        };
        let mut frames = BTreeMap::new();
        frames.insert(TimeKey::from_tenths(4), frame.clone());
        frames.insert(TimeKey::from_tenths(0), frame);
        (frames, size)
    }

    #[test]
    fn summaries_read_back_as_written() {
        let (frames, size) = sample();
        assert_eq!(decode(&encode(&frames, size), size), Some(frames));
    }

    #[test]
    fn a_damaged_or_foreign_file_is_no_summary() {
        let (frames, size) = sample();
        let bytes = encode(&frames, size);
        // Cut anywhere, one byte more, another matrix size.
        for cut in [0, 8, 20, bytes.len() / 2, bytes.len() - 1] {
            assert_eq!(decode(&bytes[..cut], size), None, "cut at {cut}");
        }
        let mut longer = bytes.clone();
        longer.push(0);
        assert_eq!(decode(&longer, size), None);
        assert_eq!(decode(&bytes, MatrixSize { cols: 2, rows: 3 }), None);
        // A cell naming an object the frame does not list.
        let mut bad = frames.clone();
        bad.get_mut(&TimeKey::ZERO).unwrap().truth.cells[0][0] = 7;
        assert_eq!(decode(&encode(&bad, size), size), None);
        // A huge object count is refused, not allocated for.
        let mut huge = bytes.clone();
        let at = 8 + 16 + 4 + 6 * 8 + 6 * 4;
        huge[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
        assert_eq!(decode(&huge, size), None);
    }
}
