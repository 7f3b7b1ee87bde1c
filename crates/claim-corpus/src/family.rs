//! The phrasing families (data/families.toml): one entry each, with its writing style,
//! what it covers, its claims' specs and its text. Loading checks what the generator
//! relies on: every slot names a declared claim, and the literal text makes no claim of
//! its own (no direction words, no number words), so the labels cover the whole thought.

use std::collections::{BTreeMap, BTreeSet};

use serde::Deserialize;

use super::formats::Shape;
use super::template::{self, Field, Part};

/// The family file, built into the crate.
pub const SOURCE: &str = include_str!("../data/families.toml");

/// How a thought is written.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Deserialize, serde::Serialize,
)]
#[serde(rename_all = "lowercase")]
pub enum Style {
    /// Plain sentences.
    Prose,
    /// A bullet list.
    Bullets,
    /// A markdown table with a depth column.
    Table,
    /// Telegraphic notes.
    Terse,
    /// Step-by-step reasoning with several claims.
    Verbose,
}

impl Style {
    pub fn name(self) -> &'static str {
        match self {
            Style::Prose => "prose",
            Style::Bullets => "bullets",
            Style::Table => "table",
            Style::Terse => "terse",
            Style::Verbose => "verbose",
        }
    }
}

/// Which object a claim names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum About {
    Target,
    Distractor,
    Surface,
    Scenery,
    #[default]
    Any,
    /// No object: "the minimum depth is 0.54 m".
    None,
}

/// Whether the value comes from the named object's cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Align {
    Aligned,
    Misaligned,
    /// One thought of each per frame.
    #[default]
    Either,
}

/// Whether a region phrase is true of the value's cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
pub enum RegionTruth {
    #[serde(rename = "true")]
    True,
    #[serde(rename = "false")]
    False,
    #[default]
    #[serde(rename = "either")]
    Either,
}

/// Which of the object's cells the value is taken from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Pick {
    #[default]
    Any,
    /// The object's nearest cell ("the nearest part of the hut").
    Nearest,
    /// The matrix's smallest value ("the minimum value ... belongs to").
    GlobalMin,
}

/// What one claim of a family is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClaimSpec {
    #[serde(default)]
    pub about: About,
    #[serde(default)]
    pub align: Align,
    #[serde(default)]
    pub region: RegionTruth,
    #[serde(default)]
    pub pick: Pick,
    /// The text denies the named object the value (a correct negation).
    #[serde(default)]
    pub negated: bool,
}

/// One phrasing family, ready to fill.
#[derive(Debug, Clone)]
pub struct Family {
    pub name: String,
    pub style: Style,
    /// What phrasing it stands for.
    pub covers: String,
    pub claims: BTreeMap<String, ClaimSpec>,
    pub parts: Vec<Part>,
    /// The text as written in the file.
    pub text: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    family: Vec<Entry>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Entry {
    name: String,
    style: Style,
    covers: String,
    #[serde(default)]
    claims: BTreeMap<String, ClaimSpec>,
    text: String,
}

/// The families of the built-in file.
pub fn builtin() -> Result<Vec<Family>, String> {
    load(SOURCE)
}

/// Reads and checks a family file.
pub fn load(source: &str) -> Result<Vec<Family>, String> {
    let file: File = toml::from_str(source).map_err(|e| format!("families: {e}"))?;
    let mut seen = BTreeSet::new();
    file.family
        .into_iter()
        .map(|e| {
            if !seen.insert(e.name.clone()) {
                return Err(format!("family {:?} is defined twice", e.name));
            }
            let parts = template::parse(e.text.trim_start())
                .map_err(|m| format!("family {}: {m}", e.name))?;
            let f = Family {
                name: e.name,
                style: e.style,
                covers: e.covers,
                claims: e.claims,
                parts,
                text: e.text.trim_start().to_string(),
            };
            validate(&f).map_err(|m| format!("family {}: {m}", f.name))?;
            Ok(f)
        })
        .collect()
}

/// Words a literal run must not hold: they would make a claim no label describes.
const REGION_WORDS: &[&str] = &[
    "left", "right", "ahead", "front", "centre", "center", "middle", "top", "bottom", "upper",
    "lower", "edge", "corner", "side",
];
const NUMBER_WORDS: &[&str] = &[
    "zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten",
    "eleven", "twelve", "twenty", "half", "quarter", "dozen", "hundred",
];

fn validate(f: &Family) -> Result<(), String> {
    let mut used: BTreeMap<&str, Vec<&Field>> = BTreeMap::new();
    for p in &f.parts {
        match p {
            Part::Claim { id, field } => used.entry(id.as_str()).or_default().push(field),
            Part::Lit(s) => {
                for w in s.split(|c: char| !c.is_ascii_alphabetic()) {
                    let w = w.to_ascii_lowercase();
                    if REGION_WORDS.contains(&w.as_str()) || NUMBER_WORDS.contains(&w.as_str()) {
                        return Err(format!(
                            "the literal text says {w:?}, a claim no label would describe; use a slot"
                        ));
                    }
                }
                let lower = s.to_ascii_lowercase();
                if lower.contains(" a metre") || lower.contains(" a meter") {
                    return Err("the literal text says \"a metre\"; use a slot".into());
                }
            }
            _ => {}
        }
    }
    for (id, fields) in &used {
        let spec = f
            .claims
            .get(*id)
            .ok_or_else(|| format!("claim {id} is written but not declared"))?;
        let values: Vec<Shape> = fields
            .iter()
            .filter_map(|x| match x {
                Field::Value(v) => Some(v.shape()),
                _ => None,
            })
            .collect();
        if values.is_empty() {
            return Err(format!("claim {id} has no value slot"));
        }
        if values.iter().any(|s| *s != Shape::Point) && values.len() > 1 {
            return Err(format!(
                "claim {id}: a range or bound must be its claim's only value"
            ));
        }
        let regions = fields
            .iter()
            .filter(|x| matches!(x, Field::Region { .. }))
            .count();
        if regions > 1 {
            return Err(format!("claim {id} has more than one region slot"));
        }
        let cites = fields.iter().any(|x| matches!(x, Field::Cited { .. }));
        if cites && !spec.negated {
            return Err(format!(
                "claim {id}: only a negated claim names the object its value came from"
            ));
        }
        let names = fields.iter().any(|x| matches!(x, Field::Named { .. }));
        let target_words = f.parts.iter().any(|p| matches!(p, Part::Target { .. }));
        if !names && spec.about != About::None && !(spec.about == About::Target && target_words) {
            return Err(format!(
                "claim {id} is about an object the text never names (only the target may be named by {{target}})"
            ));
        }
        if names && spec.about == About::None {
            return Err(format!("claim {id} is about no object but names one"));
        }
        if spec.negated && spec.about == About::None {
            return Err(format!(
                "claim {id}: a negation denies some object the value"
            ));
        }
    }
    for id in f.claims.keys() {
        if !used.contains_key(id.as_str()) {
            return Err(format!("claim {id} is declared but never written"));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_builtin_families_load() {
        let fs = builtin().unwrap();
        assert!(fs.len() >= 40, "{}", fs.len());
    }

    #[test]
    fn literal_claims_are_refused() {
        let one = |text: &str| {
            format!(
                "[[family]]\nname = \"x\"\nstyle = \"prose\"\ncovers = \"\"\nclaims.A = {{}}\ntext = \"{text}\""
            )
        };
        assert!(load(&one("{A.Obj} is {A.m} away.")).is_ok());
        assert!(
            load(&one("{A.Obj} on the left is {A.m}."))
                .unwrap_err()
                .contains("left")
        );
        assert!(
            load(&one("{A.Obj} is {A.m}, two steps."))
                .unwrap_err()
                .contains("two")
        );
        assert!(
            load(&one("{A.Obj} is here."))
                .unwrap_err()
                .contains("no value")
        );
        assert!(
            load(&one("{B.Obj} is {B.m}."))
                .unwrap_err()
                .contains("not declared")
        );
    }
}
