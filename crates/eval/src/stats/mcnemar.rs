//! The exact McNemar test: of the episodes where two runs disagree on success, are the
//! disagreements split more unevenly than a fair coin would split them?

/// The discordant pairs of two runs and the test's two-sided p-value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct McNemar {
    /// Episodes the baseline solved and the other run did not.
    pub(crate) baseline_only: u64,
    /// Episodes the other run solved and the baseline did not.
    pub(crate) other_only: u64,
    /// `min(1, 2·P(X ≤ min(b, c)))` for `X ~ Binomial(b + c, ½)`; 1 with no discordant pair.
    pub p: f64,
}

/// The exact (binomial) McNemar test on the discordant counts `b` and `c`.
pub fn mcnemar_exact(b: u64, c: u64) -> McNemar {
    let n = b + c;
    let k = b.min(c);
    let p = if n == 0 {
        1.0
    } else {
        // Sum C(n, i)/2^n for i ≤ k in log space (n is up to the number of episodes, where
        // 2^n overflows): log C(n, i+1) = log C(n, i) + ln(n − i) − ln(i + 1).
        let ln2n = n as f64 * std::f64::consts::LN_2;
        let mut log_c = 0.0f64;
        let mut terms = Vec::with_capacity(k as usize + 1);
        for i in 0..=k {
            terms.push(log_c - ln2n);
            log_c += ((n - i) as f64).ln() - ((i + 1) as f64).ln();
        }
        let top = terms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let tail = top.exp() * terms.iter().map(|t| (t - top).exp()).sum::<f64>();
        (2.0 * tail).min(1.0)
    };
    McNemar {
        baseline_only: b,
        other_only: c,
        p,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * b.max(1e-300)
    }

    #[test]
    fn small_tables_give_the_exact_binomial_values() {
        // Worked by hand: P(X ≤ k) for X ~ Bin(n, ½) is (Σ_{i≤k} C(n,i)) / 2^n, doubled.
        // b=0, c=10: 2·1/1024.
        assert!(close(mcnemar_exact(0, 10).p, 2.0 / 1024.0));
        // b=1, c=5: 2·(1 + 6)/64 = 14/64.
        assert!(close(mcnemar_exact(1, 5).p, 14.0 / 64.0));
        // b=2, c=8 (and its mirror): 2·(1 + 10 + 45)/1024 = 112/1024.
        assert!(close(mcnemar_exact(2, 8).p, 112.0 / 1024.0));
        assert!(close(mcnemar_exact(8, 2).p, 112.0 / 1024.0));
        // b=3, c=12: 2·(1 + 15 + 105 + 455)/32768 = 1152/32768.
        assert!(close(mcnemar_exact(3, 12).p, 1152.0 / 32768.0));
        // b=4, c=5: the tail passes one half, so the doubled value is capped at 1.
        assert_eq!(mcnemar_exact(4, 5).p, 1.0);
        assert_eq!(mcnemar_exact(0, 0).p, 1.0);
        // b=0, c=1: 2·½ = 1.
        assert_eq!(mcnemar_exact(0, 1).p, 1.0);
    }

    #[test]
    fn large_tables_stay_finite_and_monotone() {
        // 2^2000 overflows f64; the log-space sum must not.
        let p = mcnemar_exact(900, 1100).p;
        assert!(p > 0.0 && p < 1e-4, "{p}");
        let mut last = 0.0;
        for b in 0..=500u64 {
            let p = mcnemar_exact(b, 1000 - b).p;
            assert!(p >= last, "p fell from {last} to {p} at b = {b}");
            last = p;
        }
        assert!(close(mcnemar_exact(500, 500).p, 1.0));
    }
}
