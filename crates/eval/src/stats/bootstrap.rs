//! The percentile bootstrap over episodes.
//!
//! A split's metric is a mean over its episodes; its interval comes from resampling those
//! episodes with replacement, `resamples` times, and taking numpy's default (linear)
//! percentiles of the resampled means: for 95%, `np.percentile(means, [2.5, 97.5])`. One set
//! of draws serves every column at once, so a column holding the per-episode difference of
//! two runs gets the paired bootstrap of that difference, and the intervals of every run of a
//! table come from the same resampled episodes.

use rayon::prelude::*;

use super::rng::Rng;
use agrivln_core::numeric::percentile_by_selection;

/// Resamples per piece of work: small enough to spread over the cores, large enough that
/// starting a piece costs nothing.
const CHUNK: usize = 250;

/// For each column, its mean over each resample (`means[column][resample]`).
#[derive(Debug, Clone, PartialEq)]
pub struct ResampledMeans {
    /// Per column, one mean per resample, in resample order.
    pub means: Vec<Vec<f64>>,
}

/// The means of `columns` (each indexed by episode) over `resamples` bootstrap resamples of
/// the episodes in `members`. The draws depend only on `seed`, `stream` (which names the
/// split, so splits get independent draws) and the number of members, never on the columns'
/// values, the other columns or the thread count.
pub fn resample_means(
    columns: &[&[f64]],
    members: &[u32],
    resamples: usize,
    seed: u64,
    stream: u64,
) -> ResampledMeans {
    let k = columns.len();
    let m = members.len();
    if k == 0 || m == 0 || resamples == 0 {
        return ResampledMeans {
            means: vec![Vec::new(); k],
        };
    }
    // Row-major copy of the members' values: one draw reads one contiguous row.
    let rows: Vec<f64> = members
        .iter()
        .flat_map(|&i| columns.iter().map(move |c| c[i as usize]))
        .collect();
    let chunk_seed = Rng::new(seed, stream).next_u64();
    let n = m as u32;
    let chunks: Vec<Vec<f64>> = (0..resamples.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let count = CHUNK.min(resamples - c * CHUNK);
            let mut rng = Rng::new(chunk_seed, c as u64);
            let mut out = Vec::with_capacity(count * k);
            let mut acc = vec![0.0f64; k];
            for _ in 0..count {
                acc.iter_mut().for_each(|a| *a = 0.0);
                for _ in 0..m {
                    let j = rng.below(n) as usize;
                    let row = &rows[j * k..(j + 1) * k];
                    acc.iter_mut().zip(row).for_each(|(a, v)| *a += v);
                }
                out.extend(acc.iter().map(|a| a / m as f64));
            }
            out
        })
        .collect();
    let mut means = vec![Vec::with_capacity(resamples); k];
    for chunk in &chunks {
        for resample in chunk.chunks_exact(k) {
            for (col, v) in means.iter_mut().zip(resample) {
                col.push(*v);
            }
        }
    }
    ResampledMeans { means }
}

/// A confidence interval (serialised as `[lo, hi]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
}

impl Interval {
    /// The central `level` interval (0 < level < 1) of resampled values: numpy's default
    /// percentiles at `(100 − 100·level)/2` and `100` minus that (2.5 and 97.5 for 0.95,
    /// written so that they are exactly the numbers a user would pass to numpy). `values` is
    /// reordered; `None` when it is empty.
    pub fn percentile(values: &mut [f64], level: f64) -> Option<Interval> {
        if values.is_empty() {
            return None;
        }
        let lo_p = (100.0 - 100.0 * level) / 2.0;
        Some(Interval {
            lo: percentile_by_selection(values, lo_p),
            hi: percentile_by_selection(values, 100.0 - lo_p),
        })
    }

    /// Whether the interval holds `x`.
    pub fn contains(&self, x: f64) -> bool {
        self.lo <= x && x <= self.hi
    }
}

impl serde::Serialize for Interval {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        [self.lo, self.hi].serialize(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all(n: u32) -> Vec<u32> {
        (0..n).collect()
    }

    #[test]
    fn deterministic_for_a_seed_and_independent_of_other_columns() {
        let a: Vec<f64> = (0..300).map(|i| (i % 7) as f64).collect();
        let b: Vec<f64> = (0..300).map(|i| (i % 3) as f64 * 0.5).collect();
        let one = resample_means(&[&a], &all(300), 1000, 42, 0);
        let two = resample_means(&[&a, &b], &all(300), 1000, 42, 0);
        assert_eq!(
            one.means[0], two.means[0],
            "adding a column changed the draws"
        );
        assert_eq!(one, resample_means(&[&a], &all(300), 1000, 42, 0));
        assert_ne!(one, resample_means(&[&a], &all(300), 1000, 43, 0));
        assert_ne!(one, resample_means(&[&a], &all(300), 1000, 42, 1));
        assert_eq!(one.means[0].len(), 1000);
    }

    #[test]
    fn a_difference_column_is_the_paired_bootstrap() {
        let a: Vec<f64> = (0..200).map(|i| ((i * 37) % 11) as f64).collect();
        let b: Vec<f64> = a.iter().map(|v| v + 0.25).collect();
        let d: Vec<f64> = a.iter().zip(&b).map(|(x, y)| y - x).collect();
        let r = resample_means(&[&a, &b, &d], &all(200), 500, 5, 9);
        for i in 0..500 {
            let gap = r.means[1][i] - r.means[0][i];
            assert!((gap - r.means[2][i]).abs() < 1e-9);
            // A constant difference resamples to itself.
            assert!((r.means[2][i] - 0.25).abs() < 1e-12);
        }
    }

    #[test]
    fn members_restrict_the_resample() {
        let v: Vec<f64> = (0..100).map(|i| if i < 50 { 1.0 } else { 0.0 }).collect();
        let first_half: Vec<u32> = (0..50).collect();
        let r = resample_means(&[&v], &first_half, 200, 1, 0);
        assert!(r.means[0].iter().all(|&m| m == 1.0));
    }

    #[test]
    fn percentile_interval_matches_numpy_linear_percentiles() {
        // np.percentile(np.arange(1, 11, dtype=float), [2.5, 97.5]) == [1.225, 9.775]
        let mut v: Vec<f64> = (1..=10).rev().map(f64::from).collect();
        let i = Interval::percentile(&mut v, 0.95).unwrap();
        assert!(
            (i.lo - 1.225).abs() < 1e-12 && (i.hi - 9.775).abs() < 1e-12,
            "{i:?}"
        );
        // np.percentile(np.arange(1, 11, dtype=float), [5, 95]) == [1.45, 9.55]
        let i = Interval::percentile(&mut v, 0.9).unwrap();
        assert!(
            (i.lo - 1.45).abs() < 1e-12 && (i.hi - 9.55).abs() < 1e-12,
            "{i:?}"
        );
        assert_eq!(Interval::percentile(&mut [], 0.95), None);
    }

    /// How often the interval at `level` holds the true mean of Bernoulli(0.3) samples.
    fn coverage(trials: u64, n: usize, level: f64) -> f64 {
        // Bernoulli(0.3) samples: the true mean is 0.3.
        let mut hits = 0;
        for t in 0..trials {
            let mut rng = Rng::new(1000 + t, 77);
            let sample: Vec<f64> = (0..n)
                .map(|_| if rng.below(10) < 3 { 1.0 } else { 0.0 })
                .collect();
            let mut r = resample_means(&[&sample], &all(n as u32), 2000, t, 0);
            let i = Interval::percentile(&mut r.means[0], level).unwrap();
            hits += i.contains(0.3) as u32;
        }
        hits as f64 / trials as f64
    }

    #[test]
    fn intervals_cover_the_true_mean_about_as_often_as_their_level() {
        // 200 samples of 150 episodes each: a 95% interval should hold 0.3 in about 95% of
        // them (binomial spread ±3% at 2 sigma, plus the percentile bootstrap's own slight
        // undercoverage at this size).
        let c = coverage(200, 150, 0.95);
        assert!((0.89..=0.99).contains(&c), "coverage {c}");
        let c = coverage(200, 150, 0.5);
        assert!((0.38..=0.62).contains(&c), "coverage {c}");
    }

    #[test]
    fn interval_width_shrinks_like_one_over_root_n() {
        let width = |n: usize| {
            let v: Vec<f64> = (0..n).map(|i| (i % 2) as f64).collect();
            let mut r = resample_means(&[&v], &all(n as u32), 4000, 3, 0);
            let i = Interval::percentile(&mut r.means[0], 0.95).unwrap();
            i.hi - i.lo
        };
        // Mean of a fair coin: sd 0.5/sqrt(n), so a 95% width of about 1.96/sqrt(n).
        for n in [100usize, 400, 1600] {
            let expected = 1.96 / (n as f64).sqrt();
            let w = width(n);
            assert!(
                (w / expected - 1.0).abs() < 0.12,
                "n {n}: {w} vs {expected}"
            );
        }
    }
}
