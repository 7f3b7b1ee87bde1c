//! The worker: does [`Job`]s with its own cache of decoded sources and answers with a
//! [`WorkResult`] (its own type: the app turns it into an event).

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::Receiver;

use image::RgbImage;
use ratatui_image::picker::Picker;

use super::SOURCE_CACHE_BYTES;
use super::decode::{DepthInfo, load_depth, load_frame};
use super::encode::{Rendered, encode_marked};
use super::job::{ImageFrom, ImageKey, Job};
use super::lru::ByteLru;
use crate::data::DepthRef;
use agrivln_core::episode::{EpisodeId, TimeKey};
use agrivln_synth::SyntheticTruth;

/// What a job produced (or the sentence its panel shows instead).
#[derive(Debug)]
pub enum WorkResult {
    /// An image decoded, resized and encoded.
    Image(ImageKey, Result<Arc<Rendered>, String>),
    /// A depth array read and sampled.
    Depth(EpisodeId, TimeKey, Result<Arc<DepthInfo>, String>),
}

#[derive(Clone)]
enum Decoded {
    Frame(Arc<RgbImage>),
    Depth(Arc<DepthInfo>, Arc<RgbImage>),
}

/// The worker's state: the protocol picker, the source cache, and the synthetic episodes'
/// ground truth (shared between workers: each scene is rebuilt once).
pub struct Worker {
    picker: Picker,
    outline: [u8; 3],
    sources: ByteLru<(PathBuf, bool), Result<Decoded, String>>,
    truth: Arc<SyntheticTruth>,
}

impl Worker {
    /// A worker encoding for `picker`'s protocol, drawing outlines in `outline` (the
    /// theme's cursor colour).
    #[cfg(any(test, feature = "test-support"))]
    pub fn new(picker: Picker, outline: [u8; 3]) -> Self {
        Worker::with_truth(picker, outline, Arc::default())
    }

    /// A worker sharing `truth` with others.
    pub(crate) fn with_truth(picker: Picker, outline: [u8; 3], truth: Arc<SyntheticTruth>) -> Self {
        Worker {
            picker,
            outline,
            sources: ByteLru::new(SOURCE_CACHE_BYTES),
            truth,
        }
    }

    /// Does one job.
    pub fn run(&mut self, job: Job) -> WorkResult {
        match job {
            Job::Depth {
                episode,
                key,
                depth,
                cols,
                rows,
                ..
            } => {
                let r = self.depth(&depth, cols, rows).map(|(info, _)| info);
                WorkResult::Depth(episode, key, r)
            }
            Job::Image {
                key,
                from,
                cols,
                rows,
                ..
            } => {
                let r = self.image(&key, &from, cols, rows);
                WorkResult::Image(key, r)
            }
        }
    }

    fn depth(
        &mut self,
        depth: &DepthRef,
        cols: usize,
        rows: usize,
    ) -> Result<(Arc<DepthInfo>, Arc<RgbImage>), String> {
        let k = (depth.cache_path(), true);
        let d = match self.sources.get(&k) {
            Some(d) => d,
            None => {
                let d =
                    load_depth(depth, &self.truth, cols, rows).map(|(i, m)| Decoded::Depth(i, m));
                let bytes = match &d {
                    // The map is kept; the array itself is dropped once sampled.
                    Ok(Decoded::Depth(_, m)) => m.as_raw().len() + 4096,
                    _ => 256,
                };
                self.sources.put(k, d.clone(), bytes);
                d
            }
        };
        match d {
            Ok(Decoded::Depth(i, m)) => Ok((i, m)),
            Ok(Decoded::Frame(_)) => Err("internal: frame cached as depth".into()),
            Err(e) => Err(e),
        }
    }

    fn frame(&mut self, path: &Path) -> Result<Arc<RgbImage>, String> {
        let k = (path.to_path_buf(), false);
        let d = match self.sources.get(&k) {
            Some(d) => d,
            None => {
                let d = load_frame(path).map(|f| Decoded::Frame(Arc::new(f)));
                let bytes = match &d {
                    Ok(Decoded::Frame(f)) => f.as_raw().len(),
                    _ => 256,
                };
                self.sources.put(k, d.clone(), bytes);
                d
            }
        };
        match d {
            Ok(Decoded::Frame(f)) => Ok(f),
            Ok(Decoded::Depth(..)) => Err("internal: depth cached as frame".into()),
            Err(e) => Err(e),
        }
    }

    fn image(
        &mut self,
        key: &ImageKey,
        from: &ImageFrom,
        cols: usize,
        rows: usize,
    ) -> Result<Arc<Rendered>, String> {
        let src = match from {
            ImageFrom::Frame(path) => self.frame(path)?,
            ImageFrom::Depth(d) => self.depth(d, cols, rows)?.1,
        };
        encode_marked(
            &self.picker,
            &src,
            key.cells,
            &key.marks,
            key.outline,
            self.outline,
        )
        .map(Arc::new)
    }
}

/// A worker thread's loop: newest generation first, and within it what is on screen before
/// prefetches; ends when the job channel closes or `sink` refuses a result.
pub(crate) fn worker_loop(mut worker: Worker, rx: Receiver<Job>, sink: super::Sink) {
    let mut queue: Vec<Job> = Vec::new();
    loop {
        if queue.is_empty() {
            match rx.recv() {
                Ok(j) => queue.push(j),
                Err(_) => return,
            }
        }
        queue.extend(rx.try_iter());
        // Older jobs are kept (their results are cached for stepping back) but wait.
        let pick = queue
            .iter()
            .enumerate()
            .max_by_key(|(i, j)| (j.generation(), j.urgent(), std::cmp::Reverse(*i)))
            .map_or(0, |(i, _)| i);
        let job = queue.remove(pick);
        if !sink(worker.run(job)) {
            return;
        }
    }
}
