//! Grounding by the user's own vision-language model (`misalign --grounder`): the question
//! put to it about one object on one frame, and its answer read as a box. The answers are
//! kept as marks by the model's name (see [`super::marks`]), one cache file per episode and
//! model, so each (episode, frame, object) is asked once.
//!
//! Models answer boxes in several ways; all of these are read: `{"box": [x0, y0, x1, y1]}`,
//! Qwen2.5-VL's `[{"bbox_2d": [...], "label": "…"}]`, a bare `[x0, y0, x1, y1]`, inside a
//! ```json fence or after prose. Coordinates are pixels of the frame as sent, fractions
//! (all ≤ 1), or Qwen2-VL's 0–1000 grid when the reply says so by exceeding the frame.
//! `null`, `[]`, "not visible" or "not in the image" mean the object is not in view.

use std::path::{Path, PathBuf};

use regex::Regex;
use std::sync::LazyLock;

/// The question for `object` on a `width × height` frame.
pub fn prompt(object: &str, width: u32, height: u32) -> String {
    format!(
        "Locate {object} in this image ({width}x{height} pixels). Answer with JSON only: \
         {{\"box\": [x0, y0, x1, y1]}} in pixels, with (x0, y0) the top-left corner, or \
         {{\"box\": null}} if it is not visible."
    )
}

/// What the model said.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Answer {
    /// A box in fractions of the frame.
    Box([f64; 4]),
    /// Not in view.
    Absent,
}

/// The folder of one grounding model's answers inside a marks folder.
pub fn cache_folder(marks: &Path, model: &str) -> PathBuf {
    let slug: String = model
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_') {
                c
            } else {
                '_'
            }
        })
        .collect();
    marks.join("grounded").join(slug)
}

fn numbers(v: &serde_json::Value) -> Option<[f64; 4]> {
    let a = v.as_array()?;
    if a.len() != 4 {
        return None;
    }
    let mut out = [0.0; 4];
    for (o, x) in out.iter_mut().zip(a) {
        *o = x.as_f64().filter(|f| f.is_finite())?;
    }
    Some(out)
}

/// The first box in a JSON value, or `Some(None)` when it says there is none.
fn find_box(v: &serde_json::Value) -> Option<Option<[f64; 4]>> {
    use serde_json::Value;
    match v {
        Value::Null => Some(None),
        Value::Array(a) if a.is_empty() => Some(None),
        Value::Array(a) => numbers(v).map(Some).or_else(|| a.iter().find_map(find_box)),
        Value::Object(o) => ["box", "bbox", "bbox_2d", "bounding_box", "box_2d"]
            .iter()
            .find_map(|k| o.get(*k))
            .and_then(find_box),
        _ => None,
    }
}

/// Reads the model's reply for a `width × height` frame.
pub fn parse(reply: &str, width: u32, height: u32) -> Result<Answer, String> {
    static JSON: LazyLock<Regex> =
        LazyLock::new(|| Regex::new(r"(?s)[\[{].*[\]}]").expect("static regex"));
    static NONE: LazyLock<Regex> = LazyLock::new(|| {
        Regex::new(r"(?i)\b(?:not (?:visible|present|in (?:the|this) (?:image|view|frame))|no such object|cannot (?:see|find|locate))")
            .expect("static regex")
    });
    let text = reply.trim();
    let found = JSON
        .find(text)
        .and_then(|m| serde_json::from_str::<serde_json::Value>(m.as_str()).ok())
        .and_then(|v| find_box(&v));
    let b = match found {
        Some(Some(b)) => b,
        Some(None) => return Ok(Answer::Absent),
        None if NONE.is_match(text) => return Ok(Answer::Absent),
        None => {
            let mut shown: String = text.chars().take(80).collect();
            if text.chars().count() > 80 {
                shown.push('…');
            }
            return Err(format!("the reply holds no box: {shown:?}"));
        }
    };
    let (w, h) = (f64::from(width.max(1)), f64::from(height.max(1)));
    let scale = if b.iter().all(|v| (0.0..=1.0).contains(v)) {
        (1.0, 1.0)
    } else if (b[0].max(b[2]) > w || b[1].max(b[3]) > h) && b.iter().all(|v| *v <= 1000.0) {
        (1000.0, 1000.0)
    } else {
        (w, h)
    };
    let f = |v: f64, s: f64| (v / s).clamp(0.0, 1.0);
    let (x0, x1) = (f(b[0].min(b[2]), scale.0), f(b[0].max(b[2]), scale.0));
    let (y0, y1) = (f(b[1].min(b[3]), scale.1), f(b[1].max(b[3]), scale.1));
    if x1 <= x0 || y1 <= y0 {
        return Err(format!("the box {b:?} has no area"));
    }
    Ok(Answer::Box([x0, y0, x1, y1]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boxes_in_the_ways_models_write_them() {
        let b = |s: &str| parse(s, 1280, 720);
        assert_eq!(
            b(r#"{"box": [640, 360, 1280, 720]}"#),
            Ok(Answer::Box([0.5, 0.5, 1.0, 1.0]))
        );
        assert_eq!(
            b("```json\n[{\"bbox_2d\": [0, 0, 320, 180], \"label\": \"crate\"}]\n```"),
            Ok(Answer::Box([0.0, 0.0, 0.25, 0.25]))
        );
        assert_eq!(
            b("The crate is at [0.1, 0.2, 0.3, 0.4]."),
            Ok(Answer::Box([0.1, 0.2, 0.3, 0.4]))
        );
        // Beyond the frame but inside 0–1000: Qwen2-VL's grid.
        assert_eq!(
            parse(r#"{"bbox": [500, 500, 1000, 1000]}"#, 640, 360),
            Ok(Answer::Box([0.5, 0.5, 1.0, 1.0]))
        );
        assert_eq!(b(r#"{"box": null}"#), Ok(Answer::Absent));
        assert_eq!(b("[]"), Ok(Answer::Absent));
        assert_eq!(
            b("The crate is not visible in this image."),
            Ok(Answer::Absent)
        );
        assert!(b("I think it is somewhere left.").is_err());
        assert!(b(r#"{"box": [5, 5, 5, 9]}"#).is_err());
    }
}
