//! What every format prints in a metric cell besides the number: its interval, the mark of a
//! significant difference from the baseline (†) and the mark of an NE that counts no-stop
//! episodes as 0 m (‡), and the notes that explain the marks.

use super::ReportContext;
use crate::Protocol;
use crate::aggregate::Aggregate;
use crate::run::RunEvaluation;
use crate::uncertainty::Split;

/// Below this many episodes a split's bootstrap interval is flagged as rough.
const SMALL_SPLIT: usize = 10;

/// The metrics that carry intervals in the tables.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Metric {
    /// Success rate.
    Sr,
    /// Navigation error.
    Ne,
}

/// The pieces of one metric cell, for each format to assemble.
#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) struct Cell {
    /// The point estimate, two decimals as the paper prints it ("–" when absent).
    pub value: String,
    /// The interval's ends, two decimals, when intervals are shown.
    pub interval: Option<(String, String)>,
    /// The run differs from the baseline on this metric and split (p below 1 − level).
    pub significant: bool,
    /// NE that includes no-stop episodes scored 0 m (reference protocol).
    pub(crate) no_stop_zeros: bool,
}

impl Cell {
    /// Plain text and Markdown: `0.32 [0.30, 0.35]†‡`.
    pub fn text(&self) -> String {
        let mut s = self.value.clone();
        if let Some((lo, hi)) = &self.interval {
            s.push_str(&format!(" [{lo}, {hi}]"));
        }
        s.push_str(&self.marks());
        s
    }

    /// The marks alone.
    pub fn marks(&self) -> String {
        let mut s = String::new();
        if self.significant {
            s.push('†');
        }
        if self.no_stop_zeros {
            s.push('‡');
        }
        s
    }
}

/// Whether NE of this aggregate holds no-stop zeros: under the reference protocol a no-stop
/// episode scores NE 0, so a run that never stops can look best.
pub fn ne_has_no_stop_zeros(a: &Aggregate, protocol: Protocol) -> bool {
    protocol == Protocol::A2a && a.no_stop > 0
}

/// The cell of `metric` for run `ri` on `split`.
pub(crate) fn cell(
    ctx: &ReportContext,
    ri: usize,
    split: Split,
    agg: Option<&Aggregate>,
    metric: Metric,
) -> Cell {
    let Some(a) = agg else {
        return Cell {
            value: "–".into(),
            ..Cell::default()
        };
    };
    let u = ctx.uncertainty.as_ref();
    let interval = u
        .filter(|u| u.show_intervals)
        .and_then(|u| u.interval(ri, split))
        .map(|iv| {
            let i = match metric {
                Metric::Sr => iv.sr,
                Metric::Ne => iv.ne,
            };
            (format!("{:.2}", i.lo), format!("{:.2}", i.hi))
        });
    let significant = u.is_some_and(|u| {
        u.paired(ri, split).is_some_and(|p| {
            let d = match metric {
                Metric::Sr => p.sr,
                Metric::Ne => p.ne,
            };
            d.p < u.options.alpha()
        })
    });
    Cell {
        value: super::fmt2(Some(match metric {
            Metric::Sr => a.sr,
            Metric::Ne => a.ne,
        })),
        interval,
        significant,
        no_stop_zeros: metric == Metric::Ne && ne_has_no_stop_zeros(a, ctx.protocol),
    }
}

/// The notes under a table, one sentence each, for the marks and intervals it shows.
pub(crate) fn notes(runs: &[RunEvaluation], ctx: &ReportContext) -> Vec<String> {
    let mut out = Vec::new();
    if let Some(u) = ctx.uncertainty.as_ref() {
        if u.show_intervals {
            out.push(format!(
                "[lo, hi]: {}% percentile-bootstrap interval over the split's episodes ({} resamples, seed {}).",
                percent(u.options.level),
                thousands(u.options.resamples),
                u.options.seed
            ));
        }
        let small: Vec<String> = runs
            .first()
            .map(|r| {
                let s = &r.splits;
                [("low", &s.low), ("high", &s.high), ("all", &s.all)]
                    .into_iter()
                    .filter_map(|(n, a)| a.as_ref().map(|a| (n.to_string(), a.episodes)))
                    .chain(s.scenes.iter().map(|(p, a)| (p.to_string(), a.episodes)))
                    .filter(|(_, n)| *n < SMALL_SPLIT)
                    .map(|(name, n)| format!("{name} ({n})"))
                    .collect()
            })
            .unwrap_or_default();
        if !small.is_empty() {
            out.push(format!(
                "Splits of fewer than {SMALL_SPLIT} episodes: {}; resampling so few episodes gives intervals narrower than the truth, so read them as rough.",
                small.join(", ")
            ));
        }
        if let Some(b) = u.baseline.and_then(|b| runs.get(b)) {
            out.push(format!(
                "†: differs from the baseline {} at p < {} (two-sided; SR: exact McNemar test on the discordant episodes, NE and ISR: sign-flip permutation test of the per-episode differences; pairs only episodes both runs have).",
                b.name,
                trim_float(u.options.alpha())
            ));
        }
    }
    let zeros: Vec<String> = runs
        .iter()
        .filter_map(|r| {
            let a = r.splits.all.as_ref()?;
            ne_has_no_stop_zeros(a, ctx.protocol)
                .then(|| format!("{} ({} of {})", r.name, a.no_stop, a.episodes))
        })
        .collect();
    if !zeros.is_empty() {
        out.push(format!(
            "‡: NE counts episodes with no stop seen as 0 m (the reference protocol), which flatters a run that rarely stops: {}; `--protocol strict` scores them.",
            zeros.join(", ")
        ));
    }
    if runs
        .iter()
        .any(|r| r.scores.iter().any(|s| s.reference_fails.is_some()))
    {
        out.push(
            "ref. fails: episodes the reference evaluator raises an exception on (no run folder, no predict.json, log.json or STL.json, a time int() cannot read, no numeric length for a stop); agrivln scores them all the same (one without predictions as no_stop), each also counted under its verdict or as missing, and `--format json` gives each one's reason.".into(),
        );
    }
    out
}

/// `95` for 0.95, `99.9` for 0.999.
pub(crate) fn percent(level: f64) -> String {
    trim_float(level * 100.0)
}

fn trim_float(x: f64) -> String {
    let s = format!("{:.6}", x);
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

fn thousands(n: usize) -> String {
    super::fmt_tokens(Some(n as f64))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_assemble_value_interval_and_marks() {
        let c = Cell {
            value: "0.32".into(),
            interval: Some(("0.30".into(), "0.35".into())),
            significant: true,
            no_stop_zeros: true,
        };
        assert_eq!(c.text(), "0.32 [0.30, 0.35]†‡");
        assert_eq!(percent(0.95), "95");
        assert_eq!(percent(0.999), "99.9");
        assert_eq!(trim_float(1.0 - 0.95), "0.05");
    }
}
