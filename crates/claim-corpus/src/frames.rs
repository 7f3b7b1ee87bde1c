//! The frames the corpus is written about: synthetic episodes with distractors (what
//! `agrivln synth --distractors` writes), a few steps before the stop where the side
//! objects and the target are in view, each with the matrix its prompt printed and the
//! object each cell shows.

use rayon::prelude::*;

use agrivln_claims::FrameTruth;
use agrivln_claims::labels::build;
use agrivln_claims::source::MatrixSource;
use agrivln_core::episode::{Place, TimeKey};
use agrivln_depth::{DepthFrame, MatrixSize, Units};
use agrivln_synth::rng::Rng;
use agrivln_synth::{SynthEpisode, SynthSpec};

/// Episodes per scene.
pub const EPISODES_PER_SCENE: u32 = 2;
/// Frames per episode.
pub const KEYS_PER_EPISODE: usize = 3;
/// How far back from the stop the frames are drawn (steps of 0.2 s): close enough that the
/// distractors, placed beside the stop pose, are in view.
const KEYS_BEFORE_STOP: usize = 6;

/// One rendered frame with what the prompt printed and what the label map says.
#[derive(Debug, Clone)]
pub struct Frame {
    /// `farm_1@9'4`: scene, episode index and time key.
    pub id: String,
    pub place: Place,
    pub key: TimeKey,
    /// The instruction's words for the target (`the farmer in the red shirt`).
    pub target: String,
    /// `values[row][col]`, exactly the 2-decimal values the prompt printed.
    pub matrix: Vec<Vec<f64>>,
    pub truth: FrameTruth,
    /// Per object of `truth.objects` (same order), the cells it covers.
    pub cells: Vec<Vec<(usize, usize)>>,
}

impl Frame {
    pub fn rows(&self) -> usize {
        self.matrix.len()
    }

    pub fn cols(&self) -> usize {
        self.matrix.first().map_or(0, Vec::len)
    }

    /// The value the prompt printed at a cell.
    pub fn value(&self, (r, c): (usize, usize)) -> f64 {
        self.matrix[r][c]
    }

    /// The cells holding the matrix's smallest value.
    pub fn global_min(&self) -> Vec<(usize, usize)> {
        let min = self
            .all_cells()
            .map(|p| self.value(p))
            .fold(f64::INFINITY, f64::min);
        self.all_cells().filter(|&p| self.value(p) == min).collect()
    }

    /// Every cell, row by row.
    pub fn all_cells(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        let cols = self.cols();
        (0..self.rows()).flat_map(move |r| (0..cols).map(move |c| (r, c)))
    }
}

/// Renders the corpus's frames for `seed`: every scene, [`EPISODES_PER_SCENE`] episodes
/// each, [`KEYS_PER_EPISODE`] keys drawn from the last steps before the stop. Frames that
/// show no target cell are left out (a turn can leave it out of view).
pub fn render(seed: u64) -> Result<Vec<Frame>, String> {
    let mut jobs: Vec<(Place, u32, TimeKey, SynthEpisode)> = Vec::new();
    for place in Place::ALL {
        for i in 1..=EPISODES_PER_SCENE {
            let spec = SynthSpec {
                distractors: true,
                ..SynthSpec::derive(seed, place, i)
            };
            let ep = SynthEpisode::generate(spec)?;
            for k in keys_near_stop(&ep, seed) {
                jobs.push((place, i, k, ep.clone()));
            }
        }
    }
    jobs.into_par_iter()
        .map(|(place, i, key, ep)| frame(place, i, key, &ep))
        .filter(|f| !matches!(f, Ok(f) if !f.truth.objects.iter().any(|o| o.target)))
        .collect()
}

/// The keys drawn for an episode: distinct, at or before the label stop, in time order.
fn keys_near_stop(ep: &SynthEpisode, seed: u64) -> Vec<TimeKey> {
    let stop = ep.trajectory.stop_time();
    let mut near: Vec<TimeKey> = ep
        .keys()
        .into_iter()
        .filter(|k| k.seconds() <= stop + 1e-9)
        .collect();
    near = near.split_off(near.len().saturating_sub(KEYS_BEFORE_STOP));
    let mut rng = Rng::new(seed ^ ep.spec.seed);
    let mut out = Vec::new();
    while out.len() < KEYS_PER_EPISODE && !near.is_empty() {
        let i = rng.int(0, near.len() as u32 - 1) as usize;
        out.push(near.remove(i));
    }
    out.sort();
    out
}

fn frame(place: Place, index: u32, key: TimeKey, ep: &SynthEpisode) -> Result<Frame, String> {
    let id = format!("{place}_{index}@{key}");
    frame_of(id, place, key, ep, ep.depth(key), ep.labels(key))
}

/// The frame `id` of episode `ep` at `key` from its exact depth and label map, as the
/// finder sees it: the matrix the prompt printed and the object each cell shows. The
/// ranking corpus (src/rank.rs) builds its frames here too.
pub(crate) fn frame_of(
    id: String,
    place: Place,
    key: TimeKey,
    ep: &SynthEpisode,
    depth: ndarray::Array2<f32>,
    labels: ndarray::Array2<u8>,
) -> Result<Frame, String> {
    // The finder's own path from a depth frame to the printed matrix.
    let printed = MatrixSource::synthetic(MatrixSize::DEFAULT)
        .matrix(&DepthFrame {
            data: depth.clone(),
            float64: None,
            units: Units::Metres,
        })
        .map_err(|e| format!("{id}: {e}"))?;
    let truth = build(
        &labels,
        &depth,
        printed.rows(),
        printed.cols(),
        &ep.text.target,
    );
    let mut cells = vec![Vec::new(); truth.objects.len()];
    for (r, row) in truth.cells.iter().enumerate() {
        for (c, &o) in row.iter().enumerate() {
            cells[o as usize].push((r, c));
        }
    }
    Ok(Frame {
        id,
        place,
        key,
        target: ep.text.target.clone(),
        matrix: printed.values,
        truth,
        cells,
    })
}
