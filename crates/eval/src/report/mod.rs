//! Report writers: the paper-style table, Markdown, LaTeX (booktabs), CSV and JSON.

mod cells;
pub use cells::ne_has_no_stop_zeros;
mod csv;
mod json;
mod latex;
mod table;

use super::aggregate::Aggregate;
use super::params::Protocol;
use super::run::RunEvaluation;
use super::uncertainty::{Split, Uncertainty};
use agrivln_core::run::RunManifest;
use agrivln_core::text::visible_lines;

/// Output format of `agrivln eval`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Format {
    /// Aligned text like the paper's comparison table, plus a per-scene table.
    #[default]
    Table,
    /// GitHub-flavoured Markdown tables.
    Markdown,
    /// A booktabs table ready to paste into a paper.
    Latex,
    /// One row per run and split.
    Csv,
    /// Per-episode and aggregate values.
    Json,
}

/// What every report needs besides the runs.
#[derive(Debug, Clone)]
pub struct ReportContext {
    /// The dataset folder as given.
    pub dataset: String,
    /// The protocol used.
    pub protocol: Protocol,
    /// Intervals and comparisons with a baseline, when asked for.
    pub uncertainty: Option<Uncertainty>,
    /// Per run (same order), what made it: its run.json, `None` for folders without one
    /// (the reference tools write none). Empty: not shown.
    pub manifests: Vec<Option<RunManifest>>,
    /// Per run (same order), where its episodes were written (hosts, jobs, endpoints, from
    /// their run_status.json: crates/core/src/run/written_on.rs), shown under its manifest
    /// line; `None` or missing: nothing recorded.
    pub written: Vec<Option<String>>,
    /// The text table's width: its splits are stacked in blocks and its notes wrapped to
    /// fit (`None`: one line per run, however wide; `eval --wide`).
    pub width: Option<usize>,
}

/// The width the text table fits by default: a terminal or a paper's listing.
pub const TABLE_WIDTH: usize = 120;

/// A run's verdicts over all its episodes, disjoint: a missing episode (scored as a run
/// with no predictions) counts only as missing, not also under its verdict.
pub(crate) struct Outcomes {
    pub stops: usize,
    pub deviations: usize,
    pub(crate) no_stops: usize,
    pub missing: usize,
    /// Episodes (of any verdict, missing ones too) the reference evaluator raises on.
    pub reference_fails: usize,
}

impl Outcomes {
    pub fn of(r: &RunEvaluation) -> Outcomes {
        use agrivln_core::run::StopType;
        let present = |k: StopType| {
            r.scores
                .iter()
                .filter(|s| !s.missing && s.kind == k)
                .count()
        };
        Outcomes {
            stops: present(StopType::ValidStop),
            deviations: present(StopType::Deviation),
            no_stops: present(StopType::NoStop),
            missing: r.scores.iter().filter(|s| s.missing).count(),
            reference_fails: r
                .scores
                .iter()
                .filter(|s| s.reference_fails.is_some())
                .count(),
        }
    }
}

/// "name: what made it" per run, then "name: written on …" where its episodes say so, for
/// the head of the tables; empty when nothing is known.
pub(crate) fn provenance(runs: &[RunEvaluation], ctx: &ReportContext) -> Vec<String> {
    if ctx.manifests.is_empty() {
        return Vec::new();
    }
    let mut out = Vec::new();
    for (i, (r, m)) in runs.iter().zip(&ctx.manifests).enumerate() {
        out.push(match m {
            Some(m) => format!("{}: {}", r.name, m.describe()),
            None => format!(
                "{}: no run.json (the reference tools and older agrivln builds write none): method and prompts unknown",
                r.name
            ),
        });
        if let Some(Some(w)) = ctx.written.get(i) {
            out.push(format!("{}: {w}", r.name));
        }
    }
    out
}

/// Renders the evaluations in `format`.
pub fn render(format: Format, runs: &[RunEvaluation], ctx: &ReportContext) -> String {
    match format {
        // Run names, episode ids and the dataset path are someone's text and these two are
        // read on a terminal; the tables themselves hold no control characters but newlines.
        Format::Table => visible_lines(&table::render_text(runs, ctx)).into_owned(),
        Format::Markdown => visible_lines(&table::render_markdown(runs, ctx)).into_owned(),
        Format::Latex => latex::render(runs, ctx),
        Format::Csv => csv::render(runs, ctx),
        Format::Json => json::render(runs, ctx),
    }
}

/// The three complexity columns of the comparison table.
pub(crate) fn complexity_columns(
    r: &RunEvaluation,
) -> [(&'static str, Split, Option<&Aggregate>); 3] {
    [
        ("Low complexity", Split::Low, r.splits.low.as_ref()),
        ("High complexity", Split::High, r.splits.high.as_ref()),
        ("All", Split::All, r.splits.all.as_ref()),
    ]
}

/// A rate with two decimals, or "–".
pub(crate) fn fmt2(v: Option<f64>) -> String {
    v.map_or_else(|| "–".to_string(), |x| format!("{x:.2}"))
}

/// A token count with thousands separators (the paper writes 1,329), or "–".
pub(crate) fn fmt_tokens(v: Option<f64>) -> String {
    let Some(x) = v else { return "–".to_string() };
    let n = x.round() as i64;
    let digits = n.abs().to_string();
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(c);
    }
    if n < 0 { format!("-{out}") } else { out }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_look_like_the_paper() {
        assert_eq!(fmt_tokens(Some(1329.4)), "1,329");
        assert_eq!(fmt_tokens(Some(154.0)), "154");
        assert_eq!(fmt_tokens(Some(1234567.0)), "1,234,567");
        assert_eq!(fmt_tokens(None), "–");
        assert_eq!(fmt2(Some(0.3249)), "0.32");
        assert_eq!(fmt2(None), "–");
    }
}
