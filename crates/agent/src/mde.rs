//! The MDE module behind the runner's [`DepthInputs`]: depth from an estimator's preparer
//! (synthetic ground truth, or npz caches), sampled and rendered by `depth::matrix` and
//! `depth::map` exactly as the reference does.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use super::inputs::{DepthInputs, DepthUnits};
use agrivln_core::episode::{Episode, EpisodeId, TimeKey};
use agrivln_depth::{
    Colormap, DepthFrame, DepthMatrix, FrameRef, MatrixError, Prepare, Prepared, Units, encode_png,
    render_depth_map,
};

/// Frames kept in memory: the loop asks for the matrix and the map of the same frame, and
/// prepares one step ahead.
const KEEP: usize = 16;

/// Recently read frames by episode and time.
type Recent = HashMap<(EpisodeId, TimeKey), Arc<DepthFrame>>;

/// Depth inputs read through an estimator's thread-safe half.
pub struct EstimatorInputs {
    prepare: Arc<dyn Prepare>,
    units: Units,
    recent: Mutex<Recent>,
}

impl EstimatorInputs {
    /// Inputs from a preparer that yields finished depth (ground truth, caches).
    pub fn new(prepare: Arc<dyn Prepare>, units: Units) -> Self {
        EstimatorInputs {
            prepare,
            units,
            recent: Mutex::new(HashMap::new()),
        }
    }

    fn depth(&self, ep: &Episode, key: TimeKey) -> anyhow::Result<Arc<DepthFrame>> {
        if let Some(d) = self
            .recent
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .get(&(ep.id, key))
        {
            return Ok(d.clone());
        }
        let frame = FrameRef {
            episode: ep.id,
            key,
            image: ep.frame_path(key),
        };
        let d = match self.prepare.prepare(&frame)? {
            Prepared::Depth(d) => Arc::new(d),
            Prepared::Tensor(_) => anyhow::bail!(
                "this estimator needs a model run: estimate the depth first with `agrivln depth run DATASET --estimator NAME --model PATH --out DIR`, then pass --estimator cache --depth-dir DIR"
            ),
        };
        let mut recent = self.recent.lock().unwrap_or_else(|p| p.into_inner());
        if recent.len() >= KEEP {
            recent.clear();
        }
        recent.insert((ep.id, key), d.clone());
        Ok(d)
    }
}

/// The matrix of a frame, from its float64 values when the file held float64.
fn sample(d: &DepthFrame, cols: usize, rows: usize) -> Result<DepthMatrix, MatrixError> {
    match &d.float64 {
        Some(exact) => DepthMatrix::sample(&**exact, cols, rows),
        None => DepthMatrix::sample(&d.data, cols, rows),
    }
}

impl DepthInputs for EstimatorInputs {
    fn matrix(
        &self,
        ep: &Episode,
        key: TimeKey,
        cols: usize,
        rows: usize,
    ) -> anyhow::Result<Vec<Vec<f32>>> {
        let m = sample(&*self.depth(ep, key)?, cols, rows)?;
        Ok(m.values
            .iter()
            .map(|r| r.iter().map(|&v| v as f32).collect())
            .collect())
    }

    fn matrix_text(
        &self,
        ep: &Episode,
        key: TimeKey,
        cols: usize,
        rows: usize,
    ) -> anyhow::Result<String> {
        Ok(sample(&*self.depth(ep, key)?, cols, rows)?.to_prompt_text())
    }

    fn map_png(&self, ep: &Episode, key: TimeKey) -> anyhow::Result<Vec<u8>> {
        Ok(encode_png(&render_depth_map(
            &self.depth(ep, key)?.data,
            Colormap::TURBO_R,
        )))
    }

    fn units(&self) -> DepthUnits {
        match self.units {
            Units::Metres => DepthUnits::Metres,
            Units::Relative => DepthUnits::Relative,
        }
    }
}
