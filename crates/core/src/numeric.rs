//! numpy-compatible statistics used by evaluation (token trimming) and depth maps.

/// The two ranks percentile `p` of `n > 0` sorted values falls between, and the lerp weight
/// (numpy's float64 virtual index `(n-1)·p/100`, clamped to the ends).
fn rank_pair(n: usize, p: f64) -> (usize, usize, f64) {
    let virt = (n as f64 - 1.0) * (p / 100.0);
    if virt >= (n - 1) as f64 {
        (n - 1, n - 1, 0.0)
    } else if virt < 0.0 {
        (0, 0, 0.0)
    } else {
        let lo = virt.floor();
        (lo as usize, lo as usize + 1, virt - lo)
    }
}

/// numpy's `_lerp`.
pub fn lerp(a: f64, b: f64, t: f64) -> f64 {
    let diff = b - a;
    if t >= 0.5 {
        b - diff * (1.0 - t)
    } else {
        a + diff * t
    }
}

/// Bucket width of the percentile histogram, in bits of the order key.
const BUCKET_SHIFT: u32 = 16;

/// Below this many values one thread does the passes (splitting costs more than it saves).
const PARALLEL_MIN: usize = 1 << 16;

/// The histogram of order keys of the finite values, with their count, min and max.
fn histogram(values: &[f32]) -> (Vec<u32>, usize, f32, f32) {
    if values.len() >= PARALLEL_MIN {
        let (a, b) = values.split_at(values.len() / 2);
        let ((mut h, n, lo, hi), (h2, n2, lo2, hi2)) =
            rayon::join(|| histogram(a), || histogram(b));
        h.iter_mut().zip(&h2).for_each(|(x, y)| *x += y);
        return (h, n + n2, lo.min(lo2), hi.max(hi2));
    }
    let mut hist = vec![0u32; 1 << (32 - BUCKET_SHIFT)];
    let (mut n, mut lo, mut hi) = (0usize, f32::INFINITY, f32::NEG_INFINITY);
    for &v in values {
        if v.is_finite() {
            hist[(order_key(v) >> BUCKET_SHIFT) as usize] += 1;
            n += 1;
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    (hist, n, lo, hi)
}

/// The finite values falling in each of the `wanted` buckets.
fn gather(values: &[f32], wanted: &[usize]) -> Vec<Vec<f32>> {
    if values.len() >= PARALLEL_MIN {
        let (a, b) = values.split_at(values.len() / 2);
        let (mut m, m2) = rayon::join(|| gather(a, wanted), || gather(b, wanted));
        m.iter_mut().zip(m2).for_each(|(x, y)| x.extend(y));
        return m;
    }
    let mut members: Vec<Vec<f32>> = vec![Vec::new(); wanted.len()];
    for &v in values {
        if v.is_finite() {
            let b = (order_key(v) >> BUCKET_SHIFT) as usize;
            if let Some(i) = wanted.iter().position(|&w| w == b) {
                members[i].push(v);
            }
        }
    }
    members
}

/// `numpy.percentile` of the finite values of `values` for each `p` in `ps` (float32
/// arithmetic as numpy: ranks from the float64 virtual index `(n-1)·p/100`, its two-sided
/// lerp with the weight cast to float32), with the minimum and maximum of the finite values.
/// No copy, no sort: a 65 536-bucket histogram of order-preserving keys finds the bucket of
/// each needed rank and only that bucket's values are selected from (two passes over the
/// data, split over two threads for large arrays). Non-finite values are ignored.
pub fn percentiles_and_extremes_f32(values: &[f32], ps: &[f64]) -> Option<(Vec<f32>, f32, f32)> {
    let (hist, n, min, max) = histogram(values);
    if n == 0 {
        return None;
    }
    // The ranks each percentile needs (lower and upper neighbour) and the lerp weight.
    let plan: Vec<(usize, usize, f64)> = ps.iter().map(|&p| rank_pair(n, p)).collect();
    let mut ranks: Vec<usize> = plan.iter().flat_map(|&(a, b, _)| [a, b]).collect();
    ranks.sort_unstable();
    ranks.dedup();
    // Bucket and offset within the bucket of every needed rank.
    let mut located: Vec<(usize, usize, usize)> = Vec::with_capacity(ranks.len()); // (rank, bucket, offset)
    let (mut bucket, mut below) = (0usize, 0usize);
    for &r in &ranks {
        while below + hist[bucket] as usize <= r {
            below += hist[bucket] as usize;
            bucket += 1;
        }
        located.push((r, bucket, r - below));
    }
    let mut wanted: Vec<usize> = located.iter().map(|l| l.1).collect();
    wanted.dedup();
    let mut members = gather(values, &wanted);
    // Selecting reorders a bucket, which leaves later selections in it correct.
    let mut value_of = |r: usize| -> f32 {
        let &(_, b, off) = located.iter().find(|l| l.0 == r).expect("rank located");
        let i = wanted
            .iter()
            .position(|&w| w == b)
            .expect("bucket gathered");
        *members[i].select_nth_unstable_by(off, f32::total_cmp).1
    };
    let p = plan
        .iter()
        .map(|&(lo, hi, g)| {
            let a = value_of(lo);
            let b = if hi == lo { a } else { value_of(hi) };
            lerp_f32(a, b, g)
        })
        .collect();
    Some((p, min, max))
}

/// Maps a finite f32 to a u32 with the same order (`f32::total_cmp`'s order).
fn order_key(v: f32) -> u32 {
    let bits = v.to_bits();
    if bits >> 31 == 1 {
        !bits
    } else {
        bits | 0x8000_0000
    }
}

/// numpy's `_lerp` on float32 operands with a Python-float weight: `a + (b-a)·t` below 0.5,
/// `b - (b-a)·(1-t)` from 0.5 up, where `1-t` is computed in float64 before the cast.
pub(crate) fn lerp_f32(a: f32, b: f32, t: f64) -> f32 {
    let diff = b - a;
    if t >= 0.5 {
        b - diff * ((1.0 - t) as f32)
    } else {
        a + diff * (t as f32)
    }
}

/// The mean of the finite values inside Tukey's fences `[Q1 − 1.5·IQR, Q3 + 1.5·IQR]`
/// (numpy quartiles), `None` when there are none. The quartiles come from selections, not
/// a sort (the evaluator pools every step's token counts, ~100 000 values per split), so
/// `values` is reordered, and the kept values are summed in that order: for whole numbers
/// such as token counts every order gives the same sum.
pub fn tukey_mean(values: &mut Vec<f64>) -> Option<f64> {
    values.retain(|v| v.is_finite());
    let n = values.len();
    if n == 0 {
        return None;
    }
    let (q1, q3) = (
        percentile_by_selection(values, 25.0),
        percentile_by_selection(values, 75.0),
    );
    let iqr = q3 - q1;
    let (lo, hi) = (q1 - 1.5 * iqr, q3 + 1.5 * iqr);
    let (sum, kept) = values
        .iter()
        .filter(|&&v| v >= lo && v <= hi)
        .fold((0.0, 0usize), |(s, k), &v| (s + v, k + 1));
    (kept > 0).then(|| sum / kept as f64)
}

/// `numpy.percentile(values, p)` (default `linear` method, float64) of non-empty `values`,
/// found by two selections instead of a sort; `values` is reordered.
pub fn percentile_by_selection(values: &mut [f64], p: f64) -> f64 {
    let (lo, hi, gamma) = rank_pair(values.len(), p);
    let mut rank = |k: usize| *values.select_nth_unstable_by(k, f64::total_cmp).1;
    let a = rank(lo);
    // After selecting rank `lo`, rank `lo + 1` is the least of what lies above it.
    let b = if hi == lo {
        a
    } else {
        values[lo + 1..]
            .iter()
            .copied()
            .min_by(f64::total_cmp)
            .unwrap_or(a)
    };
    lerp(a, b, gamma)
}

/// Arithmetic mean, `None` for no values.
pub fn mean(values: &[f64]) -> Option<f64> {
    (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    // Oracles: the straightforward forms the fast paths are checked against.

    /// `numpy.percentile(values, p)` with numpy's default `linear` method, on values that are
    /// already sorted ascending. Reproduces numpy's arithmetic: virtual index `(n-1)·p/100`,
    /// and its two-sided lerp (`a + (b-a)·g` below g = 0.5, `b - (b-a)·(1-g)` from 0.5 up).
    fn percentile_sorted(sorted: &[f64], p: f64) -> Option<f64> {
        let n = sorted.len();
        if n == 0 {
            return None;
        }
        let (lo, hi, gamma) = rank_pair(n, p);
        Some(lerp(sorted[lo], sorted[hi], gamma))
    }

    /// `numpy.percentile(a, p)` for each `p` in `ps` (ascending), for a float32 array and
    /// Python-number percentiles, computed exactly as numpy does: ranks from the float64 virtual
    /// index `(n-1)·p/100`, then numpy's two-sided lerp in float32 (weak scalar promotion casts
    /// the weight to float32). `values` must be finite; they are reordered: successive
    /// `select_nth_unstable` calls on shrinking slices replace a full sort (about 4× faster).
    fn percentiles_f32_select(values: &mut [f32], ps: &[f64]) -> Option<Vec<f32>> {
        let n = values.len();
        if n == 0 {
            return None;
        }
        debug_assert!(ps.windows(2).all(|w| w[0] <= w[1]), "percentiles ascending");
        let mut out = Vec::with_capacity(ps.len());
        // Everything before `done` is ≤ everything from `done` on (select partitions).
        let mut done = 0;
        for &p in ps {
            let (lo, hi, gamma) = rank_pair(n, p);
            let a = rank_value(values, &mut done, lo);
            let b = if hi == lo {
                a
            } else {
                // The next rank is the smallest value above `lo`.
                values[lo + 1..]
                    .iter()
                    .copied()
                    .min_by(f32::total_cmp)
                    .unwrap_or(a)
            };
            out.push(lerp_f32(a, b, gamma));
        }
        Some(out)
    }

    /// `numpy.percentile` of the finite values of `values` for each `p` in `ps`, with the same
    /// float32 arithmetic as `percentiles_f32_select`, without copying or reordering: a
    /// 65 536-bucket histogram of order-preserving keys finds the bucket of each needed rank, and
    /// only that bucket's values are selected from (two passes over the data instead of a
    /// partial sort). Non-finite values are ignored. Gives exactly the select version's results.
    fn percentiles_f32_finite(values: &[f32], ps: &[f64]) -> Option<Vec<f32>> {
        percentiles_and_extremes_f32(values, ps).map(|(p, _, _)| p)
    }

    /// The value of rank `k`, selecting only within the part not yet partitioned.
    fn rank_value(values: &mut [f32], done: &mut usize, k: usize) -> f32 {
        let start = (*done).min(k);
        let (_, v, _) = values[start..].select_nth_unstable_by(k - start, f32::total_cmp);
        let v = *v;
        *done = k + 1;
        v
    }

    #[test]
    fn percentiles_match_numpy() {
        // numpy.percentile([1, 2, 3, 4], [0, 25, 50, 99, 100]) == [1, 1.75, 2.5, 3.97, 4]
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(percentile_sorted(&v, 0.0), Some(1.0));
        assert_eq!(percentile_sorted(&v, 25.0), Some(1.75));
        assert_eq!(percentile_sorted(&v, 50.0), Some(2.5));
        assert!((percentile_sorted(&v, 99.0).unwrap() - 3.97).abs() < 1e-12);
        assert_eq!(percentile_sorted(&v, 100.0), Some(4.0));
        assert_eq!(percentile_sorted(&[7.0], 1.0), Some(7.0));
        assert_eq!(percentile_sorted(&[], 50.0), None);
    }

    #[test]
    fn f32_percentiles_match_numpy() {
        // numpy.percentile(np.float32([4, 1, 3, 2]), 1) == 1.03, (…, 99) == 3.97 (float32),
        // worked out by hand: virtual index 3·0.01 = 0.03 → 1 + (2-1)·0.03.
        let mut v = [4.0f32, 1.0, 3.0, 2.0];
        let p = percentiles_f32_select(&mut v, &[1.0, 50.0, 99.0]).unwrap();
        assert_eq!(p, [1.0 + 0.03f32, 2.5, 4.0 - 0.03f32]);
        // Ten values 0..9: p1 → index 0.09 → 0.09; p99 → 8.91 → 9 - 1·(1-0.91).
        let mut v: Vec<f32> = (0..10).rev().map(|i| i as f32).collect();
        let p = percentiles_f32_select(&mut v, &[1.0, 99.0]).unwrap();
        assert_eq!(p[0], 0.09f64 as f32);
        assert_eq!(p[1], 9.0 - ((1.0 - (9.0f64 * 0.99 - 8.0)) as f32));
        assert_eq!(
            percentiles_f32_select(&mut [5.0], &[1.0, 99.0]),
            Some(vec![5.0, 5.0])
        );
        assert_eq!(percentiles_f32_select(&mut [], &[1.0]), None);
    }

    #[test]
    fn histogram_percentiles_equal_select_percentiles() {
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for n in [1usize, 2, 3, 10, 101, 5000, 230_400] {
            for spread in [1e-6f32, 1.0, 80.0, 1e6] {
                let v: Vec<f32> = (0..n)
                    .map(|_| ((next() >> 40) as f32 / (1u64 << 24) as f32 - 0.3) * spread)
                    .collect();
                let ps = [0.0, 1.0, 50.0, 99.0, 100.0];
                let mut sel = v.clone();
                assert_eq!(
                    percentiles_f32_finite(&v, &ps),
                    percentiles_f32_select(&mut sel, &ps),
                    "n={n} spread={spread}"
                );
                let (_, lo, hi) = percentiles_and_extremes_f32(&v, &ps).unwrap();
                let min = v.iter().copied().fold(f32::INFINITY, f32::min);
                let max = v.iter().copied().fold(f32::NEG_INFINITY, f32::max);
                assert_eq!((lo, hi), (min, max), "n={n} spread={spread}");
            }
        }
        // Many equal values and a NaN / inf that are ignored.
        let mut v = vec![2.5f32; 1000];
        v.extend([1.0, 7.0, f32::NAN, f32::INFINITY]);
        assert_eq!(
            percentiles_f32_finite(&v, &[1.0, 99.0]),
            Some(vec![2.5, 2.5])
        );
        assert_eq!(percentiles_f32_finite(&[f32::NAN], &[1.0]), None);
    }

    #[test]
    fn tukey_drops_outliers() {
        // Q1 = 10.75, Q3 = 12.25, IQR 1.5 → fences 8.5 and 14.5.
        let mut v = vec![10.0, 11.0, 12.0, 11.0, 12.0, 100.0, 10.0, 13.0, f64::NAN];
        assert_eq!(tukey_mean(&mut v), Some(79.0 / 7.0));
        assert_eq!(tukey_mean(&mut vec![5.0]), Some(5.0));
        assert_eq!(tukey_mean(&mut vec![f64::INFINITY]), None);
        assert_eq!(tukey_mean(&mut Vec::new()), None);
        // Against a sort, on token-like counts with outliers.
        let mut state = 7u64;
        let mut counts: Vec<f64> = (0..5000)
            .map(|_| {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let c = 1200 + (state >> 33) % 300;
                (if state % 97 == 0 { c * 20 } else { c }) as f64
            })
            .collect();
        let mut sorted = counts.clone();
        sorted.sort_by(f64::total_cmp);
        let (q1, q3) = (
            percentile_sorted(&sorted, 25.0).unwrap(),
            percentile_sorted(&sorted, 75.0).unwrap(),
        );
        let kept: Vec<f64> = sorted
            .into_iter()
            .filter(|&v| v >= q1 - 1.5 * (q3 - q1) && v <= q3 + 1.5 * (q3 - q1))
            .collect();
        assert!(kept.len() < 5000);
        assert_eq!(tukey_mean(&mut counts), mean(&kept));
        assert_eq!(mean(&[1.0, 2.0]), Some(1.5));
        assert_eq!(mean(&[]), None);
    }
}
