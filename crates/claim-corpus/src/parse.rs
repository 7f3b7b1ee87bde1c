//! Reads a labelled number back from the text, independently of how the generator wrote
//! it, so a label whose span drifted from its value is caught.

use super::formats::Unit;
use super::words;

/// The interval a number's text states in metres: `text` is the labelled span ("0.44",
/// "44", "2 and 3", "1.27-1.49", "half a", "two"), `unit` the unit after it and
/// `bound_above` whether it is an upper (`Some(false)`) or lower bound.
pub fn interval(text: &str, unit: Unit, bound_above: Option<bool>) -> Option<(f64, f64)> {
    let ns = numbers(text)?;
    let f = unit.factor();
    let (lo, hi) = match ns.as_slice() {
        [a] => (a * f, a * f),
        [a, b] => (a * f, b * f),
        _ => return None,
    };
    Some(match bound_above {
        None => (lo, hi),
        Some(false) => (0.0, hi),
        Some(true) => (lo, f64::INFINITY),
    })
}

/// The numbers of a span: one, or the two ends of a range.
fn numbers(text: &str) -> Option<Vec<f64>> {
    let t = text.trim();
    for sep in [" and ", " to "] {
        if let Some((a, b)) = t.split_once(sep) {
            return Some(vec![one(a)?, one(b)?]);
        }
    }
    if let Some((a, b)) = t.split_once(['-', '\u{2013}']) {
        return Some(vec![one(a)?, one(b)?]);
    }
    Some(vec![one(t)?])
}

fn one(t: &str) -> Option<f64> {
    let t = t.trim();
    if t.eq_ignore_ascii_case("half a") || t.eq_ignore_ascii_case("half an") {
        return Some(0.5);
    }
    if t.starts_with(|c: char| c.is_ascii_digit()) {
        return t.parse().ok();
    }
    words::value(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_forms_back() {
        assert_eq!(interval("0.44", Unit::Metre, None), Some((0.44, 0.44)));
        assert_eq!(interval("44", Unit::Centimetre, None), Some((0.44, 0.44)));
        assert_eq!(interval("1.27-1.49", Unit::Metre, None), Some((1.27, 1.49)));
        assert_eq!(
            interval("1.27\u{2013}1.49", Unit::Metre, None),
            Some((1.27, 1.49))
        );
        assert_eq!(interval("2 and 3", Unit::Metre, None), Some((2.0, 3.0)));
        assert_eq!(
            interval("half a", Unit::Metre, Some(false)),
            Some((0.0, 0.5))
        );
        assert_eq!(interval("a", Unit::Metre, Some(false)), Some((0.0, 1.0)));
        assert_eq!(
            interval("five", Unit::Metre, Some(true)),
            Some((5.0, f64::INFINITY))
        );
        assert_eq!(interval("crate", Unit::Metre, None), None);
    }
}
