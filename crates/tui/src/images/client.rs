//! Where the app hands jobs: two worker threads (frames on one, depth on the other, so
//! both cores work and each keeps its own cache), or, for tests, done at once.

use std::sync::Arc;
use std::sync::mpsc::{Sender, channel};
use std::thread;

use ratatui_image::picker::Picker;

use super::job::{Job, Source};
use super::worker::{WorkResult, Worker, worker_loop};
use agrivln_synth::SyntheticTruth;

/// Where results go; `false` means nobody listens any more (the worker then ends).
pub type Sink = Arc<dyn Fn(WorkResult) -> bool + Send + Sync>;

/// The app's handle on the image work.
pub enum ImageClient {
    /// Worker threads for frames and for depth.
    Thread {
        /// Frame decoding and encoding.
        frames: Sender<Job>,
        /// Depth reading, sampling, colouring and encoding.
        depth: Sender<Job>,
    },
    /// Jobs run in the caller's thread when submitted.
    #[cfg(any(test, feature = "test-support"))]
    Inline(Box<Worker>, Sink),
}

impl ImageClient {
    /// Starts the worker threads, sending results to `sink`.
    pub fn spawn(picker: Picker, outline: [u8; 3], sink: Sink) -> ImageClient {
        let truth = Arc::new(SyntheticTruth::new());
        let start = |name: &str, picker: Picker| {
            let (tx, rx) = channel::<Job>();
            let worker = Worker::with_truth(picker, outline, truth.clone());
            let sink = sink.clone();
            thread::Builder::new()
                .name(name.into())
                .spawn(move || worker_loop(worker, rx, sink))
                .expect("spawn image worker");
            tx
        };
        ImageClient::Thread {
            frames: start("agrivln-frames", picker.clone()),
            depth: start("agrivln-depth", picker),
        }
    }

    /// A client that works synchronously (deterministic: for tests).
    #[cfg(any(test, feature = "test-support"))]
    pub fn inline(picker: Picker, outline: [u8; 3], sink: Sink) -> ImageClient {
        ImageClient::Inline(Box::new(Worker::new(picker, outline)), sink)
    }

    /// Hands over a job.
    pub(crate) fn submit(&mut self, job: Job) {
        match self {
            ImageClient::Thread { frames, depth } => {
                let to = match &job {
                    Job::Image { key, .. } if key.source == Source::Frame => frames,
                    _ => depth,
                };
                let _ = to.send(job);
            }
            #[cfg(any(test, feature = "test-support"))]
            ImageClient::Inline(w, sink) => {
                sink(w.run(job));
            }
        }
    }
}
