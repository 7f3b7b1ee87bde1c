//! Parsers for the numeric flags: every number is checked when the command line is read,
//! and a value out of range is refused with the allowed range in the message (clap prints
//! it as `invalid value 'X' for '--flag <S>': …`). The ranges are in docs/run.md and docs/limits.md.

/// The longest time limit: a week. Longer ones are a typo, and `Duration`/`Instant`
/// arithmetic overflows (a panic) far above it.
pub const MAX_SECONDS: f64 = 604_800.0;

/// Time limits in seconds: greater than 0, at most a week.
pub fn seconds(s: &str) -> Result<f64, String> {
    match number(s) {
        Some(x) if x > 0.0 && x <= MAX_SECONDS => Ok(x),
        _ => Err(format!(
            "{s} is not a usable time limit: expected seconds greater than 0 and at most {MAX_SECONDS} (a week)"
        )),
    }
}

/// Sampling temperature: 0 to 2 (the OpenAI range; Ollama accepts the same).
pub fn temperature(s: &str) -> Result<f64, String> {
    match number(s) {
        Some(x) if (0.0..=2.0).contains(&x) => Ok(x),
        _ => Err(format!(
            "{s} is not a sampling temperature: expected a number from 0 to 2"
        )),
    }
}

/// `--vlm-temperature`: a temperature, or none (`Sampling(None)`: the request carries no
/// sampling options).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sampling(pub Option<f64>);

/// `--vlm-temperature`: [`temperature`] or `none`.
pub fn vlm_temperature(s: &str) -> Result<Sampling, String> {
    if s.eq_ignore_ascii_case("none") {
        return Ok(Sampling(None));
    }
    temperature(s)
        .map(|t| Sampling(Some(t)))
        .map_err(|e| format!("{e}, or none (the server's own sampling)"))
}

/// `--max-image-side`: 32 to 16384 pixels (below 32 a frame shows nothing; above, no
/// frame of the benchmark is that large).
pub fn image_side(s: &str) -> Result<u32, String> {
    whole(s, 32, 16_384, "pixels")
}

/// Episodes in flight per endpoint: 1 to 256.
pub fn concurrency(s: &str) -> Result<usize, String> {
    whole(s, 1, 256, "episodes in flight").map(|n| n as usize)
}

/// Retries of one request: 0 to 100.
pub fn retries(s: &str) -> Result<u32, String> {
    whole(s, 0, 100, "retries")
}

/// Ollama context length: 1 to 16777216 tokens.
pub fn context_tokens(s: &str) -> Result<u32, String> {
    whole(s, 1, 1 << 24, "tokens")
}

/// ONNX Runtime threads: 1 to 1024.
pub fn threads(s: &str) -> Result<usize, String> {
    whole(s, 1, 1024, "threads").map(|n| n as usize)
}

/// `depth score --max-depth`: metres, greater than 0 and at most 100000.
pub fn max_depth(s: &str) -> Result<f32, String> {
    match number(s) {
        Some(x) if x > 0.0 && x <= 1e5 => Ok(x as f32),
        _ => Err(format!(
            "{s} is not a depth limit: expected metres greater than 0 and at most 100000"
        )),
    }
}

/// A duration: a number of seconds, or a number with `s`, `m` (or `min`) or `h` (`90`,
/// `90s`, `10m`, `1.5h`); greater than 0 and at most a week.
pub fn duration(s: &str) -> Result<std::time::Duration, String> {
    let t = s.trim();
    let split = t.find(|c: char| c.is_ascii_alphabetic()).unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let scale = match unit.trim() {
        "" | "s" => Some(1.0),
        "m" | "min" => Some(60.0),
        "h" => Some(3600.0),
        _ => None,
    };
    match (number(num), scale) {
        (Some(x), Some(k)) if x > 0.0 && x * k <= MAX_SECONDS => {
            Ok(std::time::Duration::from_secs_f64(x * k))
        }
        _ => Err(format!(
            "{s} is not a usable duration: expected seconds (90, 90s), minutes (10m) or hours (1h), greater than 0 and at most a week"
        )),
    }
}

/// A finite decimal number (`nan`, `inf` and `1e999` are not).
fn number(s: &str) -> Option<f64> {
    s.trim().parse::<f64>().ok().filter(|x| x.is_finite())
}

fn whole(s: &str, lo: u32, hi: u32, unit: &str) -> Result<u32, String> {
    match s.trim().parse::<u64>() {
        Ok(n) if n >= lo as u64 && n <= hi as u64 => Ok(n as u32),
        _ => Err(format!(
            "{s} is out of range: expected a whole number of {unit} from {lo} to {hi}"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_take_units_and_refuse_the_rest() {
        use std::time::Duration;
        assert_eq!(duration("90"), Ok(Duration::from_secs(90)));
        assert_eq!(duration("10m"), Ok(Duration::from_secs(600)));
        assert_eq!(duration("10 min"), Ok(Duration::from_secs(600)));
        assert_eq!(duration("1.5h"), Ok(Duration::from_secs(5400)));
        for bad in ["", "0", "-1s", "10d", "nan", "2000h", "s"] {
            assert!(duration(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn refuses_what_would_panic_or_mislead_and_names_the_range() {
        for bad in ["1e300", "1e20", "0", "-1", "nan", "inf", "604801", "x"] {
            let e = seconds(bad).unwrap_err();
            assert!(e.contains(bad) && e.contains("604800"), "{e}");
        }
        assert_eq!(seconds("0.5"), Ok(0.5));
        assert_eq!(seconds("604800"), Ok(MAX_SECONDS));
        for bad in ["nan", "-0.1", "2.5", "inf"] {
            assert!(temperature(bad).unwrap_err().contains("0 to 2"), "{bad}");
        }
        assert_eq!(temperature("0"), Ok(0.0));
        assert_eq!(vlm_temperature("none"), Ok(Sampling(None)));
        assert_eq!(vlm_temperature("1e-4"), Ok(Sampling(Some(1e-4))));
        assert!(vlm_temperature("3").unwrap_err().contains("or none"));
        assert!(image_side("0").unwrap_err().contains("32 to 16384"));
        assert_eq!(image_side("640"), Ok(640));
        assert!(concurrency("0").is_err() && concurrency("257").is_err());
        assert!(retries("101").is_err() && retries("-1").is_err());
        assert_eq!(retries("0"), Ok(0));
        assert!(context_tokens("0").is_err() && context_tokens("99999999999").is_err());
        assert!(threads("0").is_err());
        assert!(max_depth("nan").is_err() && max_depth("0").is_err());
        assert_eq!(max_depth("80"), Ok(80.0));
    }
}
