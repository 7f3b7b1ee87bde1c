//! A labelled corpus of depth-claim thoughts, and the scorer that grades the
//! misalignment finder (`agrivln_claims::analyse`) on it.
//!
//! The corpus is written, not collected: a fixed set of synthetic frames with distractors
//! ([`frames`]) and phrasing families ([`family`], data/families.toml) that say what real
//! vision-language models say about depth, in five styles. Each thought is one family
//! filled from one frame ([`generate`]), so every number in it is labelled: a depth claim
//! with the object it names, the object its value really came from and whether the two
//! agree ([`label`]), or a number that is no depth claim at all. [`check`] holds the labels
//! to the frames; [`score`] runs the finder and counts what it found, and [`report`] prints
//! the counts.
//!
//! Everything is a pure function of the seed: [`REGRESSION_SEED`] gives the corpus the
//! tests hold the finder to, any other seed a held-out draw of frames and fillers.

pub mod check;
pub mod choose;
pub mod draw;
pub mod family;
pub mod formats;
pub mod frames;
pub mod generate;
pub mod label;
pub mod margin;
pub mod objects;
pub mod parse;
pub mod rank;
pub mod regions;
pub mod report;
pub mod score;
pub mod show;
pub mod shuffle;
pub mod template;
pub mod words;
pub mod writer;

use agrivln_synth::rng::Rng;

pub use family::{Family, Style};
pub use frames::Frame;
pub use label::{ClaimLabel, NonClaim, Thought, Truth};
pub use score::{Counts, Scores, score};

/// The seed of the regression corpus.
pub const REGRESSION_SEED: u64 = 1;

/// A generated corpus.
#[derive(Debug, Clone)]
pub struct Corpus {
    pub seed: u64,
    pub frames: Vec<Frame>,
    pub families: Vec<Family>,
    pub thoughts: Vec<Thought>,
}

impl Corpus {
    /// Generates the corpus of `seed` with the built-in families.
    pub fn generate(seed: u64) -> Result<Corpus, String> {
        Corpus::with_families(seed, family::builtin()?)
    }

    /// Generates the corpus of `seed` with the given families.
    pub fn with_families(seed: u64, families: Vec<Family>) -> Result<Corpus, String> {
        let frames = frames::render(seed)?;
        let mut thoughts = Vec::new();
        for (fi, frame) in frames.iter().enumerate() {
            for (k, fam) in families.iter().enumerate() {
                for v in 0..generate::variants(fam) {
                    let mut rng = Rng::new(stream(seed, fi, k, v));
                    if let Some(t) = generate::thought(frame, fi, fam, v, &mut rng) {
                        thoughts.push(t);
                    }
                }
            }
        }
        Ok(Corpus {
            seed,
            frames,
            families,
            thoughts,
        })
    }

    /// The family of a thought.
    pub fn family(&self, name: &str) -> Option<&Family> {
        self.families.iter().find(|f| f.name == name)
    }

    /// The styles the corpus uses.
    pub fn styles(&self) -> Vec<Style> {
        let mut s: Vec<Style> = self.families.iter().map(|f| f.style).collect();
        s.sort();
        s.dedup();
        s
    }
}

/// A seed for one thought's draws: a change to one family or frame leaves the others'
/// thoughts as they were.
fn stream(seed: u64, frame: usize, family: usize, variant: usize) -> u64 {
    let mut r = Rng::new(seed);
    let mut h = r.next_u64();
    for x in [frame, family, variant] {
        h = Rng::new(h ^ x as u64).next_u64();
    }
    h
}
