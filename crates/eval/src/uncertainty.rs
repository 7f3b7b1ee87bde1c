//! How sure a table's numbers are: percentile-bootstrap intervals of SR, NE and ISR on every
//! split, and paired comparisons of each run with a baseline on the episodes both have
//! (exact McNemar for SR, a sign-flip permutation test for NE and ISR; every Δ with its
//! paired-bootstrap interval). The point estimates are the
//! aggregates' own; nothing here changes them. The statistics are in `crate::stats`.

use serde::Serialize;

use super::episode::EpisodeScore;
use super::run::RunEvaluation;
use crate::stats::{self, Interval, McNemar};
use agrivln_core::episode::{Complexity, EpisodeId, Place};

/// What the intervals are computed with.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct UncertaintyOptions {
    /// Central coverage of every interval, in (0, 1); 0.95 by default.
    pub level: f64,
    /// Bootstrap resamples per split.
    pub resamples: usize,
    /// The resampler's seed: the same seed gives the same intervals.
    pub seed: u64,
}

impl Default for UncertaintyOptions {
    fn default() -> Self {
        UncertaintyOptions {
            level: 0.95,
            resamples: 10_000,
            seed: 0,
        }
    }
}

impl UncertaintyOptions {
    /// The p-value below which a comparison is marked: `1 − level`, so a mark appears exactly
    /// when the difference's interval leaves out 0 (up to the resampling's resolution).
    pub fn alpha(&self) -> f64 {
        1.0 - self.level
    }
}

/// A split of the tables.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    /// Low complexity.
    Low,
    /// High complexity.
    High,
    /// Every episode.
    All,
    /// One scene.
    #[serde(untagged)]
    Scene(Place),
}

impl Split {
    /// Every split in table order.
    pub fn all() -> impl Iterator<Item = Split> {
        [Split::Low, Split::High, Split::All]
            .into_iter()
            .chain(Place::ALL.into_iter().map(Split::Scene))
    }

    /// Whether an episode belongs to the split.
    pub fn holds(self, s: &EpisodeScore) -> bool {
        match self {
            Split::Low => s.complexity == Complexity::Low,
            Split::High => s.complexity == Complexity::High,
            Split::All => true,
            Split::Scene(p) => s.place() == p,
        }
    }

    /// The name used in CSV and JSON (`low`, `high`, `all`, or the scene).
    pub fn name(self) -> String {
        match self {
            Split::Low => "low".into(),
            Split::High => "high".into(),
            Split::All => "all".into(),
            Split::Scene(p) => p.to_string(),
        }
    }

    /// Names this split's draws, so each split is resampled independently of the others
    /// and of which splits a table happens to show.
    fn stream(self) -> u64 {
        match self {
            Split::Low => 1,
            Split::High => 2,
            Split::All => 3,
            Split::Scene(p) => 10 + Place::ALL.iter().position(|&q| q == p).unwrap_or(0) as u64,
        }
    }
}

/// The intervals of one split of one run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SplitIntervals {
    /// Success rate.
    #[serde(rename = "SR")]
    pub sr: Interval,
    /// Navigation error (m).
    #[serde(rename = "NE")]
    pub ne: Interval,
    /// Independent success rate.
    #[serde(rename = "ISR")]
    pub isr: Interval,
}

/// A difference "run − baseline" on the paired episodes of a split.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Difference {
    /// The mean per-episode difference.
    pub delta: f64,
    /// Its paired-bootstrap interval.
    pub ci: Interval,
    /// Two-sided p-value (exact McNemar for SR, the sign-flip permutation test for NE and
    /// ISR).
    pub p: f64,
}

/// One split of a comparison with the baseline.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PairedSplit {
    /// Episodes in the split that both runs have.
    pub paired: usize,
    /// SR difference; its p-value is McNemar's.
    #[serde(rename = "SR")]
    pub sr: Difference,
    /// The discordant pairs behind the SR test.
    pub(crate) mcnemar: McNemarCounts,
    /// NE difference (negative: the run is nearer the goal).
    #[serde(rename = "NE")]
    pub ne: Difference,
    /// ISR difference.
    #[serde(rename = "ISR")]
    pub isr: Difference,
}

/// McNemar's discordant counts, for the reader who wants to redo the test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct McNemarCounts {
    /// Solved by the baseline only.
    pub(crate) baseline_only: u64,
    /// Solved by the run only.
    pub(crate) run_only: u64,
}

impl From<McNemar> for McNemarCounts {
    fn from(m: McNemar) -> Self {
        McNemarCounts {
            baseline_only: m.baseline_only,
            run_only: m.other_only,
        }
    }
}

/// A run compared with the baseline.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// Episodes left out of the pairing because one of the two runs has no folder for them.
    pub excluded: Vec<EpisodeId>,
    /// Per split present, in table order.
    pub splits: Vec<(Split, PairedSplit)>,
}

impl Comparison {
    /// The comparison of one split.
    pub fn split(&self, s: Split) -> Option<&PairedSplit> {
        self.splits.iter().find(|(k, _)| *k == s).map(|(_, p)| p)
    }
}

/// Intervals for every run and split, and comparisons with the baseline.
#[derive(Debug, Clone, PartialEq)]
pub struct Uncertainty {
    /// How they were computed.
    pub options: UncertaintyOptions,
    /// Whether the tables print the intervals (`--ci none` with a baseline keeps only the
    /// comparisons).
    pub show_intervals: bool,
    /// Per run (in the order given), the intervals of each split present.
    pub intervals: Vec<Vec<(Split, SplitIntervals)>>,
    /// The baseline's index among the runs, when one was named.
    pub baseline: Option<usize>,
    /// Per run, its comparison with the baseline (`None` for the baseline itself and when
    /// there is no baseline).
    pub comparisons: Vec<Option<Comparison>>,
}

impl Uncertainty {
    /// The intervals of run `run` on split `s`.
    pub fn interval(&self, run: usize, s: Split) -> Option<&SplitIntervals> {
        self.intervals
            .get(run)?
            .iter()
            .find(|(k, _)| *k == s)
            .map(|(_, i)| i)
    }

    /// The comparison of run `run` with the baseline on split `s`.
    pub fn paired(&self, run: usize, s: Split) -> Option<&PairedSplit> {
        self.comparisons.get(run)?.as_ref()?.split(s)
    }
}

/// Per-episode values of one run: SR, NE, ISR.
fn columns(scores: &[EpisodeScore]) -> [Vec<f64>; 3] {
    [
        scores.iter().map(|s| s.sr as f64).collect(),
        scores.iter().map(|s| s.ne).collect(),
        scores.iter().map(EpisodeScore::isr_fraction).collect(),
    ]
}

/// Computes the intervals of every run and, with a baseline, the paired comparisons. Every
/// run must be scored on the same dataset (one score per dataset episode, in dataset
/// order), as [`crate::evaluate_run`] gives them.
pub fn compute(
    runs: &[RunEvaluation],
    baseline: Option<usize>,
    opts: &UncertaintyOptions,
) -> Uncertainty {
    let mut out = Uncertainty {
        options: *opts,
        show_intervals: true,
        intervals: vec![Vec::new(); runs.len()],
        baseline,
        comparisons: vec![None; runs.len()],
    };
    let Some(first) = runs.first() else {
        return out;
    };
    let cols: Vec<[Vec<f64>; 3]> = runs.iter().map(|r| columns(&r.scores)).collect();
    let flat: Vec<&[f64]> = cols
        .iter()
        .flat_map(|c| c.iter().map(Vec::as_slice))
        .collect();
    let base = baseline.filter(|&b| b < runs.len());
    // A comparison pairs only the episodes both runs have; when that is every episode, its
    // differences come from the runs' own resamples (the same draws), else from draws of
    // its own over the paired episodes.
    let excluded: Vec<Vec<usize>> = runs
        .iter()
        .map(|r| match base {
            Some(b) => (0..r.scores.len())
                .filter(|&i| r.scores[i].missing || runs[b].scores.get(i).is_none_or(|s| s.missing))
                .collect(),
            None => Vec::new(),
        })
        .collect();
    for split in Split::all() {
        let members: Vec<u32> = (0..first.scores.len() as u32)
            .filter(|&i| split.holds(&first.scores[i as usize]))
            .collect();
        if members.is_empty() {
            continue;
        }
        let mut draws =
            stats::resample_means(&flat, &members, opts.resamples, opts.seed, split.stream());
        if let Some(b) = base {
            for (ri, r) in runs.iter().enumerate() {
                if ri == b {
                    continue;
                }
                let paired = compare(
                    &cols[b],
                    &cols[ri],
                    &members,
                    &excluded[ri],
                    (
                        &draws.means[3 * b..3 * b + 3],
                        &draws.means[3 * ri..3 * ri + 3],
                    ),
                    opts,
                    split.stream() * 1000 + ri as u64,
                );
                let c = out.comparisons[ri].get_or_insert_with(|| Comparison {
                    excluded: excluded[ri].iter().map(|&i| r.scores[i].id).collect(),
                    splits: Vec::new(),
                });
                if let Some(p) = paired {
                    c.splits.push((split, p));
                }
            }
        }
        for ri in 0..runs.len() {
            let mut ci = |k: usize| {
                Interval::percentile(&mut draws.means[3 * ri + k], opts.level).unwrap_or(Interval {
                    lo: f64::NAN,
                    hi: f64::NAN,
                })
            };
            let iv = SplitIntervals {
                sr: ci(0),
                ne: ci(1),
                isr: ci(2),
            };
            out.intervals[ri].push((split, iv));
        }
    }
    out
}

/// One split of one comparison; `None` when no episode of the split is paired.
fn compare(
    base: &[Vec<f64>; 3],
    run: &[Vec<f64>; 3],
    members: &[u32],
    excluded: &[usize],
    shared: (&[Vec<f64>], &[Vec<f64>]),
    opts: &UncertaintyOptions,
    stream: u64,
) -> Option<PairedSplit> {
    let paired: Vec<u32> = members
        .iter()
        .copied()
        .filter(|i| excluded.binary_search(&(*i as usize)).is_err())
        .collect();
    if paired.is_empty() {
        return None;
    }
    let diff: Vec<Vec<f64>> = (0..3)
        .map(|k| run[k].iter().zip(&base[k]).map(|(r, b)| r - b).collect())
        .collect();
    let mut resampled: Vec<Vec<f64>> = if excluded.is_empty() {
        (0..3)
            .map(|k| {
                shared.1[k]
                    .iter()
                    .zip(&shared.0[k])
                    .map(|(r, b)| r - b)
                    .collect()
            })
            .collect()
    } else {
        let d: Vec<&[f64]> = diff.iter().map(Vec::as_slice).collect();
        stats::resample_means(&d, &paired, opts.resamples, opts.seed, stream).means
    };
    let n = paired.len() as f64;
    let delta = |k: usize| paired.iter().map(|&i| diff[k][i as usize]).sum::<f64>() / n;
    let (mut b_only, mut r_only) = (0u64, 0u64);
    for &i in &paired {
        match (base[0][i as usize] > 0.5, run[0][i as usize] > 0.5) {
            (true, false) => b_only += 1,
            (false, true) => r_only += 1,
            _ => {}
        }
    }
    let mcnemar = stats::mcnemar_exact(b_only, r_only);
    let mut difference = |k: usize, p: Option<f64>| {
        let p = p.unwrap_or_else(|| {
            stats::sign_flip_p(
                &diff[k],
                &paired,
                opts.resamples,
                opts.seed,
                stream * 8 + k as u64,
            )
        });
        Difference {
            delta: delta(k),
            ci: Interval::percentile(&mut resampled[k], opts.level).unwrap_or(Interval {
                lo: f64::NAN,
                hi: f64::NAN,
            }),
            p,
        }
    };
    Some(PairedSplit {
        paired: paired.len(),
        sr: difference(0, Some(mcnemar.p)),
        mcnemar: mcnemar.into(),
        ne: difference(1, None),
        isr: difference(2, None),
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::aggregate::Splits;
    use agrivln_core::run::StopType;

    /// A score with the given outcome (tests of the uncertainty and its reports).
    pub(crate) fn score(place: Place, num: u32, high: bool, sr: u8, ne: f64) -> EpisodeScore {
        EpisodeScore {
            id: EpisodeId { place, num },
            complexity: if high {
                Complexity::High
            } else {
                Complexity::Low
            },
            subtask_count: if high { 3 } else { 2 },
            kind: if sr == 1 {
                StopType::ValidStop
            } else {
                StopType::Deviation
            },
            stop_t: 4.0,
            sr,
            ne,
            isr: (i64::from(sr) + 1, 2),
            label_stop_time: 4.0,
            steps: 20,
            judges: Vec::new(),
            tokens_prompt: None,
            tokens_completion: None,
            missing: false,
            failed_steps: 0,
            reference_fails: None,
        }
    }

    pub(crate) fn run(name: &str, scores: Vec<EpisodeScore>) -> RunEvaluation {
        RunEvaluation {
            name: name.into(),
            root: name.into(),
            folders: vec![name.into()],
            splits: Splits::of(&scores),
            scores,
            missing: Vec::new(),
            no_predictions: Vec::new(),
            unknown: Vec::new(),
            errors: Vec::new(),
            write_failures: 0,
            swept: Default::default(),
            warnings: Vec::new(),
            interrupted: false,
        }
    }

    /// 120 episodes: farm and forest, half high complexity; success where `ok(i)`.
    pub(crate) fn scores(
        ok: impl Fn(usize) -> bool,
        ne: impl Fn(usize) -> f64,
    ) -> Vec<EpisodeScore> {
        (0..120)
            .map(|i| {
                let place = if i % 2 == 0 {
                    Place::Farm
                } else {
                    Place::Forest
                };
                score(place, i as u32 + 1, i % 4 >= 2, ok(i) as u8, ne(i))
            })
            .collect()
    }

    #[test]
    fn intervals_hold_the_point_estimates_and_are_deterministic() {
        let a = run("a", scores(|i| i % 3 == 0, |i| (i % 7) as f64));
        let opts = UncertaintyOptions {
            resamples: 2000,
            ..Default::default()
        };
        let u = compute(std::slice::from_ref(&a), None, &opts);
        for split in [
            Split::All,
            Split::Low,
            Split::High,
            Split::Scene(Place::Farm),
        ] {
            let iv = u.interval(0, split).unwrap();
            let agg = match split {
                Split::All => a.splits.all.as_ref(),
                Split::Low => a.splits.low.as_ref(),
                Split::High => a.splits.high.as_ref(),
                Split::Scene(p) => a.splits.scene(p),
            }
            .unwrap();
            assert!(iv.sr.contains(agg.sr) && iv.ne.contains(agg.ne) && iv.isr.contains(agg.isr));
            assert!(iv.sr.hi > iv.sr.lo && iv.ne.hi > iv.ne.lo);
        }
        // Scenes absent from the dataset have no interval.
        assert!(u.interval(0, Split::Scene(Place::Village)).is_none());
        assert_eq!(u, compute(std::slice::from_ref(&a), None, &opts));
        let other = compute(
            std::slice::from_ref(&a),
            None,
            &UncertaintyOptions { seed: 1, ..opts },
        );
        assert_ne!(u, other);
    }

    #[test]
    fn a_clearly_better_run_is_significant_and_an_equal_one_is_not() {
        let base = run("base", scores(|i| i % 5 == 0, |i| 3.0 + (i % 4) as f64));
        // Solves every episode the baseline solves and a third more; NE 1 m lower.
        let better = run(
            "better",
            scores(|i| i % 5 == 0 || i % 3 == 0, |i| 2.0 + (i % 4) as f64),
        );
        let same = run("same", scores(|i| i % 5 == 0, |i| 3.0 + (i % 4) as f64));
        let opts = UncertaintyOptions {
            resamples: 2000,
            ..Default::default()
        };
        let u = compute(&[base.clone(), better.clone(), same], Some(0), &opts);
        assert!(
            u.comparisons[0].is_none(),
            "the baseline is not compared with itself"
        );
        let b = u.paired(1, Split::All).unwrap();
        assert_eq!(b.paired, 120);
        assert_eq!(b.mcnemar.baseline_only, 0);
        let gained = (0..120).filter(|i| i % 3 == 0 && i % 5 != 0).count() as u64;
        assert_eq!(b.mcnemar.run_only, gained);
        assert_eq!(b.sr.p, stats::mcnemar_exact(0, gained).p);
        let sr_gap = better.splits.all.as_ref().unwrap().sr - base.splits.all.as_ref().unwrap().sr;
        assert!((b.sr.delta - sr_gap).abs() < 1e-12);
        assert!((b.ne.delta + 1.0).abs() < 1e-12, "{}", b.ne.delta);
        assert!(b.sr.p < 0.05 && b.ne.p < 0.05);
        assert!(b.sr.ci.lo > 0.0 && b.ne.ci.hi < 0.0);
        let s = u.paired(2, Split::All).unwrap();
        assert_eq!((s.sr.delta, s.ne.delta), (0.0, 0.0));
        assert_eq!((s.sr.p, s.ne.p, s.isr.p), (1.0, 1.0, 1.0));
    }

    #[test]
    fn episodes_missing_from_either_run_are_named_and_left_out_of_the_pairing() {
        let base = run("base", scores(|i| i % 2 == 0, |_| 1.0));
        let mut s = scores(|i| i % 2 == 0, |_| 1.0);
        s[4].missing = true;
        s[4].sr = 0;
        s[9].missing = true;
        s[9].sr = 0;
        let other = run("other", s);
        let u = compute(
            &[base, other],
            Some(0),
            &UncertaintyOptions {
                resamples: 500,
                ..Default::default()
            },
        );
        let c = u.comparisons[1].as_ref().unwrap();
        assert_eq!(
            c.excluded
                .iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>(),
            ["farm_5", "forest_10"]
        );
        let all = c.split(Split::All).unwrap();
        assert_eq!(all.paired, 118);
        // On the paired episodes the two runs agree exactly: the missing ones (scored as
        // failures in the run's own SR) do not count against it here.
        assert_eq!(all.sr.delta, 0.0);
        assert_eq!(all.mcnemar.baseline_only, 0);
    }
}
