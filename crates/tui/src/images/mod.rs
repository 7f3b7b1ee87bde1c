//! Image work off the UI thread, one idea per file: what a job is ([`job`]), the
//! byte-bounded cache ([`lru`]), reading frames and depth ([`decode`]), resizing and
//! encoding for the terminal ([`encode`]) within the size the terminal shows
//! ([`graphics_limit`]), the worker that does jobs and answers with its own
//! [`WorkResult`] ([`worker`]), and the client the app hands jobs to ([`client`]). Nothing
//! here knows the app's event type: the client is given a sink for results.

pub mod client;
pub mod decode;
pub mod encode;
pub mod graphics_limit;
pub mod job;
pub(crate) mod lru;
pub mod worker;

pub use client::{ImageClient, Sink};
pub use decode::{DepthInfo, short_path};
pub use encode::{Rendered, encode, encode_marked};
pub use job::{ImageFrom, ImageKey, Job, Mark, Outline, Source};
pub use lru::ByteLru;
pub use worker::{WorkResult, Worker};

/// Bytes of decoded sources each worker keeps (one for frames, one for depth maps): about
/// 17 frames, or 69 depth maps, at A2A's sizes.
pub const SOURCE_CACHE_BYTES: usize = 48 << 20;
/// Bytes of encoded images the UI keeps (see [`Rendered::bytes`] for the estimate).
pub const RENDERED_CACHE_BYTES: usize = 48 << 20;
/// Frames prefetched on each side of the current one.
pub(crate) const PREFETCH: usize = 3;
