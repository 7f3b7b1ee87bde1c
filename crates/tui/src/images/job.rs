//! What the image workers are asked to do, and the key an encoded image is cached under.

use std::path::PathBuf;

use crate::data::DepthRef;
use agrivln_core::episode::{EpisodeId, TimeKey};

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
    pub(crate) of_w: u32,
    /// Height of the depth array.
    pub(crate) of_h: u32,
}

/// A cited cell's patch outlined in its verdict's colour (graphics protocols draw it into
/// the picture; halfblocks overdraw it with text instead).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Mark {
    /// The patch.
    pub outline: Outline,
    /// Its colour.
    pub rgb: [u8; 3],
}

/// One encoded image, identified by everything that changes its pixels.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct ImageKey {
    pub episode: EpisodeId,
    /// The step.
    pub key: TimeKey,
    /// Frame or depth map.
    pub source: Source,
    /// Size in terminal cells.
    pub cells: (u16, u16),
    /// The cursor outline, for protocols that cannot be overdrawn with text.
    pub outline: Option<Outline>,
    /// The cited cells' outlines (the misalignment overlay), for the same protocols; drawn
    /// in order, under the cursor.
    pub marks: Vec<Mark>,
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
    /// The generation the job was asked in.
    pub fn generation(&self) -> u64 {
        match self {
            Job::Depth { generation, .. } | Job::Image { generation, .. } => *generation,
        }
    }

    /// Whether the current frame waits for it.
    pub(crate) fn urgent(&self) -> bool {
        match self {
            Job::Depth { urgent, .. } | Job::Image { urgent, .. } => *urgent,
        }
    }
}
