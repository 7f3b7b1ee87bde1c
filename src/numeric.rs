//! numpy-compatible statistics used by evaluation (token trimming) and depth maps.

/// `numpy.percentile(values, p)` with numpy's default `linear` method, on values that are
/// already sorted ascending. Reproduces numpy's arithmetic: virtual index `(n-1)·p/100`,
/// and its two-sided lerp (`a + (b-a)·g` below g = 0.5, `b - (b-a)·(1-g)` from 0.5 up).
pub fn percentile_sorted(sorted: &[f64], p: f64) -> Option<f64> {
    let n = sorted.len();
    if n == 0 {
        return None;
    }
    let (lo, gamma) = virtual_index(n, p);
    let hi = (lo + 1).min(n - 1);
    Some(lerp(sorted[lo], sorted[hi], gamma))
}

/// The lower rank and the fraction towards the next one, as numpy computes them.
pub fn virtual_index(n: usize, p: f64) -> (usize, f64) {
    let q = p / 100.0;
    let virt = (n as f64 - 1.0) * q;
    let lo = virt.floor().clamp(0.0, (n - 1) as f64);
    (lo as usize, virt - lo)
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

/// Tukey's fences: values inside `[Q1 − 1.5·IQR, Q3 + 1.5·IQR]` (numpy quartiles).
pub fn tukey_keep(values: &[f64]) -> Vec<f64> {
    let mut sorted: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    sorted.sort_by(f64::total_cmp);
    let (Some(q1), Some(q3)) = (
        percentile_sorted(&sorted, 25.0),
        percentile_sorted(&sorted, 75.0),
    ) else {
        return sorted;
    };
    let iqr = q3 - q1;
    let (lo, hi) = (q1 - 1.5 * iqr, q3 + 1.5 * iqr);
    sorted.retain(|&v| v >= lo && v <= hi);
    sorted
}

/// Arithmetic mean, `None` for no values.
pub fn mean(values: &[f64]) -> Option<f64> {
    (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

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
    fn tukey_drops_outliers() {
        // Q1 = 10.75, Q3 = 12.25, IQR 1.5 → fences 8.5 and 14.5.
        let kept = tukey_keep(&[10.0, 11.0, 12.0, 11.0, 12.0, 100.0, 10.0, 13.0]);
        assert_eq!(kept, [10.0, 10.0, 11.0, 11.0, 12.0, 12.0, 13.0]);
        assert_eq!(mean(&[1.0, 2.0]), Some(1.5));
        assert_eq!(mean(&[]), None);
    }
}
