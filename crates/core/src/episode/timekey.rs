//! Time keys `a'b`: whole seconds and tenths, the unit of time in every A2A file.

use std::fmt;
use std::str::FromStr;

/// Seconds between two steps.
pub const STEP_SECONDS: f64 = 0.2;

/// The latest time, in seconds, a label may give (one hour). A2A episodes last well under a
/// minute; the bound keeps a mistyped `1e9` from asking for a billion frames, steps and log
/// entries. Label validation, the step list and docs/commands.md's `agrivln check` all use it.
pub const MAX_SECONDS: f64 = 3600.0;

/// A time key such as `12'4` (12.4 s), stored as whole tenths of a second.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TimeKey {
    tenths: u32,
}

impl TimeKey {
    /// The key `0'0`.
    pub const ZERO: TimeKey = TimeKey { tenths: 0 };

    /// The key for a number of tenths of a second.
    pub fn from_tenths(tenths: u32) -> Self {
        TimeKey { tenths }
    }

    /// The key of step `i` (steps are 0.2 s apart), or `None` past the largest key.
    pub(crate) fn checked_from_step(i: usize) -> Option<Self> {
        let tenths = u32::try_from(i).ok()?.checked_mul(2)?;
        Some(TimeKey { tenths })
    }

    /// The key of step `i` (steps are 0.2 s apart). Never wraps: past the largest key it
    /// stays at the largest key. Step lists are bounded by [`MAX_SECONDS`], far below it.
    pub fn from_step(i: usize) -> Self {
        Self::checked_from_step(i).unwrap_or(TimeKey { tenths: u32::MAX })
    }

    /// Whole tenths of a second.
    pub fn tenths(self) -> u32 {
        self.tenths
    }

    /// Step index when the key lies on the 0.2 s grid.
    pub fn step(self) -> Option<usize> {
        (self.tenths % 2 == 0).then_some((self.tenths / 2) as usize)
    }

    /// Whole seconds `a`.
    pub(crate) fn secs_part(self) -> u32 {
        self.tenths / 10
    }

    /// Tenths digit `b`.
    pub(crate) fn tenths_part(self) -> u32 {
        self.tenths % 10
    }

    /// The value in seconds, computed as the reference does (`int(a) + int(b) / 10`), so
    /// comparisons with other floats give the reference's answers bit for bit.
    pub fn seconds(self) -> f64 {
        self.secs_part() as f64 + self.tenths_part() as f64 / 10.0
    }

    /// The key after this one on the step grid, or `None` past the largest key.
    pub(crate) fn checked_next_step(self) -> Option<Self> {
        Some(TimeKey {
            tenths: self.tenths.checked_add(2)?,
        })
    }

    /// The key after this one on the step grid. Never wraps: the largest key is followed by
    /// itself (see [`TimeKey::from_step`]).
    pub fn next_step(self) -> Self {
        self.checked_next_step().unwrap_or(self)
    }

    /// The frame file name for this key, `frame_{a}'{b}.jpg`.
    pub fn frame_name(self) -> String {
        format!("frame_{self}.jpg")
    }
}

impl fmt::Display for TimeKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}'{}", self.secs_part(), self.tenths_part())
    }
}

/// Why a string is not a time key.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "{0:?} is not a time key: expected whole seconds, an apostrophe and one tenths digit, like 12'4"
)]
pub struct BadTimeKey(pub String);

impl FromStr for TimeKey {
    type Err = BadTimeKey;
    /// Strict: digits without leading zeros, `'`, one digit. This is what the reference writes.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || BadTimeKey(s.to_string());
        let (a, b) = s.split_once('\'').ok_or_else(bad)?;
        let digits = |x: &str| !x.is_empty() && x.bytes().all(|c| c.is_ascii_digit());
        if !digits(a) || !digits(b) || b.len() != 1 || (a.len() > 1 && a.starts_with('0')) {
            return Err(bad());
        }
        let secs: u32 = a.parse().map_err(|_| bad())?;
        let tenths = secs
            .checked_mul(10)
            .and_then(|x| x.checked_add(b.parse::<u32>().ok()?))
            .ok_or_else(bad)?;
        Ok(TimeKey { tenths })
    }
}

/// The value in seconds of a time string as the reference computes it
/// (`minutes, tenths = s.split("'")`; `int(minutes) + int(tenths) / 10`), which also accepts
/// strings the strict parser refuses (`01'0`, `1'12`, `١'٢`, ` 3'4 `), reading each half as
/// Python's `int()` does (see [`py_int`]). `None` where the reference would raise.
pub fn reference_seconds(s: &str) -> Option<f64> {
    let mut parts = s.split('\'');
    let a = py_int(parts.next()?)?;
    let b = py_int(parts.next()?)?;
    if parts.next().is_some() {
        return None;
    }
    // Up to 15 digits both halves are exact doubles, and Python's int / int and int + float
    // come down to one rounding each, as here.
    if let (Some(x), Some(y)) = (a.small(), b.small()) {
        return Some(x as f64 + y as f64 / 10.0);
    }
    // Longer: int(a) is rounded to the nearest double and int(b) / 10 is the nearest double
    // to the exact quotient; a value past the largest double is Python's OverflowError.
    let sign = |n: &PyInt| if n.negative { "-" } else { "" };
    let x: f64 = format!("{}{}", sign(&a), a.digits).parse().ok()?;
    let y: f64 = format!("{}{}e-1", sign(&b), b.digits).parse().ok()?;
    (x.is_finite() && y.is_finite()).then_some(x + y)
}

/// An integer as Python's `int()` read it: its sign and its ASCII digits without leading
/// zeros (empty for 0).
struct PyInt {
    negative: bool,
    digits: String,
}

impl PyInt {
    /// The value when it has at most 15 digits.
    fn small(&self) -> Option<i64> {
        if self.digits.len() > 15 {
            return None;
        }
        let v: i64 = if self.digits.is_empty() {
            0
        } else {
            self.digits.parse().ok()?
        };
        Some(if self.negative { -v } else { v })
    }
}

/// The most digits Python's `int()` converts by default (`sys.get_int_max_str_digits()`,
/// Python 3.11 and later); longer strings raise ValueError.
const PY_INT_MAX_STR_DIGITS: usize = 4300;

/// Python's `int(str)` in base 10. CPython first maps every character past ASCII that is
/// whitespace to a space and every Unicode decimal digit (category Nd: `٣`, `３`, `३`) to
/// its ASCII digit, and fails on any other; then it takes optional ASCII whitespace, a sign,
/// digits with single underscores between them (`1_000`), optional whitespace.
fn py_int(s: &str) -> Option<PyInt> {
    let mut ascii = String::with_capacity(s.len());
    for c in s.chars() {
        if c.is_ascii() && c != '\x7f' {
            ascii.push(c);
        } else if is_py_space(c) {
            ascii.push(' ');
        } else {
            ascii.push(char::from(b'0' + unicode_decimal(c)?));
        }
    }
    let t = ascii.trim_matches(|c: char| matches!(c, ' ' | '\t' | '\n' | '\x0b' | '\x0c' | '\r'));
    let (negative, body) = match t.as_bytes().first()? {
        b'-' => (true, &t[1..]),
        b'+' => (false, &t[1..]),
        _ => (false, t),
    };
    if body.is_empty() || body.starts_with('_') || body.ends_with('_') || body.contains("__") {
        return None;
    }
    let digits: String = body.chars().filter(|&c| c != '_').collect();
    if !digits.bytes().all(|c| c.is_ascii_digit()) || digits.len() > PY_INT_MAX_STR_DIGITS {
        return None;
    }
    Some(PyInt {
        negative,
        digits: digits.trim_start_matches('0').to_string(),
    })
}

/// Whitespace past ASCII as Python's `str.isspace` has it (what `int()` turns into spaces).
fn is_py_space(c: char) -> bool {
    matches!(
        c,
        '\u{85}' | '\u{a0}' | '\u{1680}' | '\u{2000}'
            ..='\u{200a}' | '\u{2028}' | '\u{2029}' | '\u{202f}' | '\u{205f}' | '\u{3000}'
    )
}

/// The first code point (digit zero) of each run of ten Unicode decimal digits past ASCII,
/// as Python 3.11's `unicodedata` (Unicode 14.0) lists them. Unicode encodes every decimal
/// digit in such a run, zero to nine in order.
const DECIMAL_ZEROS: [u32; 65] = [
    0x0660, 0x06F0, 0x07C0, 0x0966, 0x09E6, 0x0A66, 0x0AE6, 0x0B66, 0x0BE6, 0x0C66, 0x0CE6, 0x0D66,
    0x0DE6, 0x0E50, 0x0ED0, 0x0F20, 0x1040, 0x1090, 0x17E0, 0x1810, 0x1946, 0x19D0, 0x1A80, 0x1A90,
    0x1B50, 0x1BB0, 0x1C40, 0x1C50, 0xA620, 0xA8D0, 0xA900, 0xA9D0, 0xA9F0, 0xAA50, 0xABF0, 0xFF10,
    0x104A0, 0x10D30, 0x11066, 0x110F0, 0x11136, 0x111D0, 0x112F0, 0x11450, 0x114D0, 0x11650,
    0x116C0, 0x11730, 0x118E0, 0x11950, 0x11C50, 0x11D50, 0x11DA0, 0x16A60, 0x16AC0, 0x16B50,
    0x1D7CE, 0x1D7D8, 0x1D7E2, 0x1D7EC, 0x1D7F6, 0x1E140, 0x1E2F0, 0x1E950, 0x1FBF0,
];

/// The value of a Unicode decimal digit past ASCII (Python's `unicodedata.decimal`).
fn unicode_decimal(c: char) -> Option<u8> {
    let c = c as u32;
    let i = DECIMAL_ZEROS.partition_point(|&z| z <= c).checked_sub(1)?;
    let d = c - DECIMAL_ZEROS[i];
    (d < 10).then_some(d as u8)
}

impl serde::Serialize for TimeKey {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for TimeKey {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn parses_and_prints() {
        let k: TimeKey = "12'4".parse().unwrap();
        assert_eq!(k.tenths(), 124);
        assert_eq!(k.to_string(), "12'4");
        assert_eq!(k.step(), Some(62));
        assert_eq!(TimeKey::from_step(7).to_string(), "1'4");
        assert_eq!(TimeKey::from_step(0).to_string(), "0'0");
        assert_eq!(k.frame_name(), "frame_12'4.jpg");
        assert!("0'3".parse::<TimeKey>().unwrap().step().is_none());
    }

    #[test]
    fn refuses_what_the_reference_never_writes() {
        for s in [
            "", "1", "1'", "'2", "1'23", "01'0", "1.2", "a'b", "1'2'3", "-1'0", " 1'0",
        ] {
            assert!(s.parse::<TimeKey>().is_err(), "{s}");
        }
    }

    #[test]
    fn seconds_match_the_reference_arithmetic() {
        // 1 + 0.2 is the same double as the literal 1.2.
        assert_eq!("1'2".parse::<TimeKey>().unwrap().seconds(), 1.2);
        assert_eq!("0'0".parse::<TimeKey>().unwrap().seconds(), 0.0);
        assert_eq!(reference_seconds("01'0"), Some(1.0));
        assert_eq!(reference_seconds("1'12"), Some(1.0 + 12.0 / 10.0));
        assert_eq!(reference_seconds("1'2'3"), None);
        assert_eq!(reference_seconds("x'2"), None);
        assert_eq!(reference_seconds(" 3'4 "), Some(3.4));
    }

    #[test]
    fn halves_are_read_as_python_int_reads_them() {
        // Expected values from CPython 3.11: `int(a) + int(b) / 10`.
        let cases: [(&str, Option<f64>); 22] = [
            ("\u{661}'\u{662}", Some(1.2)),         // Arabic-Indic ١'٢
            ("\u{ff12}'\u{ff14}", Some(2.4)),       // full-width ２'４
            ("\u{967}\u{966}'\u{966}", Some(10.0)), // Devanagari १०'०
            ("\u{1d7d9}'\u{1d7d0}", Some(1.2)),     // mathematical double-struck 𝟙'𝟐
            ("\u{3000}2'0\u{a0}", Some(2.0)),       // ideographic and no-break spaces
            ("\t2'0\n", Some(2.0)),
            ("1_0'0", Some(10.0)),
            ("+1'-2", Some(0.8)),
            ("-1'5", Some(-0.5)),
            ("-0'5", Some(0.5)),
            ("007'0", Some(7.0)),
            ("1__0'0", None),
            ("_1'0", None),
            ("1_'0", None),
            ("- 1'0", None),
            ("\u{1c}1'0", None),  // str.isspace, but int() keeps ASCII as it is
            ("\u{b2}'0", None),   // superscript two is a digit, not a decimal
            ("\u{2155}'0", None), // a vulgar fraction is numeric, not a decimal
            ("\u{19da}'0", None), // New Tai Lue digit one: a digit, not a decimal
            ("1'\u{7f}", None),
            ("'0", None),
            ("1'", None),
        ];
        for (s, want) in cases {
            assert_eq!(reference_seconds(s), want, "{s:?}");
        }
        // Past 15 digits: the nearest doubles, as Python rounds them.
        assert_eq!(reference_seconds("0000000000000000000002'0"), Some(2.0));
        assert_eq!(
            reference_seconds("12345678901234567890'12345678901234567891"),
            Some(12345678901234567890.0 + 1234567890123456789.1)
        );
        // Past the largest double: Python's OverflowError.
        assert_eq!(reference_seconds(&format!("{}'0", "9".repeat(400))), None);
        // Past int()'s 4300 digits: ValueError.
        assert_eq!(reference_seconds(&format!("{}'0", "0".repeat(4301))), None);
        assert_eq!(
            reference_seconds(&format!("{}1'0", "0".repeat(4299))),
            Some(1.0)
        );
    }

    #[test]
    fn constructors_never_wrap() {
        let last = TimeKey::from_tenths(u32::MAX);
        assert_eq!(last.checked_next_step(), None);
        assert_eq!(last.next_step(), last);
        assert_eq!(
            TimeKey::from_tenths(u32::MAX - 2).checked_next_step(),
            Some(TimeKey::from_tenths(u32::MAX))
        );
        // 2^31 steps would be 2^32 tenths: one past u32, which used to wrap to 0'0.
        assert_eq!(TimeKey::checked_from_step(1 << 31), None);
        assert_eq!(TimeKey::from_step(1 << 31), TimeKey::from_tenths(u32::MAX));
        assert_eq!(
            TimeKey::checked_from_step((1 << 31) - 1),
            Some(TimeKey::from_tenths(u32::MAX - 1))
        );
        assert_eq!(TimeKey::checked_from_step(usize::MAX), None);
        // 4294967296 s, and 4294967296 tenths, are past u32: refused, not wrapped.
        for s in ["4294967296'0", "429496729'6", "99999999999999999999'0"] {
            assert!(s.parse::<TimeKey>().is_err(), "{s}");
        }
        assert_eq!(
            "429496729'5".parse::<TimeKey>().unwrap(),
            TimeKey::from_tenths(u32::MAX)
        );
    }

    #[test]
    fn orders_by_time() {
        let mut v: Vec<TimeKey> = ["10'0", "2'0", "9'8", "0'2"]
            .iter()
            .map(|s| s.parse().unwrap())
            .collect();
        v.sort();
        let s: Vec<String> = v.iter().map(|k| k.to_string()).collect();
        assert_eq!(s, ["0'2", "2'0", "9'8", "10'0"]);
    }

    proptest! {
        #[test]
        fn round_trips(tenths in 0u32..10_000_000) {
            let k = TimeKey::from_tenths(tenths);
            let s = k.to_string();
            prop_assert_eq!(s.parse::<TimeKey>().unwrap(), k);
            prop_assert_eq!(reference_seconds(&s), Some(k.seconds()));
        }

        #[test]
        fn printing_a_parsed_key_gives_it_back(a in 0u32..100_000, b in 0u32..10) {
            let s = format!("{a}'{b}");
            prop_assert_eq!(s.parse::<TimeKey>().unwrap().to_string(), s);
        }

        #[test]
        fn never_panics_on_arbitrary_text(s in ".{0,12}") {
            let _ = s.parse::<TimeKey>();
            let _ = reference_seconds(&s);
        }
    }
}
