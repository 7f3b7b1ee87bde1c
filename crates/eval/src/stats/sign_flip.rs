//! The paired sign-flip permutation test: under "no difference" each episode's difference
//! between two runs is as likely to have either sign, so the observed mean difference is
//! compared with the means of the differences under random sign flips. Unlike a bootstrap
//! p-value it stays honest on a handful of episodes (one episode can never be significant).

use rayon::prelude::*;

use super::rng::Rng;

/// Up to this many differences every sign pattern is enumerated (the p-value is exact).
const EXACT_UP_TO: usize = 12;

/// Sign patterns per piece of parallel work.
const CHUNK: usize = 250;

/// The two-sided p-value of "no difference" for the paired differences `diffs[i]` of the
/// episodes in `members`: the share of sign patterns whose mean is at least as far from 0 as
/// the observed one. Exact for up to 12 episodes; otherwise `(1 + k) / (1 + R)` over
/// `resamples` random patterns (never 0). 1 when every difference is 0 or there is none.
pub fn sign_flip_p(
    diffs: &[f64],
    members: &[u32],
    resamples: usize,
    seed: u64,
    stream: u64,
) -> f64 {
    let d: Vec<f64> = members.iter().map(|&i| diffs[i as usize]).collect();
    let total: f64 = d.iter().sum();
    let scale: f64 = d.iter().map(|x| x.abs()).sum();
    if d.is_empty() || scale == 0.0 {
        return 1.0;
    }
    // Sums equal to the observed one up to rounding count as "as extreme".
    let threshold = total.abs() - 1e-9 * scale;
    let extreme = |s: f64| s.abs() >= threshold;
    if d.len() <= EXACT_UP_TO {
        let patterns = 1u32 << d.len();
        let hits = (0..patterns)
            .filter(|mask| {
                let s: f64 = d
                    .iter()
                    .enumerate()
                    .map(|(i, x)| if mask >> i & 1 == 1 { -x } else { *x })
                    .sum();
                extreme(s)
            })
            .count();
        return hits as f64 / patterns as f64;
    }
    if resamples == 0 {
        return 1.0;
    }
    // Σ sᵢdᵢ = total − 2·Σ_{flipped} dᵢ. The sums over every subset of each block of 8
    // differences are tabulated once, so a sign pattern costs one lookup per 8 episodes
    // (a random byte picks the subset) instead of 8 multiply-adds.
    let blocks = d.len().div_ceil(8);
    let mut table = vec![0.0f64; blocks * 256];
    for (b, block) in d.chunks(8).enumerate() {
        let t = &mut table[b * 256..(b + 1) * 256];
        for mask in 1..256usize {
            let low = mask.trailing_zeros() as usize;
            // Bits past the end of a short last block stand for nothing: adding 0 keeps
            // every real subset equally likely.
            t[mask] = t[mask & (mask - 1)] + block.get(low).copied().unwrap_or(0.0);
        }
    }
    let chunk_seed = Rng::new(seed, stream ^ 0x5167_4e5f_6c69_7066).next_u64();
    let hits: usize = (0..resamples.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let count = CHUNK.min(resamples - c * CHUNK);
            let mut rng = Rng::new(chunk_seed, c as u64);
            let mut hits = 0;
            for _ in 0..count {
                let mut flipped = 0.0;
                let mut word = 0u64;
                for (b, t) in table.chunks_exact(256).enumerate() {
                    if b % 8 == 0 {
                        word = rng.next_u64();
                    }
                    flipped += t[(word >> (8 * (b % 8))) as usize & 0xff];
                }
                hits += extreme(total - 2.0 * flipped) as usize;
            }
            hits
        })
        .sum();
    (1.0 + hits as f64) / (1.0 + resamples as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all(n: usize) -> Vec<u32> {
        (0..n as u32).collect()
    }

    #[test]
    fn small_samples_give_the_exact_share_of_sign_patterns() {
        // One episode: both signs are as extreme, p = 1.
        assert_eq!(sign_flip_p(&[0.7], &all(1), 1000, 0, 0), 1.0);
        // Six positive differences: only all-plus and all-minus are as extreme, 2/64.
        let six = [0.1, 4.1, 0.66, 0.28, 0.65, 0.13];
        assert_eq!(sign_flip_p(&six, &all(6), 1000, 0, 0), 2.0 / 64.0);
        // 1, 2, 3: |sum| ≥ 6 for +++ and ---; 2/8.
        assert_eq!(sign_flip_p(&[1.0, 2.0, 3.0], &all(3), 1000, 0, 0), 0.25);
        // 1, 1, -2: observed 0, every pattern is as extreme.
        assert_eq!(sign_flip_p(&[1.0, 1.0, -2.0], &all(3), 1000, 0, 0), 1.0);
        assert_eq!(sign_flip_p(&[0.0; 5], &all(5), 1000, 0, 0), 1.0);
        assert_eq!(sign_flip_p(&[], &[], 1000, 0, 0), 1.0);
    }

    #[test]
    fn large_samples_separate_a_shift_from_noise() {
        let n = 400;
        let mut rng = Rng::new(9, 9);
        let noise: Vec<f64> = (0..n)
            .map(|_| rng.below(1000) as f64 / 500.0 - 1.0)
            .collect();
        let shifted: Vec<f64> = noise.iter().map(|x| x + 0.3).collect();
        let p_noise = sign_flip_p(&noise, &all(n), 4000, 1, 0);
        let p_shift = sign_flip_p(&shifted, &all(n), 4000, 1, 0);
        assert!(p_noise > 0.05, "{p_noise}");
        assert!(p_shift < 0.001 && p_shift > 0.0, "{p_shift}");
        assert_eq!(p_shift, sign_flip_p(&shifted, &all(n), 4000, 1, 0));
    }

    /// The direct form: every sign drawn bit by bit, in the same order as the tables use.
    fn oracle(d: &[f64], resamples: usize, seed: u64, stream: u64) -> f64 {
        let total: f64 = d.iter().sum();
        let scale: f64 = d.iter().map(|x| x.abs()).sum();
        let threshold = total.abs() - 1e-9 * scale;
        let chunk_seed = Rng::new(seed, stream ^ 0x5167_4e5f_6c69_7066).next_u64();
        let mut hits = 0;
        for c in 0..resamples.div_ceil(CHUNK) {
            let mut rng = Rng::new(chunk_seed, c as u64);
            for _ in 0..CHUNK.min(resamples - c * CHUNK) {
                let mut flipped = 0.0;
                for block in d.chunks(64) {
                    let bits = rng.next_u64();
                    for (i, x) in block.iter().enumerate() {
                        flipped += x * ((bits >> i) & 1) as f64;
                    }
                }
                hits += ((total - 2.0 * flipped).abs() >= threshold) as usize;
            }
        }
        (1.0 + hits as f64) / (1.0 + resamples as f64)
    }

    #[test]
    fn tabulated_subsets_give_the_direct_p_value() {
        for n in [13usize, 64, 101, 300] {
            let mut rng = Rng::new(n as u64, 1);
            let d: Vec<f64> = (0..n)
                .map(|_| rng.below(400) as f64 / 100.0 - 1.5)
                .collect();
            assert_eq!(
                sign_flip_p(&d, &all(n), 3000, 7, 2),
                oracle(&d, 3000, 7, 2),
                "n = {n}"
            );
        }
    }

    #[test]
    fn p_values_under_no_difference_are_roughly_uniform() {
        // 200 noise samples of 40 episodes: about 5% should fall below 0.05.
        let below = (0..200u64)
            .filter(|&t| {
                let mut rng = Rng::new(t, 3);
                let d: Vec<f64> = (0..40).map(|_| rng.below(2001) as f64 - 1000.0).collect();
                sign_flip_p(&d, &all(40), 999, t, 0) < 0.05
            })
            .count();
        assert!((2..=22).contains(&below), "{below} of 200 below 0.05");
    }
}
