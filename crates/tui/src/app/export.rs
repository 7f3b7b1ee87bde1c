//! The export key of the episode view: the step on screen drawn as `agrivln figure` draws
//! it (the figure module's `step_figure`, from the parts the viewer already loaded), with
//! the focused run's claim spans marked in their verdicts' colours, written as PNG into
//! the app's figure folder; the path goes to the status line.

use std::path::PathBuf;
use std::sync::Arc;

use ratatui::style::Color;

use super::App;
use agrivln_depth::MatrixSize;
use agrivln_figure::svg::Rgb;
use agrivln_figure::{DepthChoice, EpisodeData, FigureRun, Mark, StepOptions, step_figure};
use agrivln_synth::SyntheticTruth;

/// Where figures go unless the app is told otherwise: `figures/` in the working folder.
pub(crate) const DEFAULT_DIR: &str = "figures";

fn rgb(c: Color) -> Rgb {
    let [r, g, b] = crate::theme::rgb_of(c, [200, 40, 40]);
    Rgb(r, g, b)
}

impl App {
    /// Writes the step figure of the current step; the path, or why not, goes to the
    /// status line.
    pub(crate) fn export_figure(&mut self) {
        self.status = Some(match self.write_figure() {
            // The whole path: the folder is relative to where the viewer was started.
            Ok(p) => format!("wrote {}", std::path::absolute(&p).unwrap_or(p).display()),
            Err(e) => format!("figure not written: {e:#}"),
        });
    }

    fn write_figure(&self) -> anyhow::Result<PathBuf> {
        let ep = self
            .episode()
            .ok_or_else(|| anyhow::anyhow!("no episode open"))?
            .clone();
        let key = self.key();
        let mut runs = Vec::new();
        let mut claims = Vec::new();
        for (i, r) in self.runs.iter().enumerate() {
            let Some((run, score)) = r.get(ep.id) else {
                continue;
            };
            runs.push(FigureRun {
                name: r.name.clone(),
                run: run.clone(),
                score: score.clone(),
            });
            // Marks index the text the claims were read from: the figure's thought is
            // the same prediction's thought.
            let marks = self
                .claims
                .step(i, ep.id, key)
                .filter(|s| {
                    run.predictions()
                        .iter()
                        .find(|p| p.key() == Some(key))
                        .and_then(|p| p.thought.as_deref())
                        == Some(s.text.as_str())
                })
                .map(|s| {
                    s.findings
                        .iter()
                        .map(|f| Mark {
                            start: f.claim.span.start,
                            end: f.claim.span.end,
                            colour: rgb(crate::claims_view::verdict_colour(&self.theme, f.verdict)),
                        })
                        .collect()
                })
                .unwrap_or_default();
            claims.push(marks);
        }
        let depth = match &self.depth.store {
            Some(s) => DepthChoice::Store {
                store: s.clone(),
                units: self.depth.units,
            },
            None if ep.is_synthetic() => DepthChoice::Synthetic(Arc::new(SyntheticTruth::new())),
            None => DepthChoice::None,
        };
        let id = ep.id;
        let data = EpisodeData::new(ep, runs, depth);
        let (cols, rows) = self.matrix_shape();
        let opts = StepOptions {
            matrix: MatrixSize { cols, rows },
            claims,
            ..StepOptions::default()
        };
        let fig = step_figure(&data, key, &opts)?;
        std::fs::create_dir_all(&self.figures).map_err(|e| {
            anyhow::anyhow!(
                "{}: cannot create the figure folder: {e}",
                self.figures.display()
            )
        })?;
        // `farm_1_1-0.png`: a time key's `'` would need quoting in every shell.
        let path = self
            .figures
            .join(format!("{id}_{}.png", key.to_string().replace('\'', "-")));
        fig.write(&path, None)?;
        Ok(path)
    }
}
