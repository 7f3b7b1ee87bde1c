//! The app's side of the overlays: starting the worker, asking for the label map of the step
//! on screen (before a frame is drawn, never while drawing), and the queries panels use.

use std::sync::mpsc::Sender;

use super::App;
use crate::claims_view::worker::{self, Job, Request};
use crate::claims_view::{ClaimsState, Truth};
use crate::event::AppEvent;
use crate::images::Mark;
use agrivln_claims::finder::StepFindings;
use agrivln_core::episode::{EpisodeId, TimeKey};
use agrivln_depth::MatrixSize;

impl App {
    fn claims_job(&self) -> Job {
        Job {
            runs: self.runs.iter().map(|r| r.root.clone()).collect(),
            episodes: self.episodes.loaded.clone(),
            fallback: self.depth.store.as_ref().map(|s| {
                (
                    s.root.clone(),
                    MatrixSize {
                        cols: self.matrix.0,
                        rows: self.matrix.1,
                    },
                )
            }),
        }
    }

    /// Starts analysing the runs' claims on the worker thread, answering through `tx`.
    pub fn start_claims(&mut self, tx: Sender<AppEvent>) {
        let tx = std::sync::Mutex::new(tx);
        let client = worker::spawn(self.claims_job(), move |e| {
            tx.lock()
                .map(|t| t.send(AppEvent::Claims(e)).is_ok())
                .unwrap_or(false)
        });
        self.claims = ClaimsState::new(self.runs.len(), client);
    }

    /// Analyses the runs' claims now, in this thread (deterministic: for tests).
    #[cfg(any(test, feature = "test-support"))]
    pub fn start_claims_inline(&mut self) {
        let mut events = Vec::new();
        let client = worker::inline(self.claims_job(), |e| events.push(e));
        self.claims = ClaimsState::new(self.runs.len(), client);
        for e in events {
            self.claims.receive(e);
        }
        self.dirty = true;
    }

    /// Asks for what the overlays of the coming frame need: the open episode's claims
    /// first, and the label map of the current step of a synthetic episode while the cursor
    /// is on.
    pub(crate) fn prepare_claims(&mut self) {
        let Some(ep) = self.episode() else { return };
        let id = ep.id;
        if self.screen() == crate::mode::Screen::Episode {
            self.claims.hurry(id);
        }
        let Some(ep) = self.episode() else { return };
        if self.cursor().is_none() || !ep.is_synthetic() {
            return;
        }
        let (cols, rows) = self.matrix_shape();
        let req = Request::Truth {
            id: ep.id,
            dir: ep.dir.clone(),
            key: self.key(),
            cols,
            rows,
        };
        self.claims.want_truth(req);
    }

    /// The focused run's claims at the current step, when they can be drawn on the
    /// matrix on screen (the grid the run's prompts printed is the one shown).
    pub(crate) fn step_claims(&self) -> Option<&StepFindings> {
        let id = self.episode()?.id;
        self.claims.step(self.view.run, id, self.key())
    }

    /// The cited cells of the focused run's claims at step `key` of episode `id`, as
    /// outlines for graphics-protocol images (halfblocks draw them as text instead):
    /// severe verdicts last, so they end up on top.
    pub(crate) fn claim_marks(&self, id: EpisodeId, key: TimeKey) -> Vec<Mark> {
        if self.claims_grid_note().is_some() {
            return Vec::new();
        }
        let Some(step) = self.claims.step(self.view.run, id, key) else {
            return Vec::new();
        };
        let mut cells: Vec<_> = crate::claims_view::cell_verdicts(step)
            .into_iter()
            .collect();
        cells.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
        cells
            .into_iter()
            .filter_map(|((c, r), v)| {
                let colour = crate::claims_view::verdict_colour(&self.theme, v);
                Some(Mark {
                    outline: self.cell_outline(c, r)?,
                    rgb: crate::theme::rgb_of(colour, self.theme.cursor_rgb()),
                })
            })
            .collect()
    }

    /// Whether the focused run's claims cite cells of the grid on screen; else the
    /// sentence saying how to see them.
    pub(crate) fn claims_grid_note(&self) -> Option<String> {
        let size = self.claims.runs.get(self.view.run)?.size?;
        let (cols, rows) = self.matrix_shape();
        (size.cols != cols || size.rows != rows).then(|| {
            format!(
                "claims cite a {}×{} matrix; start with --matrix {}x{} (or open that run first) to see their cells",
                size.cols, size.rows, size.cols, size.rows
            )
        })
    }

    /// The label map of the current step, once read.
    pub(crate) fn step_truth(&self) -> Option<&Truth> {
        let id = self.episode()?.id;
        self.claims.truth(id, self.key())
    }

    /// `crop row · 0.44 m`: what the label map shows under the cursor, on synthetic
    /// episodes.
    pub fn cursor_object(&self) -> Option<String> {
        let (c, r) = self.cursor()?;
        let truth = self.step_truth()?.as_ref().ok()?;
        let value = match self.current_depth() {
            Some(Ok(d)) => d.matrix.get(r).and_then(|row| row.get(c)).copied(),
            _ => None,
        };
        crate::claims_view::name_at(truth, c, r, value, self.units().label())
    }

    /// One line on the state of the focused run's claims at this step, for the thought
    /// panel's title: counts by verdict, or why there are none.
    pub(crate) fn claims_summary(&self) -> Option<String> {
        let id = self.episode()?.id;
        let run = self.claims.runs.get(self.view.run)?;
        if let Some(e) = &run.error {
            return Some(e.clone());
        }
        match self.claims.episode(self.view.run, id) {
            None if !run.done => Some("claims: analysing…".into()),
            None => None,
            Some(Err(e)) => Some(format!("claims: {e}")),
            Some(Ok(_)) => {
                let step = self.step_claims()?;
                let n = step.findings.len();
                let bad = step
                    .findings
                    .iter()
                    .filter(|f| f.verdict.is_mismatch())
                    .count();
                Some(format!(
                    "{n} claim{}{}",
                    if n == 1 { "" } else { "s" },
                    if bad > 0 {
                        format!(", {bad} mismatch{}", if bad == 1 { "" } else { "es" })
                    } else {
                        String::new()
                    }
                ))
            }
        }
    }
}
