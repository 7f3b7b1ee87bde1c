//! Image work off the UI thread: decode frames, read and colour depth, resize, draw the
//! misalignment outline, encode for the terminal's protocol. Results come back as
//! [`AppEvent`]s; sources are kept in a byte-bounded LRU so stepping back and forth and
//! prefetching neighbours stay cheap while memory stays bounded.

use std::collections::HashMap;
use std::hash::Hash;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender, channel};
use std::thread;

use image::{DynamicImage, ImageFormat, Rgb, RgbImage, imageops};
use ratatui::layout::Size;
use ratatui_image::picker::{Picker, ProtocolType};
use ratatui_image::protocol::Protocol;
use ratatui_image::{FontSize, Resize};

use super::data::DepthRef;
use super::depth_adapter::{self, SamplePoints};
use super::event::AppEvent;
use crate::depth::SyntheticTruth;
use crate::episode::{EpisodeId, TimeKey};

/// Bytes of decoded sources each worker keeps (one for frames, one for depth maps): about
/// 17 frames, or 69 depth maps, at A2A's sizes.
pub const SOURCE_CACHE_BYTES: usize = 48 << 20;
/// Bytes of encoded images the UI keeps (see [`Rendered::bytes`] for the estimate).
pub const RENDERED_CACHE_BYTES: usize = 48 << 20;
/// Frames prefetched on each side of the current one.
pub const PREFETCH: usize = 3;

/// Which picture of a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Source {
    /// The RGB camera frame.
    Frame,
    /// The coloured depth map.
    DepthMap,
}

/// A rectangle in depth-array pixels (640×360 for A2A), drawn into graphics-protocol images.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Outline {
    /// Left edge.
    pub x0: u32,
    /// Top edge.
    pub y0: u32,
    /// Right edge (exclusive).
    pub x1: u32,
    /// Bottom edge (exclusive).
    pub y1: u32,
    /// Width of the depth array the rectangle refers to.
    pub of_w: u32,
    /// Height of the depth array.
    pub of_h: u32,
}

/// One encoded image, identified by everything that changes its pixels.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct ImageKey {
    /// The episode.
    pub episode: EpisodeId,
    /// The step.
    pub key: TimeKey,
    /// Frame or depth map.
    pub source: Source,
    /// Size in terminal cells.
    pub cells: (u16, u16),
    /// The cursor outline, for protocols that cannot be overdrawn with text.
    pub outline: Option<Outline>,
}

/// An encoded image ready to draw.
pub struct Rendered {
    /// The encoded picture.
    pub protocol: Protocol,
    /// Its size in cells.
    pub size: Size,
    /// Estimated bytes held (halfblocks: cells; sixel/iTerm2: about a byte per pixel; kitty
    /// base64 RGBA: about 6 bytes per pixel).
    pub bytes: usize,
}

impl std::fmt::Debug for Rendered {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Rendered({}x{})", self.size.width, self.size.height)
    }
}

/// What the viewer needs of one depth array.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthInfo {
    /// The depth matrix (rows × cols).
    pub matrix: Vec<Vec<f32>>,
    /// Where each value was sampled, `(x, y)` in the array.
    pub points: SamplePoints,
    /// The map's clip range.
    pub lo: f32,
    /// Upper clip.
    pub hi: f32,
    /// Array width.
    pub width: usize,
    /// Array height.
    pub height: usize,
    /// The patch side a cell stands for.
    pub step: usize,
}

/// The source of an image job.
#[derive(Debug, Clone)]
pub enum ImageFrom {
    /// A JPEG frame.
    Frame(PathBuf),
    /// A depth array, coloured.
    Depth(DepthRef),
}

/// A piece of work.
#[derive(Debug, Clone)]
pub enum Job {
    /// Read a depth array, sample its matrix and colour its map.
    Depth {
        /// The episode.
        episode: EpisodeId,
        /// The step.
        key: TimeKey,
        /// Where the depth is.
        depth: DepthRef,
        /// Matrix columns.
        cols: usize,
        /// Matrix rows.
        rows: usize,
        /// Newer generations make older prefetches obsolete.
        generation: u64,
        /// Wanted for the current frame (else a prefetch).
        urgent: bool,
    },
    /// Produce an encoded image.
    Image {
        /// What to produce.
        key: ImageKey,
        /// What to read: the JPEG of a frame, or the depth of a depth map.
        from: ImageFrom,
        /// Matrix shape, to sample depth read on the way.
        cols: usize,
        /// Matrix rows.
        rows: usize,
        /// Newer generations make older prefetches obsolete.
        generation: u64,
        /// Wanted for the current frame (else a prefetch).
        urgent: bool,
    },
}

impl Job {
    fn generation(&self) -> u64 {
        match self {
            Job::Depth { generation, .. } | Job::Image { generation, .. } => *generation,
        }
    }
    fn urgent(&self) -> bool {
        match self {
            Job::Depth { urgent, .. } | Job::Image { urgent, .. } => *urgent,
        }
    }
}

/// A least-recently-used map bounded by the bytes of its values.
#[derive(Debug)]
pub struct ByteLru<K, V> {
    map: HashMap<K, (V, usize, u64)>,
    bytes: usize,
    limit: usize,
    clock: u64,
}

impl<K: Hash + Eq + Clone, V: Clone> ByteLru<K, V> {
    /// An empty cache holding at most `limit` bytes.
    pub fn new(limit: usize) -> Self {
        ByteLru {
            map: HashMap::new(),
            bytes: 0,
            limit,
            clock: 0,
        }
    }

    /// The value for `k`, marking it recently used.
    pub fn get(&mut self, k: &K) -> Option<V> {
        self.clock += 1;
        let clock = self.clock;
        self.map.get_mut(k).map(|e| {
            e.2 = clock;
            e.0.clone()
        })
    }

    /// The value for `k` without touching its age.
    pub fn peek(&self, k: &K) -> Option<&V> {
        self.map.get(k).map(|e| &e.0)
    }

    /// Inserts, evicting the least recently used entries beyond the limit.
    pub fn put(&mut self, k: K, v: V, bytes: usize) {
        self.clock += 1;
        if let Some(old) = self.map.insert(k, (v, bytes, self.clock)) {
            self.bytes -= old.1;
        }
        self.bytes += bytes;
        while self.bytes > self.limit && self.map.len() > 1 {
            // Entries number in the hundreds at most: a scan is cheaper than a linked list.
            let oldest = self
                .map
                .iter()
                .min_by_key(|(_, e)| e.2)
                .map(|(k, _)| k.clone())
                .expect("non-empty");
            if let Some(e) = self.map.remove(&oldest) {
                self.bytes -= e.1;
            }
        }
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.bytes
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.map.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.map.is_empty()
    }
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
    pub fn new(picker: Picker, outline: [u8; 3]) -> Self {
        Worker::with_truth(picker, outline, Arc::default())
    }

    /// A worker sharing `truth` with others.
    pub fn with_truth(picker: Picker, outline: [u8; 3], truth: Arc<SyntheticTruth>) -> Self {
        Worker {
            picker,
            outline,
            sources: ByteLru::new(SOURCE_CACHE_BYTES),
            truth,
        }
    }

    /// Does one job and returns its event.
    pub fn run(&mut self, job: Job) -> AppEvent {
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
                AppEvent::DepthReady(episode, key, r)
            }
            Job::Image {
                key,
                from,
                cols,
                rows,
                ..
            } => {
                let r = self.image(&key, &from, cols, rows);
                AppEvent::ImageReady(key, r)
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
                let d = load_depth(depth, &self.truth, cols, rows);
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
        encode(&self.picker, &src, key.cells, key.outline, self.outline).map(Arc::new)
    }
}

/// The last three parts of a path (`farm_1/frames/frame_0'2.jpg`): enough to find the
/// file, short enough for a panel.
pub fn short_path(path: &Path) -> String {
    let parts: Vec<String> = path
        .components()
        .rev()
        .take(3)
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    parts.into_iter().rev().collect::<Vec<_>>().join("/")
}

fn load_frame(path: &Path) -> Result<RgbImage, String> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let bytes = crate::fsio::read_bytes(path, crate::fsio::FileKind::Jpeg).map_err(|e| {
        if path.exists() {
            format!("{name}: {}", e.what)
        } else {
            format!("frame not found: {}", short_path(path))
        }
    })?;
    image::load_from_memory_with_format(&bytes, ImageFormat::Jpeg)
        .map(|i| i.to_rgb8())
        .map_err(|e| format!("cannot decode {name}: {e}"))
}

fn load_depth(
    depth: &DepthRef,
    truth: &SyntheticTruth,
    cols: usize,
    rows: usize,
) -> Result<Decoded, String> {
    let mut float64 = None;
    let d = match depth {
        DepthRef::Npz(path) => match crate::depth::npz::read_depth_array(path) {
            Ok(crate::depth::npz::DepthArray::F64(a)) => {
                let narrowed = a.mapv(|v| v as f32);
                float64 = Some(a);
                narrowed
            }
            Ok(a) => a.into_f32(),
            Err(_) if !path.exists() => {
                return Err(format!("no depth for this step: {}", short_path(path)));
            }
            Err(e) => return Err(format!("{}: {}", short_path(path), e.what)),
        },
        DepthRef::Synthetic { dir, key } => truth
            .depth(dir, *key)
            .map_err(|e| format!("no ground-truth depth: {e}"))?,
    };
    let (mut matrix, points) = depth_adapter::sample_matrix(&d, cols, rows);
    // float64 depth: the values the model is shown are rounded from the float64 itself.
    if let Some(m) = float64.and_then(|a| crate::depth::DepthMatrix::sample(&a, cols, rows).ok()) {
        matrix = m
            .values
            .iter()
            .map(|r| r.iter().map(|&v| v as f32).collect())
            .collect();
    }
    let (map, lo, hi) = depth_adapter::colorize(&d);
    let (h, w) = d.dim();
    Ok(Decoded::Depth(
        Arc::new(DepthInfo {
            matrix,
            points,
            lo,
            hi,
            width: w,
            height: h,
            step: depth_adapter::sample_step(w, cols),
        }),
        Arc::new(map),
    ))
}

/// Resizes `src` to `cells` at the picker's font size, draws the outline, encodes.
pub fn encode(
    picker: &Picker,
    src: &RgbImage,
    cells: (u16, u16),
    outline: Option<Outline>,
    color: [u8; 3],
) -> Result<Rendered, String> {
    let font = picker.font_size();
    let (w, h) = (
        (cells.0 as u32 * font.width as u32).max(1),
        (cells.1 as u32 * font.height as u32).max(1),
    );
    // Through `DynamicImage`: its resize is instantiated inside the image crate, which is
    // optimised even in dev builds (a generic `imageops::resize` here would not be).
    // Shrinking (the usual case) uses the area-averaging thumbnail filter, several times
    // faster than a triangle filter at the same quality for downscaling.
    let dynamic = DynamicImage::ImageRgb8(src.clone());
    let mut img = if w <= src.width() && h <= src.height() {
        dynamic.thumbnail_exact(w, h)
    } else {
        dynamic.resize_exact(w, h, imageops::FilterType::Triangle)
    }
    .into_rgb8();
    if let Some(o) = outline {
        draw_outline(&mut img, o, font, color);
    }
    let size = Size::new(cells.0, cells.1);
    let protocol = picker
        .new_protocol(DynamicImage::ImageRgb8(img), size, Resize::Fit(None))
        .map_err(|e| format!("cannot encode image: {e}"))?;
    let px = (w * h) as usize;
    let bytes = match picker.protocol_type() {
        ProtocolType::Halfblocks => cells.0 as usize * cells.1 as usize * 24,
        ProtocolType::Sixel | ProtocolType::Iterm2 => px,
        ProtocolType::Kitty => px * 6,
    };
    Ok(Rendered {
        size: protocol.size(),
        protocol,
        bytes,
    })
}

/// Draws the cursor rectangle into a resized image, thick enough to survive the terminal's
/// scaling (a quarter of a cell, at least 2 pixels).
fn draw_outline(img: &mut RgbImage, o: Outline, font: FontSize, color: [u8; 3]) {
    let (w, h) = img.dimensions();
    let sx = |x: u32| (x as u64 * w as u64 / o.of_w.max(1) as u64) as u32;
    let sy = |y: u32| (y as u64 * h as u64 / o.of_h.max(1) as u64) as u32;
    let (x0, y0) = (sx(o.x0).min(w - 1), sy(o.y0).min(h - 1));
    let (x1, y1) = (sx(o.x1).clamp(x0 + 1, w), sy(o.y1).clamp(y0 + 1, h));
    let t = (font.width as u32 / 4).max(2);
    let c = Rgb(color);
    for y in y0..y1 {
        for x in x0..x1 {
            let edge = x < x0 + t || x + t >= x1 || y < y0 + t || y + t >= y1;
            if edge {
                img.put_pixel(x, y, c);
            }
        }
    }
}

/// Where jobs go: two background threads (frames on one, depth on the other, so both
/// cores work and each keeps its own cache), or (tests) done at once.
pub enum ImageClient {
    /// Worker threads for frames and for depth; results arrive on the app's event channel.
    Thread {
        /// Frame decoding and encoding.
        frames: Sender<Job>,
        /// Depth reading, sampling, colouring and encoding.
        depth: Sender<Job>,
    },
    /// Jobs run in the caller's thread when submitted; results go to the channel.
    Inline(Box<Worker>, Sender<AppEvent>),
}

impl ImageClient {
    /// Starts the worker threads sending results to `events`.
    pub fn spawn(picker: Picker, outline: [u8; 3], events: Sender<AppEvent>) -> ImageClient {
        let truth = Arc::new(SyntheticTruth::new());
        let start = |name: &str, picker: Picker, events: Sender<AppEvent>| {
            let (tx, rx) = channel::<Job>();
            let worker = Worker::with_truth(picker, outline, truth.clone());
            thread::Builder::new()
                .name(name.into())
                .spawn(move || worker_loop(worker, rx, events))
                .expect("spawn image worker");
            tx
        };
        ImageClient::Thread {
            frames: start("agrivln-frames", picker.clone(), events.clone()),
            depth: start("agrivln-depth", picker, events),
        }
    }

    /// A client that works synchronously (deterministic: for tests).
    pub fn inline(picker: Picker, outline: [u8; 3], events: Sender<AppEvent>) -> ImageClient {
        ImageClient::Inline(Box::new(Worker::new(picker, outline)), events)
    }

    /// Hands over a job.
    pub fn submit(&mut self, job: Job) {
        match self {
            ImageClient::Thread { frames, depth } => {
                let to = match &job {
                    Job::Image { key, .. } if key.source == Source::Frame => frames,
                    _ => depth,
                };
                let _ = to.send(job);
            }
            ImageClient::Inline(w, tx) => {
                let _ = tx.send(w.run(job));
            }
        }
    }
}

fn worker_loop(mut worker: Worker, rx: Receiver<Job>, events: Sender<AppEvent>) {
    let mut queue: Vec<Job> = Vec::new();
    loop {
        if queue.is_empty() {
            match rx.recv() {
                Ok(j) => queue.push(j),
                Err(_) => return,
            }
        }
        queue.extend(rx.try_iter());
        // Newest position first, and within it what is on screen before prefetches. Older
        // jobs are kept (their results are cached for stepping back) but wait.
        let pick = queue
            .iter()
            .enumerate()
            .max_by_key(|(i, j)| (j.generation(), j.urgent(), std::cmp::Reverse(*i)))
            .map_or(0, |(i, _)| i);
        let job = queue.remove(pick);
        if events.send(worker.run(job)).is_err() {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lru_evicts_the_oldest_beyond_the_byte_limit() {
        let mut c = ByteLru::new(10);
        c.put(1, "a", 4);
        c.put(2, "b", 4);
        assert_eq!(c.get(&1), Some("a"));
        c.put(3, "c", 4);
        assert_eq!(c.peek(&2), None, "2 was the least recently used");
        assert_eq!(c.peek(&1), Some(&"a"));
        assert_eq!(c.bytes(), 8);
        assert_eq!(c.len(), 2);
    }

    #[test]
    fn reports_missing_and_corrupt_frames() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("frame_0'0.jpg");
        assert!(
            load_frame(&missing)
                .unwrap_err()
                .starts_with("frame not found")
        );
        let bad = dir.path().join("frame_0'2.jpg");
        std::fs::write(&bad, b"\xff\xd8garbage").unwrap();
        assert!(
            load_frame(&bad)
                .unwrap_err()
                .starts_with("cannot decode frame_0'2.jpg")
        );
    }
}
