//! Number words for whole metres ("four metres"), in both directions.

const NAMES: [&str; 11] = [
    "zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten",
];

/// The word for a whole number up to ten (digits beyond).
pub fn name(n: u32) -> String {
    NAMES
        .get(n as usize)
        .map_or_else(|| n.to_string(), |s| (*s).to_string())
}

/// The number a word names (`a`/`an` is one), if it is one of ours.
pub fn value(word: &str) -> Option<f64> {
    let w = word.to_ascii_lowercase();
    if w == "a" || w == "an" {
        return Some(1.0);
    }
    NAMES.iter().position(|&n| n == w).map(|i| i as f64)
}
