//! `label.json`: the ground-truth action segments of an episode.

use std::path::Path;

use serde::{Deserialize, Deserializer};
use serde_json::Value;

use super::action::Action;
use super::timekey::MAX_SECONDS;
use crate::fsio::{self, FileError};
use crate::problem::{Problem, entry};

/// One ground-truth segment: `action` holds over `[start, end)` seconds.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// What the robot did.
    pub action: Action,
    /// Start in seconds.
    pub start: f64,
    /// End in seconds.
    pub end: f64,
}

/// The segment as it appears in the file, before any checking.
#[derive(Debug, Clone, Deserialize)]
pub struct RawSegment {
    /// The action string, checked later so every bad entry can be reported.
    pub action: String,
    /// `[start, end]`, checked later for length.
    pub time_range: Vec<LabelTime>,
}

/// A label time as written: its value, and whether the file wrote it as an integer (no
/// fraction, no exponent). Python's `json` reads `5` as the int 5 and writes it back as `5`,
/// so the reference's evaluate.json holds `"label_stop_time": 5` for such labels (and
/// `stop_t` too for a no_stop); `5.0` stays `5.0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LabelTime {
    /// Seconds.
    pub value: f64,
    /// Written as an integer.
    pub integer: bool,
}

impl LabelTime {
    /// A time written as a float.
    pub fn float(value: f64) -> Self {
        LabelTime {
            value,
            integer: false,
        }
    }
}

impl<'de> Deserialize<'de> for LabelTime {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::{Error, Unexpected};
        // Read as text: serde_json hands `-0` over as the float -0.0, which Python reads as
        // the int 0, so only the spelling tells an integer.
        let raw: Box<serde_json::value::RawValue> = Deserialize::deserialize(d)?;
        let text = raw.get();
        let found = match serde_json::from_str::<Value>(text).map_err(D::Error::custom)? {
            Value::Number(n) => {
                return Ok(LabelTime {
                    value: n.as_f64().unwrap_or(f64::NAN),
                    integer: !text.contains(['.', 'e', 'E']),
                });
            }
            other => other,
        };
        let unexpected = match &found {
            Value::Null => Unexpected::Unit,
            Value::Bool(b) => Unexpected::Bool(*b),
            Value::String(s) => Unexpected::Str(s),
            Value::Array(_) => Unexpected::Seq,
            _ => Unexpected::Map,
        };
        Err(D::Error::invalid_type(unexpected, &"a number of seconds"))
    }
}

/// The ordered ground-truth segments of one episode.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Labels {
    /// Segments in file order.
    pub segments: Vec<Segment>,
    /// The first `[STOP]`'s start was written as an integer (see [`LabelTime`]).
    stop_written_as_integer: bool,
}

impl Labels {
    /// Builds labels from segments (used by generators and tests).
    pub fn new(segments: Vec<Segment>) -> Self {
        Labels {
            segments,
            stop_written_as_integer: false,
        }
    }

    /// `T_stop` as the reference writes it back into evaluate.json: what it read, an integer
    /// when label.json wrote one, else the float.
    pub fn stop_time_value(&self) -> Option<Value> {
        let t = self.stop_time()?;
        Some(match self.stop_written_as_integer {
            // Label times are at most MAX_SECONDS, so the integer is exact.
            true if t.fract() == 0.0 && t.abs() <= MAX_SECONDS => Value::from(t as i64),
            _ => Value::from(t),
        })
    }

    /// The label stop time `T_stop`: the start of the first `[STOP]` segment.
    pub fn stop_time(&self) -> Option<f64> {
        self.segments
            .iter()
            .find(|s| s.action == Action::Stop)
            .map(|s| s.start)
    }

    /// Index of the first segment with `start ≤ t < end`, as the reference judge finds it.
    pub fn segment_index_at(&self, t: f64) -> Option<usize> {
        self.segments.iter().position(|s| s.start <= t && t < s.end)
    }

    /// The ground-truth action at `t`, if a segment covers it.
    pub fn action_at(&self, t: f64) -> Option<Action> {
        self.segment_index_at(t).map(|i| self.segments[i].action)
    }

    /// Number of segments other than `[WAIT]`: movements plus the final STOP. The paper's
    /// subtask count (2 = low complexity, ≥ 3 = high) when info.json does not give one.
    pub fn movement_count(&self) -> usize {
        self.segments
            .iter()
            .filter(|s| s.action != Action::Wait)
            .count()
    }

    /// Checks raw segments against docs/a2a-format.md, "Episode folders", and returns the
    /// labels when they are usable for evaluation (every action known, every range two numbers,
    /// a `[STOP]` present), together with every problem found.
    pub fn validate(path: &Path, raw: &[RawSegment]) -> (Option<Labels>, Vec<Problem>) {
        let mut problems = Vec::new();
        let mut segments = Vec::with_capacity(raw.len());
        let mut usable = true;
        if raw.is_empty() {
            problems.push(Problem::error(
                path,
                None,
                "the label list is empty: expected segments ending with a [STOP] segment",
            ));
            return (None, problems);
        }
        for (i, r) in raw.iter().enumerate() {
            let action = match r.action.parse::<Action>() {
                Ok(a) => Some(a),
                Err(e) => {
                    problems.push(Problem::error(path, entry(i), e.to_string()));
                    usable = false;
                    None
                }
            };
            if r.time_range.len() != 2 {
                problems.push(Problem::error(
                    path,
                    entry(i),
                    format!(
                        "time_range has {} numbers: expected [start, end]",
                        r.time_range.len()
                    ),
                ));
                usable = false;
                continue;
            }
            let (start, end) = (r.time_range[0].value, r.time_range[1].value);
            if let Some(what) = time_range_problem(start, end) {
                problems.push(Problem::error(path, entry(i), what));
                usable = false;
            }
            if let Some(action) = action {
                segments.push(Segment { action, start, end });
            }
        }
        for i in 1..raw.len() {
            let (a, b) = (&raw[i - 1].time_range, &raw[i].time_range);
            if a.len() != 2 || b.len() != 2 {
                continue;
            }
            let (end, next) = (py_round3(a[1].value), py_round3(b[0].value));
            if end < next {
                problems.push(Problem::error(
                    path,
                    entry(i),
                    format!(
                        "gap before this segment: entry {} ends at {} but this one starts at {}",
                        i - 1,
                        num(end),
                        num(next)
                    ),
                ));
            } else if end > next {
                problems.push(Problem::error(
                    path,
                    entry(i),
                    format!("overlaps the previous segment: entry {} ends at {} but this one starts at {}", i - 1, num(end), num(next)),
                ));
            }
        }
        if let Some(first) = raw.first().filter(|r| r.time_range.len() == 2)
            && first.time_range[0].value != 0.0
        {
            problems.push(Problem::warning(
                path,
                entry(0),
                format!(
                    "the first segment starts at {} s, not 0: predictions before it are judged False",
                    num(first.time_range[0].value)
                ),
            ));
        }
        let last = raw.len() - 1;
        if let Some(i) = raw.iter().position(|r| r.action == Action::Stop.as_str())
            && i < last
        {
            // The reference scores such labels (its stop time is the first [STOP]'s
            // start), so they stay usable and this is a warning, as for the reference.
            problems.push(Problem::warning(
                path,
                entry(i),
                format!(
                    "[STOP] is not the last segment ({} more follow): the label stop is the start of this first [STOP], as the reference reads it; remove the segments after it or move the [STOP] to the end",
                    last - i
                ),
            ));
        }
        let stop_written_as_integer = raw
            .iter()
            .find(|r| r.action == Action::Stop.as_str())
            .and_then(|r| r.time_range.first())
            .is_some_and(|t| t.integer);
        let labels = Labels {
            segments,
            stop_written_as_integer,
        };
        if usable && labels.stop_time().is_none() {
            problems.push(Problem::error(
                path,
                None,
                "no [STOP] segment: the label stop time is the start of the first [STOP] segment",
            ));
            usable = false;
        }
        (usable.then_some(labels), problems)
    }

    /// Reads and checks `label.json`; an unusable file is an error naming its first problem.
    pub fn load(path: &Path) -> Result<Labels, FileError> {
        Labels::load_with_warnings(path).map(|(l, _)| l)
    }

    /// [`Labels::load`], with the warnings of usable labels (what the reference tolerates
    /// but is likely a mistake).
    pub(crate) fn load_with_warnings(path: &Path) -> Result<(Labels, Vec<Problem>), FileError> {
        let raw: Vec<RawSegment> = fsio::read_json(path)?;
        let (labels, problems) = Labels::validate(path, &raw);
        match labels {
            Some(l) => Ok((l, problems)),
            None => Err(Self::unusable(path, &problems)),
        }
    }

    fn unusable(path: &Path, problems: &[Problem]) -> FileError {
        let first = problems
            .iter()
            .find(|p| p.severity == crate::problem::Severity::Error)
            .map(|p| match &p.entry {
                Some(e) => format!("{e}: {}", p.what),
                None => p.what.clone(),
            })
            .unwrap_or_else(|| "unusable labels".into());
        FileError::new(
            path,
            format!("{first} (run `agrivln check` for every problem)"),
        )
    }
}

/// What is wrong with a `[start, end]` pair, if anything: times are non-negative, finite,
/// at most [`MAX_SECONDS`] and in order.
fn time_range_problem(start: f64, end: f64) -> Option<String> {
    let shown = format!("time_range [{}, {}]", num(start), num(end));
    if !(start.is_finite() && end.is_finite()) || start < 0.0 || end < 0.0 {
        Some(format!("{shown} must hold non-negative seconds"))
    } else if start > MAX_SECONDS || end > MAX_SECONDS {
        Some(format!(
            "{shown} goes past {MAX_SECONDS} s (one hour), the longest episode agrivln accepts: give the times in seconds"
        ))
    } else if end < start {
        Some(format!("{shown} ends before it starts"))
    } else {
        None
    }
}

/// A number for a message: as written for everyday values, in scientific notation when huge
/// (so `1e300` is not printed as 301 digits).
pub(crate) fn num(x: f64) -> String {
    if x.is_finite() && x.abs() < 1e15 {
        x.to_string()
    } else {
        crate::pyfloat::repr(x)
    }
}

fn py_round3(x: f64) -> f64 {
    crate::pyfloat::round(x, 3)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn raw(v: &[(&str, f64, f64)]) -> Vec<RawSegment> {
        v.iter()
            .map(|&(a, s, e)| RawSegment {
                action: a.into(),
                time_range: vec![LabelTime::float(s), LabelTime::float(e)],
            })
            .collect()
    }

    #[test]
    fn good_labels_have_no_problems() {
        let r = raw(&[
            ("[FORWARD]", 0.0, 3.5),
            ("[WAIT]", 3.5, 4.0),
            ("[STOP]", 4.0, 5.0),
        ]);
        let (l, p) = Labels::validate(Path::new("l.json"), &r);
        assert!(p.is_empty(), "{p:?}");
        let l = l.unwrap();
        assert_eq!(l.stop_time(), Some(4.0));
        assert_eq!(l.movement_count(), 2);
        assert_eq!(l.action_at(3.5), Some(Action::Wait));
        assert_eq!(l.action_at(5.0), None);
    }

    #[test]
    fn reports_every_problem_with_its_entry() {
        let r = raw(&[
            ("[FORWARD]", 0.0, 2.0),
            ("[JUMP]", 2.1, 3.0),
            ("[LEFT ROTATE]", 2.9, 4.0),
        ]);
        let (l, p) = Labels::validate(Path::new("l.json"), &r);
        assert!(l.is_none());
        let text: Vec<String> = p.iter().map(ToString::to_string).collect();
        assert!(
            text.iter()
                .any(|t| t.contains("entry 1: unknown action \"[JUMP]\"")),
            "{text:?}"
        );
        assert!(text.iter().any(|t| t.contains("entry 1: gap")), "{text:?}");
        assert!(
            text.iter().any(|t| t.contains("entry 2: overlaps")),
            "{text:?}"
        );
    }

    #[test]
    fn contiguity_is_judged_at_three_decimals() {
        let r = raw(&[("[FORWARD]", 0.0, 2.0004), ("[STOP]", 2.0, 3.0)]);
        assert!(Labels::validate(Path::new("l"), &r).1.is_empty());
        let r = raw(&[("[FORWARD]", 0.0, 2.0006), ("[STOP]", 2.0, 3.0)]);
        assert_eq!(Labels::validate(Path::new("l"), &r).1.len(), 1);
    }

    #[test]
    fn implausible_times_are_errors_and_make_the_labels_unusable() {
        for (range, what) in [
            ((0.0, 1e9), "goes past 3600 s"),
            ((0.0, 3600.001), "goes past 3600 s"),
            ((-1.0, 2.0), "non-negative"),
            ((0.0, f64::INFINITY), "non-negative"),
            ((0.0, f64::NAN), "non-negative"),
            ((2.0, 1.0), "ends before it starts"),
        ] {
            let r = raw(&[
                ("[FORWARD]", range.0, range.1),
                ("[STOP]", range.1, range.1),
            ]);
            let (l, p) = Labels::validate(Path::new("l.json"), &r);
            assert!(l.is_none(), "{range:?}");
            assert!(
                p.iter()
                    .any(|p| p.entry.as_deref() == Some("entry 0") && p.what.contains(what)),
                "{range:?}: {p:?}"
            );
        }
        let r = raw(&[("[FORWARD]", 0.0, 3600.0), ("[STOP]", 3600.0, 3600.0)]);
        let (l, p) = Labels::validate(Path::new("l.json"), &r);
        assert!(p.is_empty(), "{p:?}");
        assert_eq!(l.unwrap().stop_time(), Some(3600.0));
    }

    #[test]
    fn a_stop_before_the_end_is_a_warning_and_stops_the_label_as_the_reference_does() {
        let r = raw(&[
            ("[FORWARD]", 0.0, 2.0),
            ("[STOP]", 2.0, 3.0),
            ("[FORWARD]", 3.0, 4.0),
        ]);
        let (l, p) = Labels::validate(Path::new("l.json"), &r);
        assert_eq!(l.unwrap().stop_time(), Some(2.0));
        assert_eq!(p[0].severity, crate::problem::Severity::Warning);
        assert_eq!(p.len(), 1, "{p:?}");
        assert_eq!(p[0].entry.as_deref(), Some("entry 1"));
        assert!(
            p[0].what
                .contains("[STOP] is not the last segment (1 more follow)")
        );
    }

    #[test]
    fn the_label_stop_keeps_its_spelling_for_evaluate_json() {
        let read = |text: &str| {
            let raw: Vec<RawSegment> = serde_json::from_str(text).unwrap();
            Labels::validate(Path::new("l.json"), &raw).0.unwrap()
        };
        let int = read(
            r#"[{"action": "[FORWARD]", "time_range": [0, 5]}, {"action": "[STOP]", "time_range": [5, 6]}]"#,
        );
        assert_eq!(int.stop_time_value(), Some(Value::from(5)));
        assert!(int.stop_time_value().unwrap().is_i64());
        for (text, want) in [("5.0", 5.0), ("5e0", 5.0), ("50E-1", 5.0), ("1e-09", 1e-9)] {
            let l = read(&format!(
                r#"[{{"action": "[FORWARD]", "time_range": [0, {text}]}}, {{"action": "[STOP]", "time_range": [{text}, 6]}}]"#
            ));
            let v = l.stop_time_value().unwrap();
            assert!(v.is_f64(), "{text}");
            assert_eq!(v.as_f64(), Some(want), "{text}");
        }
        // `-0` is Python's int 0.
        let zero = read(r#"[{"action": "[STOP]", "time_range": [-0, 6]}]"#);
        assert_eq!(zero.stop_time_value(), Some(Value::from(0)));
        let bad: Result<Vec<RawSegment>, _> =
            serde_json::from_str(r#"[{"action": "[STOP]", "time_range": ["5", 6]}]"#);
        assert!(
            bad.unwrap_err()
                .to_string()
                .contains("invalid type: string \"5\", expected a number of seconds")
        );
    }

    #[test]
    fn missing_stop_is_an_error() {
        let r = raw(&[("[FORWARD]", 0.0, 2.0)]);
        let (l, p) = Labels::validate(Path::new("l"), &r);
        assert!(l.is_none());
        assert!(p[0].what.contains("no [STOP]"));
    }
}
