//! What the claims of one episode are checked against, frame by frame: the matrix its model
//! was sent and the frame's object truth (the label map on synthetic episodes, else the
//! marks a person or a grounding model made). `agrivln misalign`, the viewer's claims
//! worker and the figures all ask this type, so a frame is judged the same way by each and
//! the finder's episode summary (`frame_summary`) serves all three.

use std::path::{Path, PathBuf};

use agrivln_core::episode::{Episode, TimeKey};
use agrivln_depth::{DepthMatrix, MatrixSize};
use agrivln_synth::GroundTruth;

use super::FrameTruth;
use super::frame_summary::{Frame, Summaries};
use super::marks::EpisodeMarks;
use super::source::MatrixSource;

/// One episode's frames as a run's claims are checked against them. Opening it reads the
/// marks; the scene, its cache and the episode summary are opened at the first frame asked
/// for, so an episode whose thoughts claim nothing costs nothing more.
pub struct EpisodeFrames<'a> {
    ep: &'a Episode,
    source: &'a MatrixSource,
    synthetic: bool,
    labels: Option<LabelMaps>,
    marked: Option<EpisodeMarks>,
    marks_file: Option<PathBuf>,
}

impl<'a> EpisodeFrames<'a> {
    /// The frames of `ep` for a run whose depth came from `source`. `marks` are folders of
    /// object marks, a person's first, then a grounding model's (an earlier folder's mark
    /// wins over one of the same object and frame in a later one); they are the truth only
    /// of episodes without label maps.
    pub fn open(
        ep: &'a Episode,
        source: &'a MatrixSource,
        marks: &[Option<&Path>],
    ) -> Result<EpisodeFrames<'a>, String> {
        let synthetic = ep.is_synthetic();
        let mut marked: Option<EpisodeMarks> = None;
        let mut marks_file = None;
        for folder in marks.iter().flatten().filter(|_| !synthetic) {
            if let Some(m) = EpisodeMarks::load(folder, ep.id).map_err(|e| e.to_string())? {
                marks_file.get_or_insert_with(|| EpisodeMarks::path(folder, ep.id));
                marked = Some(match marked {
                    Some(first) => first.with_grounded(&m),
                    None => m,
                });
            }
        }
        Ok(EpisodeFrames {
            ep,
            source,
            synthetic,
            labels: None,
            marked,
            marks_file,
        })
    }

    /// The episode has label maps (it is synthetic).
    pub fn labelled(&self) -> bool {
        self.synthetic
    }

    /// The matrix the model was sent at `key` and the frame's object truth, if it has one.
    /// A mark outside the matrix is an error naming the marks file.
    pub fn frame(&mut self, key: TimeKey) -> Result<(DepthMatrix, Option<FrameTruth>), String> {
        let (matrix, truth) = self.build(key)?;
        if let Some(m) = &self.marked
            && let Some((mark, cell)) = m
                .at(key)
                .find_map(|k| k.outside(matrix.rows(), matrix.cols()).map(|c| (k, c)))
        {
            return Err(format!(
                "{}: the mark of {} at {key} names cell ({},{}), outside the {}×{} matrix this run's model was sent; mark it again on this matrix",
                self.marks_file
                    .as_deref()
                    .unwrap_or(Path::new("marks"))
                    .display(),
                mark.object,
                cell[0],
                cell[1],
                matrix.cols(),
                matrix.rows()
            ));
        }
        Ok((matrix, truth))
    }

    fn build(&mut self, key: TimeKey) -> Result<(DepthMatrix, Option<FrameTruth>), String> {
        let (ep, source) = (self.ep, self.source);
        let printed = |gt: Option<&GroundTruth>| {
            source.printed(ep, key, gt).map_err(|e| {
                format!(
                    "{} {key}: {e:#} (the matrix its model was sent cannot be rebuilt)",
                    ep.id
                )
            })
        };
        if !self.synthetic {
            let (matrix, _) = printed(None)?;
            let truth = self.marked.as_ref().and_then(|m| {
                let (rows, cols) = (matrix.rows() as f64, matrix.cols() as f64);
                // The reference's grid samples the middle of each cell's patch.
                let points =
                    |r: usize, c: usize| ((c as f64 + 0.5) / cols, (r as f64 + 0.5) / rows);
                m.truth(key, &matrix.values, &points)
            });
            return Ok((matrix, truth));
        }
        if self.labels.is_none() {
            self.labels = Some(LabelMaps::open(&ep.dir, source.size)?);
        }
        let labels = self.labels.as_mut().expect("opened above");
        let at = |e: String| format!("{} {key}: {e}", ep.id);
        if source.is_synthetic() {
            // The exact depth is what a ground-truth run printed: the summary has both.
            let f = labels.frame(key).map_err(at)?;
            return Ok((
                DepthMatrix {
                    values: f.matrix.clone(),
                },
                Some(f.truth.clone()),
            ));
        }
        let (matrix, _) = printed(Some(&labels.gt))?;
        let truth = labels.frame(key).map_err(at)?.truth.clone();
        Ok((matrix, Some(truth)))
    }
}

/// A synthetic episode's label maps on one matrix grid, read through the finder's episode
/// summary: a frame summarised before costs no depth or label map.
pub struct LabelMaps {
    gt: GroundTruth,
    summaries: Summaries,
    size: MatrixSize,
}

impl LabelMaps {
    /// The label maps of the synthetic episode in `dir` on a `size` grid.
    pub fn open(dir: &Path, size: MatrixSize) -> Result<LabelMaps, String> {
        let gt = GroundTruth::open(dir).map_err(|e| e.to_string())?;
        let summaries = Summaries::load(&gt, size);
        Ok(LabelMaps {
            gt,
            summaries,
            size,
        })
    }

    /// The grid the truths are on.
    pub fn size(&self) -> MatrixSize {
        self.size
    }

    /// The object at each cell of frame `key`.
    pub fn truth(&mut self, key: TimeKey) -> Result<FrameTruth, String> {
        Ok(self.frame(key)?.truth.clone())
    }

    fn frame(&mut self, key: TimeKey) -> Result<&Frame, String> {
        if self.summaries.get(key).is_none() {
            let gt = &self.gt;
            let exact = gt.depth(key).map_err(|e| e.to_string())?;
            let labels = gt.labels(key).map_err(|e| e.to_string())?;
            let matrix = DepthMatrix::sample_size(&exact, self.size)
                .map_err(|e| e.to_string())?
                .values;
            let truth = super::labels::build(
                &labels,
                &exact,
                self.size.rows,
                self.size.cols,
                &gt.episode().text.target,
            );
            self.summaries.insert(key, Frame { matrix, truth });
        }
        Ok(self.summaries.get(key).expect("summarised above"))
    }

    /// Keeps the summaries of the frames built, for the next pass (also done when dropped).
    pub fn keep(&mut self) {
        self.summaries.keep(&self.gt);
    }
}

impl Drop for LabelMaps {
    fn drop(&mut self) {
        self.keep();
    }
}
