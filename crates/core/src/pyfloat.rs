//! Python's float rounding, so stored numbers match the reference bit for bit.

/// `round(x, digits)` as Python computes it: the exact binary value rounded half to even at
/// `digits` decimals. Rust's formatter rounds the exact value the same way.
pub fn round(x: f64, digits: usize) -> f64 {
    if !x.is_finite() {
        return x;
    }
    let r = round_fast(x, digits).unwrap_or_else(|| round_exact(x, digits));
    // Python keeps the sign of a negative value that rounds to zero.
    if r == 0.0 && x.is_sign_negative() {
        -0.0
    } else {
        r
    }
}

/// `round` without formatting, for values that are not close to a tie (nearly all of them:
/// the evaluator rounds every time value it compares). `y = x·10^d` is off the exact
/// product by at most 2⁻²³ while |y| < 2³⁰, so when its fraction is farther than 10⁻⁶ from
/// ½ the exact value rounds to the same integer `k`; and `k / 10^d`, both exact, divides to
/// the double nearest `k·10⁻ᵈ`, which is what Python's round returns.
#[inline]
fn round_fast(x: f64, digits: usize) -> Option<f64> {
    const POW10: [f64; 10] = [1.0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9];
    let p = *POW10.get(digits)?;
    let y = x * p;
    if y.abs() >= (1u64 << 30) as f64 {
        return None;
    }
    let floor = y.floor();
    let frac = y - floor;
    if (frac - 0.5).abs() <= 1e-6 {
        return None;
    }
    let k = if frac < 0.5 { floor } else { floor + 1.0 };
    Some(k / p)
}

/// `round` through Rust's formatter, which rounds the exact binary value half to even.
fn round_exact(x: f64, digits: usize) -> f64 {
    let s = format!("{x:.digits$}");
    s.parse().unwrap_or(x)
}

/// `round(x, 1)`, used on every time value in the stop scan.
pub fn round1(x: f64) -> f64 {
    round(x, 1)
}

/// `repr(x)` as Python prints a float (and `json.dumps` writes it): the shortest digits that
/// round-trip, fixed notation for decimal exponents -4 ..= 15, scientific (`1e-05`, `1.5e+16`)
/// outside; `3.0` keeps its `.0`; NaN and infinities as `json.dumps` spells them.
pub fn repr(x: f64) -> String {
    if x.is_nan() {
        return "NaN".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "Infinity" } else { "-Infinity" }.into();
    }
    // Rust's `{:e}` gives the same shortest round-trip digits as Python's repr.
    let sci = format!("{x:e}");
    let (mantissa, exp) = sci.split_once('e').expect("`{:e}` always has an exponent");
    let exp: i32 = exp.parse().expect("`{:e}` exponent is an integer");
    let (sign, mantissa) = match mantissa.strip_prefix('-') {
        Some(m) => ("-", m),
        None => ("", mantissa),
    };
    let digits: String = mantissa.chars().filter(|c| *c != '.').collect();
    if !(-4..16).contains(&exp) {
        let (first, rest) = digits.split_at(1);
        let frac = if rest.is_empty() {
            String::new()
        } else {
            format!(".{rest}")
        };
        let esign = if exp < 0 { '-' } else { '+' };
        return format!("{sign}{first}{frac}e{esign}{:02}", exp.abs());
    }
    let point = exp + 1; // digits before the decimal point
    let body = if point <= 0 {
        format!("0.{}{digits}", "0".repeat((-point) as usize))
    } else if (point as usize) >= digits.len() {
        format!("{digits}{}.0", "0".repeat(point as usize - digits.len()))
    } else {
        let (int, frac) = digits.split_at(point as usize);
        format!("{int}.{frac}")
    };
    format!("{sign}{body}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repr_matches_python() {
        // Values printed by CPython 3.11 (`repr`, `json.dumps`).
        let cases = [
            (3.0, "3.0"),
            (0.1, "0.1"),
            (2.67, "2.67"),
            (-0.0, "-0.0"),
            (0.0, "0.0"),
            (12.5, "12.5"),
            (123456.78, "123456.78"),
            (0.0001, "0.0001"),
            (0.00001, "1e-05"),
            (1.5e-7, "1.5e-07"),
            (1e15, "1000000000000000.0"),
            (1e16, "1e+16"),
            (-2.5e22, "-2.5e+22"),
            (f64::NAN, "NaN"),
            (f64::INFINITY, "Infinity"),
            (f64::NEG_INFINITY, "-Infinity"),
        ];
        for (x, want) in cases {
            assert_eq!(repr(x), want, "{x:e}");
        }
    }

    #[test]
    fn rounds_half_to_even_on_the_exact_value() {
        // Values checked against CPython 3.11.
        assert_eq!(round(2.675, 2), 2.67); // 2.675 is stored below the half
        assert_eq!(round(0.125, 2), 0.12);
        assert_eq!(round(0.0625, 3), 0.062);
        assert_eq!(round(0.25, 1), 0.2);
        assert_eq!(round(1.0005, 3), 1.0);
        assert_eq!(round(1.23456, 3), 1.235);
        assert_eq!(round1(2.0 + 0.2), 2.2);
        assert_eq!(round1(6.000000000000001), 6.0);
        assert_eq!(round(-0.04, 1).to_bits(), (-0.0f64).to_bits());
    }

    #[test]
    fn the_fast_path_agrees_with_formatting() {
        // Times as the stop scan makes them, NE-like values, ties and near-ties, negatives.
        let mut xs: Vec<f64> = Vec::new();
        let mut t = 2.0;
        for _ in 0..2000 {
            xs.extend([t, t - 4.0, t * 1.3, t / 7.0, -t, t + 0.05, t - 0.05]);
            t = round1(t + 0.2);
        }
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        for _ in 0..200_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let u = (state >> 11) as f64 / (1u64 << 53) as f64;
            xs.push((u - 0.3) * 10f64.powi((state % 9) as i32 - 3));
        }
        for &x in &xs {
            for digits in [0, 1, 2, 3, 6] {
                let slow = round_exact(x, digits);
                let slow = if slow == 0.0 && x.is_sign_negative() {
                    -0.0
                } else {
                    slow
                };
                assert_eq!(
                    round(x, digits).to_bits(),
                    slow.to_bits(),
                    "round({x:e}, {digits})"
                );
            }
        }
    }
}
