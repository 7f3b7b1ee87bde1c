//! Random order from the corpus's own stream (the synthetic scenes' SplitMix64), so a seed
//! gives the same corpus on any machine.

use agrivln_synth::rng::Rng;

/// Fisher-Yates.
pub fn shuffle<T>(items: &mut [T], rng: &mut Rng) {
    for i in (1..items.len()).rev() {
        let j = rng.int(0, i as u32) as usize;
        items.swap(i, j);
    }
}
