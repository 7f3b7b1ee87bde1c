//! The resampler's random numbers: xoshiro256++ seeded through SplitMix64 (the generators'
//! published reference algorithms), so a seed means the same draws everywhere.

/// A xoshiro256++ generator.
#[derive(Debug, Clone)]
pub struct Rng {
    s: [u64; 4],
    /// A second 32-bit draw left over from the last 64-bit output.
    spare: Option<u32>,
}

fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Rng {
    /// A generator for one independent stream: `seed` is the user's, `stream` tells apart
    /// the pieces of work (a split, a chunk of resamples) so each gets its own draws whatever
    /// order or thread they run on.
    pub fn new(seed: u64, stream: u64) -> Rng {
        let mut key = stream.wrapping_mul(0xD1B5_4A32_D192_ED03);
        let mut st = seed ^ splitmix64(&mut key);
        let s = [
            splitmix64(&mut st),
            splitmix64(&mut st),
            splitmix64(&mut st),
            splitmix64(&mut st),
        ];
        Rng { s, spare: None }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    fn next_u32(&mut self) -> u32 {
        if let Some(v) = self.spare.take() {
            return v;
        }
        let x = self.next_u64();
        self.spare = Some((x >> 32) as u32);
        x as u32
    }

    /// A uniform integer in `0..n` (`n > 0`), without modulo bias (Lemire's multiply and
    /// reject): each index of a resample is equally likely.
    pub fn below(&mut self, n: u32) -> u32 {
        debug_assert!(n > 0);
        let mut m = self.next_u32() as u64 * n as u64;
        if (m as u32) < n {
            let threshold = n.wrapping_neg() % n;
            while (m as u32) < threshold {
                m = self.next_u32() as u64 * n as u64;
            }
        }
        (m >> 32) as u32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xoshiro_matches_the_reference_sequence() {
        // State 1, 2, 3, 4: the first outputs of xoshiro256++ as its published definition
        // gives them (worked out independently in Python integers, not with this code).
        let mut r = Rng {
            s: [1, 2, 3, 4],
            spare: None,
        };
        assert_eq!(r.next_u64(), 41_943_041);
        assert_eq!(r.next_u64(), 58_720_359);
        assert_eq!(r.next_u64(), 3_588_806_011_781_223);
    }

    #[test]
    fn same_seed_and_stream_same_draws_and_streams_differ() {
        let draw = |seed, stream| {
            let mut r = Rng::new(seed, stream);
            (0..8).map(|_| r.below(1560)).collect::<Vec<_>>()
        };
        assert_eq!(draw(7, 3), draw(7, 3));
        assert_ne!(draw(7, 3), draw(7, 4));
        assert_ne!(draw(7, 3), draw(8, 3));
    }

    #[test]
    fn below_is_uniform_and_in_range() {
        let mut r = Rng::new(1, 0);
        let n = 6u32;
        let mut counts = [0u32; 6];
        let draws = 600_000;
        for _ in 0..draws {
            let v = r.below(n);
            assert!(v < n);
            counts[v as usize] += 1;
        }
        // Each face within 1% of 100 000 (about 8 standard deviations).
        for c in counts {
            assert!((99_000..=101_000).contains(&c), "{counts:?}");
        }
        assert_eq!(r.below(1), 0);
    }
}
