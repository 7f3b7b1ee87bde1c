//! `agrivln depth run`: estimate depth for every frame of a dataset, resumably.
//!
//! Three stages overlap: a decode thread prepares frames (JPEG decode, resize, normalise or
//! npz read) ahead of inference through a bounded channel; the calling thread runs the
//! estimator; a writer thread encodes and writes npz (and PNG maps) atomically. Frames whose
//! npz already exists are skipped, so an interrupted run continues where it stopped.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressStyle};

use super::cache::{DepthMeta, DepthStore};
use super::colormap::Colormap;
use super::estimator::{DEPTH_HEIGHT, DEPTH_WIDTH, DepthFrame, Estimator, FrameRef};
use super::map::write_depth_map;
use super::preprocess::resize_depth;
use agrivln_core::episode::{Dataset, TimeKey};
use agrivln_core::fsio;

/// Options of a batch run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Output folder: `OUT/{place}_{id}/frame_{a}'{b}.npz` (+ `.png`), `OUT/meta.json`.
    pub out: PathBuf,
    /// Also write depth maps.
    pub maps: bool,
    /// Colormap of the maps.
    pub colormap: Colormap,
    /// Show progress on stderr (a bar on a terminal, plain lines otherwise).
    pub progress: bool,
    /// Set (by a signal) to stop after the frame in flight: what is written is kept, and
    /// running again goes on from there.
    pub stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

/// What a run did.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSummary {
    /// The meta.json written.
    pub meta: DepthMeta,
    /// Maps rendered for frames whose npz was cached but whose PNG was missing.
    pub(crate) maps_backfilled: usize,
    /// Frames left undone because [`RunOptions::stop`] was set.
    pub left: usize,
}

/// Every frame `frames/frame_{a}'{b}.jpg` of every episode, in dataset and time order.
pub(crate) fn list_frames(dataset: &Dataset) -> anyhow::Result<Vec<FrameRef>> {
    let mut frames = Vec::new();
    for ep in &dataset.episodes {
        let dir = ep.dir.join("frames");
        let mut keys: Vec<(TimeKey, PathBuf)> = std::fs::read_dir(&dir)
            .with_context(|| format!("{}: cannot list the frames folder", dir.display()))?
            .flatten()
            .filter_map(|e| {
                let name = e.file_name().to_str()?.to_string();
                let key: TimeKey = name
                    .strip_prefix("frame_")?
                    .strip_suffix(".jpg")?
                    .parse()
                    .ok()?;
                Some((key, e.path()))
            })
            .collect();
        keys.sort();
        frames.extend(keys.into_iter().map(|(key, image)| FrameRef {
            episode: ep.id,
            key,
            image,
        }));
    }
    Ok(frames)
}

/// Runs `estimator` over all frames of `dataset` not yet in `opts.out`.
pub fn run_depth(
    dataset: &Dataset,
    estimator: &mut dyn Estimator,
    opts: &RunOptions,
) -> anyhow::Result<RunSummary> {
    let store = DepthStore::flat(&opts.out);
    // Temporary files a killed run left where this one writes (docs/limits.md, "Temporary files").
    let swept = fsio::sweep_stale_temps_below(&opts.out);
    if !swept.is_empty() && opts.progress {
        agrivln_core::say!(
            "{}: removed {} left by interrupted agrivln processes",
            opts.out.display(),
            swept.describe()
        );
    }
    let info = estimator.info();
    // A folder holds one estimator's depth: resuming with another would mix them.
    store.check_same_source(&info, "--out")?;
    let frames = list_frames(dataset)?;
    let (cached, todo): (Vec<FrameRef>, Vec<FrameRef>) = frames
        .into_iter()
        .partition(|f| store.contains(f.episode, f.key));
    let mut backfilled = 0;
    if opts.maps {
        for f in &cached {
            let png = store.png_path(f.episode, f.key);
            if !png.is_file() {
                write_depth_map(&png, &store.read(f.episode, f.key)?, opts.colormap)?;
                backfilled += 1;
            }
        }
    }
    let progress = Progress::new(todo.len(), cached.len(), opts.progress);
    let preparer = estimator.preparer();
    let mut infer_time = Duration::ZERO;
    let mut done = 0usize;
    let stopping = || {
        opts.stop
            .as_ref()
            .is_some_and(|s| s.load(std::sync::atomic::Ordering::SeqCst))
    };
    std::thread::scope(|s| -> anyhow::Result<()> {
        // Bounded: decoding runs a few frames ahead, never the whole dataset into memory.
        let (prep_tx, prep_rx) = mpsc::sync_channel(4);
        let (write_tx, write_rx) = mpsc::sync_channel::<(FrameRef, DepthFrame)>(4);
        let todo = &todo;
        s.spawn(move || {
            for f in todo {
                let t0 = Instant::now();
                let r = preparer.prepare(f);
                let took = t0.elapsed();
                let failed = r.is_err();
                if prep_tx.send((f, r, took)).is_err() || failed {
                    break;
                }
            }
        });
        let writer = s.spawn({
            let store = store.clone();
            let (maps, cmap) = (opts.maps, opts.colormap);
            move || -> anyhow::Result<()> {
                for (f, d) in write_rx {
                    if maps {
                        write_depth_map(&store.png_path(f.episode, f.key), &d.data, cmap)?;
                    }
                    // The npz last: its presence marks the frame done for a resumed run.
                    store.write(f.episode, f.key, &d.data)?;
                }
                Ok(())
            }
        });
        let result = (|| -> anyhow::Result<()> {
            for (f, prepared, prep_time) in prep_rx {
                if stopping() {
                    break;
                }
                let prepared = prepared?;
                let t0 = Instant::now();
                let depth = estimator
                    .estimate(prepared)
                    .with_context(|| format!("{} {}", f.episode, f.key))?;
                // A frame's cost is its preparation (decoding and resizing, or rendering the
                // exact depth for ground-truth) plus the estimate itself.
                infer_time += prep_time + t0.elapsed();
                // `depth run` writes 360×640 whatever it read (an npz folder at its own size
                // is normalised here); prompts read a folder at its own size.
                let depth = if depth.data.dim() == (DEPTH_HEIGHT, DEPTH_WIDTH) {
                    depth
                } else {
                    DepthFrame {
                        data: resize_depth(depth.data.view(), DEPTH_HEIGHT, DEPTH_WIDTH),
                        float64: None,
                        units: depth.units,
                    }
                };
                if write_tx.send((f.clone(), depth)).is_err() {
                    break;
                }
                done += 1;
                progress.tick(done);
            }
            Ok(())
        })();
        drop(write_tx);
        let written = writer
            .join()
            .unwrap_or_else(|_| bail!("the writer thread panicked"));
        result.and(written)
    })?;
    progress.finish(done);
    let meta = DepthMeta::from_info(
        info,
        done,
        cached.len(),
        (done > 0).then(|| infer_time.as_secs_f64() * 1000.0 / done as f64),
    );
    store.write_meta(&meta)?;
    Ok(RunSummary {
        meta,
        maps_backfilled: backfilled,
        left: todo.len() - done,
    })
}

/// A progress bar with frames/s on a terminal; a plain line every ~5 % otherwise.
struct Progress {
    bar: Option<ProgressBar>,
    plain: bool,
    total: usize,
    start: Instant,
}

impl Progress {
    fn new(total: usize, cached: usize, enabled: bool) -> Progress {
        let tty = std::io::stderr().is_terminal();
        if enabled {
            agrivln_core::say!("depth: {total} frames to estimate, {cached} already cached");
        }
        let bar = (enabled && tty && total > 0).then(|| {
            let b = ProgressBar::new(total as u64);
            b.set_style(
                ProgressStyle::with_template("{bar:40} {pos}/{len} frames  {per_sec}  eta {eta}")
                    .expect("static template"),
            );
            b
        });
        Progress {
            bar,
            plain: enabled && !tty,
            total,
            start: Instant::now(),
        }
    }

    fn rate(&self, done: usize) -> f64 {
        done as f64 / self.start.elapsed().as_secs_f64().max(1e-9)
    }

    fn tick(&self, done: usize) {
        if let Some(b) = &self.bar {
            b.set_position(done as u64);
        } else if self.plain {
            let every = (self.total / 20).max(1);
            if done % every == 0 || done == self.total {
                agrivln_core::say!(
                    "depth: {done}/{} frames, {:.1} frames/s",
                    self.total,
                    self.rate(done)
                );
            }
        }
    }

    fn finish(&self, done: usize) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
        if self.bar.is_some() || self.plain {
            agrivln_core::say!(
                "depth: {done} frames estimated at {:.1} frames/s",
                self.rate(done)
            );
        }
    }
}
