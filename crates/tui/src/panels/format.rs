//! How the panels write a depth value in a few columns: the matrix's cells and the cited
//! cells the claims mark on it (`matrix.rs`, `claims.rs`) read alike.

/// A value in `w` characters with at least one decimal where any fits: `12.34`/`1.54` in 5,
/// `1.54`/`12.3` in 4, and `.54`/`1.5` in 3 (whole metres only from 10 m up, far beyond any
/// threshold).
pub(crate) fn value_text(v: f32, w: usize) -> String {
    if !v.is_finite() {
        return format!("{:>w$}", "nan");
    }
    let mut forms = vec![format!("{v:.2}")];
    if (0.0..1.0).contains(&v) {
        // `.54`: the leading zero gives way to the second decimal.
        forms.push(format!("{v:.2}")[1..].to_string());
    }
    forms.push(format!("{v:.1}"));
    forms.push(format!("{v:.0}"));
    let s = forms
        .into_iter()
        .find(|f| f.chars().count() <= w)
        .unwrap_or_else(|| format!("{v:.0}"));
    format!("{s:>w$}")
}

#[cfg(test)]
mod tests {
    use super::value_text;

    #[test]
    fn values_keep_a_decimal_at_every_width() {
        // The depth rule's threshold is 1.5 m: 1.49 and 1.54 must not both read "1".
        assert_eq!(value_text(1.49, 5), " 1.49");
        assert_eq!(value_text(0.54, 4), "0.54");
        assert_eq!(value_text(1.54, 4), "1.54");
        assert_eq!(value_text(12.34, 4), "12.3");
        assert_eq!(value_text(12.34, 5), "12.34");
        assert_eq!(value_text(60.0, 4), "60.0");
        assert_eq!(value_text(0.54, 3), ".54");
        assert_eq!(value_text(1.49, 3), "1.5");
        for v in [0.54f32, 0.69, 0.94, 1.49, 3.21, 9.5] {
            for w in 3..=5 {
                let s = value_text(v, w);
                assert!(s.contains('.'), "{v} in {w}: {s:?}");
                assert_eq!(s.chars().count(), w, "{v} in {w}: {s:?}");
            }
        }
    }
}
