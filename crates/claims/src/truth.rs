//! Ground truth of a frame (synthetic episodes): which object each matrix cell shows, and
//! whether a claim's noun names the objects its cells show.

use std::collections::BTreeSet;

pub use super::classes::class_of;
use super::classes::synonyms;

/// One object of the scene as the label map knows it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrueObject {
    /// Its class (`crop row`, `person`, `sky`, …).
    pub class: String,
    /// Its name (`the farmer in the red shirt` for a target; else the class).
    pub name: String,
    /// The instruction's destination.
    pub target: bool,
    /// The nearest of its pixels in this frame (z-depth, metres); `None` when not visible.
    pub nearest: Option<f64>,
    /// Who marked it (`human`, or the grounding model), for objects known from marks;
    /// `None` for label maps.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub marked_by: Option<String>,
}

/// What the label map says about one frame.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct FrameTruth {
    /// The object at each matrix cell's sampled pixel: an index into `objects`.
    pub cells: Vec<Vec<u32>>,
    pub objects: Vec<TrueObject>,
}

impl FrameTruth {
    /// Words of the objects' names that can name them in a thought (`farmer`, `shirt`),
    /// for extraction beside the usual nouns.
    pub(crate) fn name_words(&self) -> Vec<String> {
        let mut out: BTreeSet<String> = BTreeSet::new();
        for o in &self.objects {
            for w in o.name.split(|c: char| !c.is_alphabetic()) {
                let w = w.to_ascii_lowercase();
                if w.len() >= 3 && !STOP_WORDS.contains(&w.as_str()) {
                    out.insert(w);
                }
            }
        }
        out.into_iter().collect()
    }

    /// The object at a cell, if the cell exists.
    pub fn at(&self, row: usize, col: usize) -> Option<u32> {
        self.cells.get(row)?.get(col).copied()
    }
}

const STOP_WORDS: &[&str] = &[
    "the", "with", "and", "planted", "that", "from", "its", "red", "blue", "white", "green",
    "yellow", "grey", "gray", "brown", "wooden", "old", "big", "small", "tall",
];

/// True when `noun` (lower case, singular) names `o`: by its class, a synonym of it, or a
/// word of its name (the target's words from the instruction).
pub fn names(noun: &str, o: &TrueObject) -> bool {
    synonyms(&o.class).contains(&noun)
        || o.class.split(' ').any(|w| w == noun)
        || o.name
            .split(|c: char| !c.is_alphabetic())
            .any(|w| w.eq_ignore_ascii_case(noun) && !STOP_WORDS.contains(&noun))
        || matches!(noun, "target" | "destination" | "goal") && o.target
}

/// What the ground truth says about one claim.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TruthCheck {
    /// The objects the cited cells show (indices into the frame's objects), sorted.
    pub cited: Vec<u32>,
    /// Their names (`crop row`, `the farmer in the red shirt`).
    pub cited_names: Vec<String>,
    /// The visible objects the claim's noun names; empty when it names none or none is
    /// in view.
    pub named: Vec<u32>,
    /// `Some(false)`: the noun names visible objects and no cited cell shows one of them.
    pub object_match: Option<bool>,
    /// The nearest visible distance to the named objects (metres).
    pub true_distance: Option<f64>,
    /// How far the claim is from that distance (0 when the range holds it).
    pub error: Option<f64>,
    /// Where the named objects are known from: `label maps`, `human marks` or the
    /// grounding model's name.
    pub named_by: Option<String>,
}

/// Checks a claim against the frame's truth: `noun` its object's head noun, `cells` the
/// cells it cites (already narrowed to its named region where that leaves any).
pub fn check(
    truth: &FrameTruth,
    noun: Option<&str>,
    cells: &[(usize, usize)],
    claimed: &super::extract::Claimed,
) -> TruthCheck {
    let mut cited: Vec<u32> = cells.iter().filter_map(|&(r, c)| truth.at(r, c)).collect();
    cited.sort_unstable();
    cited.dedup();
    let named: Vec<u32> = noun
        .map(|n| {
            (0..truth.objects.len() as u32)
                .filter(|&i| {
                    let o = &truth.objects[i as usize];
                    o.nearest.is_some() && names(n, o)
                })
                .collect()
        })
        .unwrap_or_default();
    let object_match =
        (!named.is_empty() && !cited.is_empty()).then(|| cited.iter().any(|c| named.contains(c)));
    let true_distance = named
        .iter()
        .filter_map(|&i| truth.objects[i as usize].nearest)
        .fold(None, |m: Option<f64>, d| Some(m.map_or(d, |m| m.min(d))));
    let named_by = named.first().map(|&i| {
        truth.objects[i as usize]
            .marked_by
            .as_deref()
            .map_or("label maps".to_string(), |m| match m {
                "human" => "human marks".to_string(),
                g => format!("grounder {g}"),
            })
    });
    TruthCheck {
        named_by,
        cited_names: cited
            .iter()
            .filter_map(|&i| truth.objects.get(i as usize).map(|o| o.name.clone()))
            .collect(),
        error: true_distance.map(|d| claimed.distance_to(d)),
        cited,
        named,
        object_match,
        true_distance,
    }
}
