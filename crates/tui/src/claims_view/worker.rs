//! The claims worker: one thread that analyses every run's episodes in dataset order with
//! `claims::finder::find_episode` (the same call `agrivln misalign` makes), answering the
//! label-map requests of the step on screen between episodes so the cursor never waits for
//! a whole run. Tests use the inline form, which does the same work at once. Its results
//! reach the main loop as `AppEvent::Claims` (docs/inspector.md, "Background work and its
//! result types").

use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender, TryRecvError, channel};
use std::thread;

use agrivln_claims::finder::{EpisodeFindings, find_episode};
use agrivln_claims::frames::LabelMaps;
use agrivln_claims::source::{MatrixSource, Override};
use agrivln_core::episode::{Episode, EpisodeId, TimeKey};
use agrivln_core::run::RunDir;
use agrivln_depth::MatrixSize;

/// What the worker reports.
#[derive(Debug, Clone)]
pub enum ClaimsEvent {
    /// Run `run`'s matrices are rebuilt at this size.
    Source {
        /// Index into the app's runs.
        run: usize,
        /// The grid its prompts printed.
        size: MatrixSize,
    },
    /// Run `run`'s matrices cannot be rebuilt: one sentence saying why and what to pass.
    RunFailed {
        /// Index into the app's runs.
        run: usize,
        /// Why.
        error: String,
    },
    /// One episode of run `run` analysed (`Ok(None)`: no predictions for it).
    Episode {
        /// Index into the app's runs.
        run: usize,
        /// The episode.
        id: EpisodeId,
        /// Its findings, or why they could not be made.
        result: Result<Option<EpisodeFindings>, String>,
    },
    /// Run `run` is analysed to the end.
    RunDone {
        /// Index into the app's runs.
        run: usize,
    },
    /// The label map of one step, on the viewer's matrix grid.
    Truth {
        /// The episode.
        id: EpisodeId,
        /// The step.
        key: TimeKey,
        /// The cells' objects, or why the map could not be read.
        result: super::Truth,
    },
}

/// What the viewer asks of the worker while it works.
#[derive(Debug, Clone)]
pub enum Request {
    /// The label map of a synthetic episode's step, on a `cols × rows` grid.
    Truth {
        /// The episode.
        id: EpisodeId,
        /// Its folder.
        dir: PathBuf,
        /// The step.
        key: TimeKey,
        /// Grid columns.
        cols: usize,
        /// Grid rows.
        rows: usize,
    },
    /// Analyse this episode next (it was just opened).
    Episode {
        /// The episode.
        id: EpisodeId,
    },
    /// Analyse this episode of run `run` again: a live run wrote a step of it. Its answer
    /// replaces the earlier one; a run whose matrices could not be rebuilt is tried again
    /// (a live run writes its run.json only once its servers answered).
    Again {
        /// Index into the app's runs.
        run: usize,
        /// The episode.
        id: EpisodeId,
    },
}

/// What to analyse.
#[derive(Debug, Clone, Default)]
pub struct Job {
    /// The run folders, in the app's order.
    pub runs: Vec<PathBuf>,
    /// The dataset's loaded episodes.
    pub episodes: Vec<Episode>,
    /// The viewer's `--depth-dir DIR` and matrix size: used for a run whose run.json does not
    /// say where its depth came from (runs made by the reference tools have none:
    /// docs/a2a-format.md, "Run folders").
    pub fallback: Option<(PathBuf, MatrixSize)>,
}

/// The viewer's handle on the worker.
pub enum Client {
    /// The worker thread.
    Thread(Sender<Request>),
    /// Requests answered in the caller's thread.
    #[cfg(any(test, feature = "test-support"))]
    Inline(Box<Inline>),
}

/// The inline client's state: what the worker thread would keep.
#[cfg(any(test, feature = "test-support"))]
#[derive(Default)]
pub struct Inline {
    reader: TruthReader,
    job: Job,
    sources: Vec<Source>,
}

impl Client {
    /// Hands over a request; the inline client answers at once.
    pub fn ask(&mut self, req: Request) -> Option<ClaimsEvent> {
        match self {
            Client::Thread(tx) => {
                let _ = tx.send(req);
                None
            }
            #[cfg(any(test, feature = "test-support"))]
            Client::Inline(w) => match req {
                Request::Again { run, id } => again(&w.job, &mut w.sources, run, id),
                req => w.reader.answer(req),
            },
        }
    }
}

/// Starts the worker thread; it ends when `sink` says nobody listens or the client is
/// dropped.
pub fn spawn(job: Job, sink: impl Fn(ClaimsEvent) -> bool + Send + 'static) -> Client {
    let (tx, rx) = channel::<Request>();
    thread::Builder::new()
        .name("agrivln-claims".into())
        .spawn(move || work(job, &rx, &sink))
        .expect("spawn claims worker");
    Client::Thread(tx)
}

/// Does the whole analysis now, handing each answer to `sink`; the returned client answers
/// label-map requests at once.
#[cfg(any(test, feature = "test-support"))]
pub fn inline(job: Job, mut sink: impl FnMut(ClaimsEvent)) -> Client {
    let (_tx, rx) = channel::<Request>();
    let mut reader = TruthReader::default();
    let sources = analyse(&job, &rx, &mut reader, &mut |e| {
        sink(e);
        true
    })
    .unwrap_or_default();
    Client::Inline(Box::new(Inline {
        reader,
        job,
        sources,
    }))
}

fn work(job: Job, rx: &Receiver<Request>, sink: &dyn Fn(ClaimsEvent) -> bool) {
    let mut reader = TruthReader::default();
    let Some(mut sources) = analyse(&job, rx, &mut reader, &mut |e| sink(e)) else {
        return;
    };
    while let Ok(req) = rx.recv() {
        let answer = match req {
            Request::Again { run, id } => again(&job, &mut sources, run, id),
            req => reader.answer(req),
        };
        if let Some(e) = answer
            && !sink(e)
        {
            return;
        }
    }
}

/// What the worker reads a run's episodes with: its matrices and its folder.
type Source = Option<(MatrixSource, RunDir)>;

/// Opens run `run` of the job: its matrices' source and folder, or why not (one sentence).
fn open_source(job: &Job, run: usize) -> Result<(MatrixSource, RunDir), String> {
    let root = job.runs.get(run).ok_or("no such run")?;
    let synthetic = job.episodes.first().is_some_and(|e| e.is_synthetic());
    let source =
        MatrixSource::for_run(root, &Override::default(), synthetic).or_else(|e| {
            match &job.fallback {
                Some((dir, size)) => MatrixSource::npz(dir, *size),
                None => Err(e),
            }
        });
    match (source, RunDir::open(root)) {
        (Ok(s), Ok(d)) => Ok((s, d)),
        (Err(e), _) => Err(format!("claims not checked: {e:#}")),
        (_, Err(e)) => Err(format!("claims not checked: {e}")),
    }
}

/// Episode `id` of run `run` analysed again ([`Request::Again`]), opening the run first if
/// it could not be opened before; `None` when it still cannot be, or the episode is not
/// loaded.
fn again(job: &Job, sources: &mut [Source], run: usize, id: EpisodeId) -> Option<ClaimsEvent> {
    let slot = sources.get_mut(run)?;
    if slot.is_none() {
        *slot = open_source(job, run).ok();
    }
    let (source, dir) = slot.as_ref()?;
    let ep = job.episodes.iter().find(|e| e.id == id)?;
    Some(ClaimsEvent::Episode {
        run,
        id,
        result: find_episode(ep, &dir.episode_dir(id), source),
    })
}

/// Every run, episode by episode, answering requests in between (an episode asked for
/// goes first, for every run); the runs' sources, for the requests that come after, or
/// `None` when nobody listens any more.
fn analyse(
    job: &Job,
    rx: &Receiver<Request>,
    reader: &mut TruthReader,
    sink: &mut dyn FnMut(ClaimsEvent) -> bool,
) -> Option<Vec<Source>> {
    let mut sources: Vec<Source> = Vec::new();
    for run in 0..job.runs.len() {
        let opened = open_source(job, run);
        let ev = match &opened {
            Ok((s, _)) => ClaimsEvent::Source { run, size: s.size },
            Err(error) => ClaimsEvent::RunFailed {
                run,
                error: error.clone(),
            },
        };
        if !sink(ev) {
            return None;
        }
        sources.push(opened.ok());
    }
    let n = job.episodes.len();
    let mut left: Vec<usize> = sources
        .iter()
        .map(|s| if s.is_some() { n } else { 0 })
        .collect();
    let mut done = vec![vec![false; n]; sources.len()];
    let mut queue: VecDeque<(usize, usize)> = (0..sources.len())
        .filter(|&r| sources[r].is_some())
        .flat_map(|r| (0..n).map(move |i| (r, i)))
        .collect();
    loop {
        loop {
            match rx.try_recv() {
                Ok(Request::Episode { id }) => {
                    if let Some(k) = job.episodes.iter().position(|e| e.id == id) {
                        for r in (0..sources.len()).rev() {
                            if sources[r].is_some() && !done[r][k] {
                                queue.push_front((r, k));
                            }
                        }
                    }
                }
                Ok(Request::Again { run, id }) => {
                    if let Some(e) = again(job, &mut sources, run, id)
                        && !sink(e)
                    {
                        return None;
                    }
                }
                Ok(req) => {
                    if let Some(e) = reader.answer(req)
                        && !sink(e)
                    {
                        return None;
                    }
                }
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => return None,
            }
        }
        let Some((run, i)) = queue.pop_front() else {
            break;
        };
        if done[run][i] {
            continue;
        }
        let Some((source, dir)) = &sources[run] else {
            continue;
        };
        let ep = &job.episodes[i];
        let result = find_episode(ep, &dir.episode_dir(ep.id), source);
        done[run][i] = true;
        left[run] -= 1;
        if !sink(ClaimsEvent::Episode {
            run,
            id: ep.id,
            result,
        }) {
            return None;
        }
        if left[run] == 0 && !sink(ClaimsEvent::RunDone { run }) {
            return None;
        }
    }
    Some(sources)
}

/// Reads label maps through the claims module's [`LabelMaps`] (the finder's own episode
/// summaries), keeping the last episode open: steps are asked for one after another in the
/// same episode.
#[derive(Default)]
pub struct TruthReader {
    open: Option<(PathBuf, LabelMaps)>,
}

impl TruthReader {
    /// The answer to a request; `None` for one that needs none (an episode to hurry, once
    /// everything is analysed).
    fn answer(&mut self, req: Request) -> Option<ClaimsEvent> {
        let (id, dir, key, cols, rows) = match req {
            Request::Truth {
                id,
                dir,
                key,
                cols,
                rows,
            } => (id, dir, key, cols, rows),
            Request::Episode { .. } | Request::Again { .. } => return None,
        };
        let result = self
            .read(&dir, key, MatrixSize { cols, rows })
            .map(Arc::new);
        Some(ClaimsEvent::Truth { id, key, result })
    }

    fn read(
        &mut self,
        dir: &std::path::Path,
        key: TimeKey,
        size: MatrixSize,
    ) -> Result<agrivln_claims::FrameTruth, String> {
        if self
            .open
            .as_ref()
            .is_none_or(|(d, l)| d != dir || l.size() != size)
        {
            // The one open before keeps what it summarised as it is dropped.
            self.open = None;
            self.open = Some((dir.to_path_buf(), LabelMaps::open(dir, size)?));
        }
        let (_, labels) = self.open.as_mut().expect("opened above");
        let truth = labels.truth(key);
        labels.keep();
        truth
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_episode_asked_for_is_analysed_first() {
        // The shipped episodes are at the workspace root, two folders above this crate.
        let shipped = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../episodes");
        let (ds, _) = agrivln_core::episode::Dataset::discover(&shipped).unwrap();
        let episodes = crate::data::Episodes::load(&ds).loaded;
        let last = episodes.last().unwrap().id;
        let run = tempfile::tempdir().unwrap();
        for ep in &episodes {
            let mut p = agrivln_core::run::Prediction::new(TimeKey::ZERO, Some("[FORWARD]"));
            p.thought = Some("The track goes on.".into());
            let dir = run.path().join(ep.id.to_string());
            std::fs::create_dir_all(&dir).unwrap();
            agrivln_core::run::dir::write_predictions(&dir, &[p]).unwrap();
        }
        let job = Job {
            runs: vec![run.path().to_path_buf()],
            episodes: episodes.clone(),
            fallback: None,
        };
        let (tx, rx) = channel();
        tx.send(Request::Episode { id: last }).unwrap();
        let mut order = Vec::new();
        let mut finished = false;
        let sources = analyse(&job, &rx, &mut TruthReader::default(), &mut |e| {
            match e {
                ClaimsEvent::Episode { id, result, .. } => {
                    assert!(result.is_ok(), "{result:?}");
                    order.push(id);
                }
                ClaimsEvent::RunDone { .. } => finished = true,
                ClaimsEvent::RunFailed { error, .. } => panic!("{error}"),
                _ => {}
            }
            true
        });
        assert!(sources.is_some_and(|s| s.len() == 1 && s[0].is_some()));
        assert_eq!(order.first(), Some(&last), "{order:?}");
        assert_eq!(order.len(), episodes.len(), "each episode once: {order:?}");
        assert!(finished);
    }
}
