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
/// strings the strict parser refuses (`01'0`, `1'12`). `None` where the reference would crash.
pub fn reference_seconds(s: &str) -> Option<f64> {
    let mut parts = s.split('\'');
    let a = py_int(parts.next()?)?;
    let b = py_int(parts.next()?)?;
    if parts.next().is_some() {
        return None;
    }
    Some(a as f64 + b as f64 / 10.0)
}

/// Python's `int(str)` for plain decimal strings: surrounding whitespace, a sign,
/// digits with optional single underscores between them.
fn py_int(s: &str) -> Option<i64> {
    let t = s.trim();
    let (neg, body) = match t.as_bytes().first()? {
        b'-' => (true, &t[1..]),
        b'+' => (false, &t[1..]),
        _ => (false, t),
    };
    if body.is_empty() || body.starts_with('_') || body.ends_with('_') || body.contains("__") {
        return None;
    }
    let digits: String = body.chars().filter(|&c| c != '_').collect();
    if !digits.bytes().all(|c| c.is_ascii_digit()) {
        return None;
    }
    let v: i64 = digits.parse().ok()?;
    Some(if neg { -v } else { v })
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
