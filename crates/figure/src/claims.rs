//! The claims of the misalignment finder, marked in a step figure's thoughts: each run's
//! thought at the step is analysed as `agrivln misalign` analyses it (against the matrix
//! that run's model was sent), and each claim's span gets its verdict's colour.

use std::path::PathBuf;

use agrivln_claims::Verdict;
use agrivln_claims::finder::find_episode_at;
use agrivln_claims::source::{MatrixSource, Override};
use agrivln_core::episode::TimeKey;
use agrivln_core::run::RunDir;

use super::source::EpisodeData;
use super::svg::Rgb;
use super::wrap::Mark;

/// A verdict's colour in figures: distinct in lightness as well as hue, so the marks read
/// in greyscale too.
pub(crate) fn verdict_rgb(v: Verdict) -> Rgb {
    use agrivln_claims::Severity;
    match v.severity() {
        Severity::Fine => Rgb(0, 120, 60),
        Severity::Wrong => Rgb(214, 110, 0),
        Severity::Worst => Rgb(190, 0, 0),
        Severity::Doubtful => Rgb(150, 120, 0),
        Severity::Unchecked => Rgb(120, 120, 120),
    }
}

/// The marks for `StepOptions::claims`, one list per run of `data` (whose runs came from
/// `roots`, in that order). A run whose matrices cannot be rebuilt (no run.json, no depth
/// source) gets no marks, and the sentence saying why is returned beside them.
pub fn claim_marks(
    data: &EpisodeData,
    roots: &[PathBuf],
    key: TimeKey,
) -> (Vec<Vec<Mark>>, Vec<String>) {
    let ep = &data.episode;
    let synthetic = ep.is_synthetic();
    let mut marks = Vec::new();
    let mut notes = Vec::new();
    for (run, root) in data.runs.iter().zip(roots) {
        let thought = run
            .run
            .predictions()
            .iter()
            .find(|p| p.key() == Some(key))
            .and_then(|p| p.thought.clone());
        let found = MatrixSource::for_run(root, &Override::default(), synthetic)
            .map_err(|e| format!("{e:#}"))
            .and_then(|source| {
                let dir = RunDir::open(root).map_err(|e| e.to_string())?;
                find_episode_at(ep, &dir.episode_dir(ep.id), &source, &[key])
            });
        let found = match found {
            Ok(f) => f,
            Err(e) => {
                notes.push(format!("claims of {} not marked: {e}", run.name));
                marks.push(Vec::new());
                continue;
            }
        };
        let step = found.as_ref().and_then(|f| {
            f.claimed
                .iter()
                .find(|s| s.time.parse::<TimeKey>().ok() == Some(key))
        });
        // Spans index the text they were read from: mark only when that is the thought
        // the figure prints.
        let m = match step {
            Some(s) if thought.as_deref() == Some(s.text.as_str()) => s
                .findings
                .iter()
                .map(|f| Mark {
                    start: f.claim.span.start,
                    end: f.claim.span.end,
                    colour: verdict_rgb(f.verdict),
                })
                .collect(),
            _ => Vec::new(),
        };
        marks.push(m);
    }
    (marks, notes)
}
