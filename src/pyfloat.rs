//! Python's float rounding, so stored numbers match the reference bit for bit.

/// `round(x, digits)` as Python computes it: the exact binary value rounded half to even at
/// `digits` decimals. Rust's formatter rounds the exact value the same way.
pub fn round(x: f64, digits: usize) -> f64 {
    if !x.is_finite() {
        return x;
    }
    let s = format!("{x:.digits$}");
    let r: f64 = s.parse().unwrap_or(x);
    // Python keeps the sign of a negative value that rounds to zero.
    if r == 0.0 && x.is_sign_negative() {
        -0.0
    } else {
        r
    }
}

/// `round(x, 1)`, used on every time value in the stop scan.
pub fn round1(x: f64) -> f64 {
    round(x, 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounds_half_to_even_on_the_exact_value() {
        // Values checked against CPython 3.11.
        assert_eq!(round(2.675, 2), 2.67); // 2.675 is stored below the half
        assert_eq!(round(0.125, 2), 0.12);
        assert_eq!(round(0.0625, 3), 0.062);
        assert_eq!(round(0.25, 1), 0.2);
        assert_eq!(round(1.0005, 3), 1.0);
        assert_eq!(round(4.56789, 3), 4.568);
        assert_eq!(round1(2.0 + 0.2), 2.2);
        assert_eq!(round1(6.000000000000001), 6.0);
    }
}
