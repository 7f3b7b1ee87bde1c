//! How a value is written: the unit forms, roundings, ranges, bounds and number words of
//! the families, each giving its text, the span of its number and the interval it claims.

use std::ops::Range;

use agrivln_core::pyfloat;
use agrivln_synth::rng::Rng;

use super::words;

/// A value format of a claim slot (`{A.cm}`, `{A.lt_word:0.5}`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Format {
    /// `0.44 m`
    M,
    /// `0.44m`
    MTight,
    /// `0.44 meters`
    Meters,
    /// `0.44 metres`
    Metres,
    /// `44 cm`
    Cm,
    /// `440 mm`
    Mm,
    /// `1.1 m`: one decimal.
    M1,
    /// `1.3 meters`
    Meters1,
    /// `1.2 metres`
    Metres1,
    /// `0.44`: no unit, as the matrix printed it.
    Bare,
    /// `7 m`: whole metres.
    Whole,
    /// `two metres`
    Word,
    /// `half a metre`
    Half,
    /// `1.27-1.49 m`
    Range,
    /// `1.27–1.49 m` (an en dash)
    RangeDash,
    /// `1.27 to 1.49 metres`
    RangeTo,
    /// `2 and 3 m` (after "between")
    Between,
    /// An upper bound, `1 m` or `a metre` (after "less than", "under").
    Below { words: bool, at: Option<f64> },
    /// A lower bound, `5 m` or `five metres` (after "more than").
    Above { words: bool, at: Option<f64> },
}

/// The cells a format is written from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    /// One cell's value.
    Point,
    /// Two cells of one object.
    Range,
    /// A bound the object's cells lie under (`above` false) or beyond.
    Bound { above: bool },
}

/// The unit a claim was written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Unit {
    Metre,
    Centimetre,
    Millimetre,
    /// A bare number (table cells, "the matrix shows 7.04").
    None,
}

impl Unit {
    /// Metres per written unit.
    pub fn factor(self) -> f64 {
        match self {
            Unit::Centimetre => 0.01,
            Unit::Millimetre => 0.001,
            Unit::Metre | Unit::None => 1.0,
        }
    }
}

/// What a format wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct Written {
    pub text: String,
    /// The number (digits or number words) inside `text`.
    pub number: Range<usize>,
    /// The claimed interval in metres; `hi` is infinite for a lower bound.
    pub lo: f64,
    pub hi: f64,
    /// How far from the figure the speaker's rounding reaches (0 for a printed value).
    pub precision: f64,
    pub unit: Unit,
    /// `Some(false)`: an upper bound ("less than 1 m"); `Some(true)`: a lower bound.
    pub bound_above: Option<bool>,
}

const BELOW: [f64; 4] = [0.5, 1.0, 2.0, 3.0];
const BELOW_WORDS: [f64; 3] = [0.5, 1.0, 2.0];
const ABOVE: [f64; 4] = [2.0, 3.0, 5.0, 10.0];
const ABOVE_WORDS: [f64; 4] = [2.0, 3.0, 5.0, 10.0];

impl Format {
    /// Reads a format name and its argument.
    pub fn parse(name: &str, arg: Option<&str>) -> Result<Format, String> {
        let at = arg
            .map(|a| {
                a.parse::<f64>()
                    .map_err(|_| format!("{a:?} is not a bound in metres"))
            })
            .transpose()?;
        let f = match name {
            "m" => Format::M,
            "m_tight" => Format::MTight,
            "meters" => Format::Meters,
            "metres" => Format::Metres,
            "cm" => Format::Cm,
            "mm" => Format::Mm,
            "m1" => Format::M1,
            "meters1" => Format::Meters1,
            "metres1" => Format::Metres1,
            "bare" => Format::Bare,
            "whole" => Format::Whole,
            "word" => Format::Word,
            "half" => Format::Half,
            "range" => Format::Range,
            "range_dash" => Format::RangeDash,
            "range_to" => Format::RangeTo,
            "between" => Format::Between,
            "lt" => Format::Below { words: false, at },
            "lt_word" => Format::Below { words: true, at },
            "gt" => Format::Above { words: false, at },
            "gt_word" => Format::Above { words: true, at },
            other => return Err(format!("unknown field or format {other:?}")),
        };
        if at.is_some() && !matches!(f, Format::Below { .. } | Format::Above { .. }) {
            return Err(format!("{name} takes no argument"));
        }
        Ok(f)
    }

    pub fn shape(self) -> Shape {
        match self {
            Format::Range | Format::RangeDash | Format::RangeTo => Shape::Range,
            Format::Below { .. } => Shape::Bound { above: false },
            Format::Above { .. } => Shape::Bound { above: true },
            _ => Shape::Point,
        }
    }

    /// Whether a cell value can be written in this format without stretching it (a
    /// number word only for a value close to a whole metre, centimetres for near values).
    pub fn fits(self, v: f64) -> bool {
        let n = v.round();
        match self {
            Format::Cm => v < 3.0,
            Format::Mm => v < 2.0,
            Format::Whole => (v - n).abs() <= 0.2 && n >= 2.0,
            Format::Word => (v - n).abs() <= 0.15 && (1.0..=10.0).contains(&n),
            Format::Half => (0.42..=0.58).contains(&v),
            Format::Between => {
                let f = v - v.floor();
                (0.15..=0.85).contains(&f) && (1.0..10.0).contains(&v)
            }
            _ => true,
        }
    }

    /// The bounds this format may write, in the order to try them.
    pub fn bounds(self) -> Vec<f64> {
        match self {
            Format::Below { at: Some(x), .. } | Format::Above { at: Some(x), .. } => vec![x],
            Format::Below { words: false, .. } => BELOW.to_vec(),
            Format::Below { words: true, .. } => BELOW_WORDS.to_vec(),
            Format::Above { words: false, .. } => ABOVE.to_vec(),
            Format::Above { words: true, .. } => ABOVE_WORDS.to_vec(),
            _ => Vec::new(),
        }
    }

    /// Writes one cell's value.
    pub fn point(self, v: f64, rng: &mut Rng) -> Written {
        let printed = printed(v, rng);
        let exact =
            |unit_text: &str, unit: Unit| with_unit(printed.clone(), unit_text, v, v, 0.0, unit);
        let one = format!("{:.1}", pyfloat::round(v, 1));
        let r1 = pyfloat::round(v, 1);
        let n = v.round();
        let metres = if rng.chance(0.5) {
            " metres"
        } else {
            " meters"
        };
        match self {
            Format::M => exact(" m", Unit::Metre),
            Format::MTight => exact("m", Unit::Metre),
            Format::Meters => exact(" meters", Unit::Metre),
            Format::Metres => exact(" metres", Unit::Metre),
            Format::Bare => exact("", Unit::None),
            Format::Cm => with_unit(
                format!("{}", (v * 100.0).round() as i64),
                " cm",
                v,
                v,
                0.0,
                Unit::Centimetre,
            ),
            Format::Mm => with_unit(
                format!("{}", (v * 1000.0).round() as i64),
                " mm",
                v,
                v,
                0.0,
                Unit::Millimetre,
            ),
            Format::M1 => with_unit(one, " m", r1, r1, 0.05, Unit::Metre),
            Format::Meters1 => with_unit(one, " meters", r1, r1, 0.05, Unit::Metre),
            Format::Metres1 => with_unit(one, " metres", r1, r1, 0.05, Unit::Metre),
            Format::Whole => with_unit(format!("{n}"), " m", n, n, 0.5, Unit::Metre),
            Format::Word => {
                let unit = if n == 1.0 {
                    metres.trim_end_matches('s')
                } else {
                    metres
                };
                with_unit(words::name(n as u32), unit, n, n, 0.5, Unit::Metre)
            }
            Format::Half => with_unit(
                "half a".into(),
                metres.trim_end_matches('s'),
                0.5,
                0.5,
                0.1,
                Unit::Metre,
            ),
            Format::Between => {
                let lo = v.floor();
                with_unit(
                    format!("{lo} and {}", lo + 1.0),
                    " m",
                    lo,
                    lo + 1.0,
                    0.0,
                    Unit::Metre,
                )
            }
            _ => unreachable!("{self:?} is not written from one value"),
        }
    }

    /// Writes two cells' values, `a < b`.
    pub fn range(self, a: f64, b: f64, rng: &mut Rng) -> Written {
        let (pa, pb) = (printed(a, rng), printed(b, rng));
        match self {
            Format::RangeTo => {
                with_unit(format!("{pa} to {pb}"), " metres", a, b, 0.0, Unit::Metre)
            }
            Format::RangeDash => {
                with_unit(format!("{pa}\u{2013}{pb}"), " m", a, b, 0.0, Unit::Metre)
            }
            _ => with_unit(format!("{pa}-{pb}"), " m", a, b, 0.0, Unit::Metre),
        }
    }

    /// Writes a bound at `x` metres.
    pub fn bound(self, x: f64, rng: &mut Rng) -> Written {
        let (above, words) = match self {
            Format::Below { words, .. } => (false, words),
            Format::Above { words, .. } => (true, words),
            _ => unreachable!("{self:?} is not a bound"),
        };
        let (lo, hi) = if above { (x, f64::INFINITY) } else { (0.0, x) };
        let metres = if rng.chance(0.5) {
            " metres"
        } else {
            " meters"
        };
        let bounded = |w: Written| Written {
            bound_above: Some(above),
            ..w
        };
        if !words {
            let number = pyfloat::repr(x).replace(".0", "");
            return bounded(with_unit(number, " m", lo, hi, 0.0, Unit::Metre));
        }
        let singular = metres.trim_end_matches('s');
        let (number, unit) = if x == 0.5 {
            ("half a".to_string(), singular)
        } else if x == 1.0 {
            (
                if rng.chance(0.6) { "a" } else { "one" }.to_string(),
                singular,
            )
        } else {
            (words::name(x as u32), metres)
        };
        bounded(with_unit(number, unit, lo, hi, 0.0, Unit::Metre))
    }
}

/// A value as a model copies it from the prompt: mostly as printed (`1.3`), sometimes
/// with both decimals (`1.30`).
fn printed(v: f64, rng: &mut Rng) -> String {
    if rng.chance(0.25) {
        format!("{v:.2}")
    } else {
        pyfloat::repr(v)
    }
}

fn with_unit(number: String, unit: &str, lo: f64, hi: f64, precision: f64, u: Unit) -> Written {
    let span = 0..number.len();
    Written {
        text: number + unit,
        number: span,
        lo,
        hi,
        precision,
        unit: u,
        bound_above: None,
    }
}
