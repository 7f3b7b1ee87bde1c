//! How thoughts name the objects of a frame: the target by the instruction's words, the
//! rest by the nouns people use for them, and which objects each noun could mean (a
//! claim is only labelled misaligned when none of those objects is near its value).

use agrivln_claims::TrueObject;
use agrivln_synth::rng::Rng;

use super::frames::Frame;

/// What part a frame's object plays in the corpus.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// The instruction's destination.
    Target,
    /// A plant, post or crate (what `--distractors` places beside the stop).
    Distractor,
    /// The ground or the path.
    Surface,
    /// Everything else that has a name (trees, crops, buildings, ...).
    Scenery,
}

/// The kind of an object; `None` for the sky and unclassed things, which thoughts do
/// not name.
pub fn kind(o: &TrueObject) -> Option<Kind> {
    if o.target {
        return Some(Kind::Target);
    }
    match o.class.as_str() {
        "sky" | "object" => None,
        "plant" | "post" | "crate" => Some(Kind::Distractor),
        "ground" | "path" => Some(Kind::Surface),
        _ => Some(Kind::Scenery),
    }
}

/// The noun phrases of a class, and the classes each could be read as.
fn nouns(class: &str) -> (&'static [&'static str], &'static [&'static str]) {
    match class {
        "plant" => (
            &[
                "the plant",
                "the leafy plant",
                "the small plant",
                "the green plant",
            ],
            &["plant", "crop row", "bush"],
        ),
        "post" => (
            &["the post", "the wooden post", "the pole", "the stake"],
            &["post", "sign", "fence", "greenhouse frame", "mailbox"],
        ),
        "crate" => (
            &["the crate", "the wooden crate", "the box"],
            &["crate", "box", "planter"],
        ),
        "ground" => (
            &["the ground", "the soil", "the floor"],
            &["ground", "path"],
        ),
        "path" => (&["the path", "the track", "the trail"], &["ground", "path"]),
        "crop row" => (
            &["the crop row", "the row of crops"],
            &["crop row", "plant"],
        ),
        "tree" => (&["the tree", "the tree trunk"], &["tree", "stump", "log"]),
        "bush" => (&["the bush", "the shrub"], &["bush", "plant"]),
        "rock" => (
            &["the rock", "the boulder", "the stone"],
            &["rock", "cairn", "hill"],
        ),
        "fence" => (&["the fence", "the railing"], &["fence", "post"]),
        "building" => (
            &["the house", "the wall", "the building"],
            &["building", "greenhouse frame"],
        ),
        "person" => (&["the person"], &["person"]),
        "box" => (&["the box", "the blue box"], &["box", "crate", "planter"]),
        "tank" => (&["the tank", "the water tank"], &["tank"]),
        "sign" => (&["the sign"], &["sign", "post"]),
        "hill" => (&["the hill", "the slope"], &["hill", "rock"]),
        "planter" => (&["the planter", "the raised bed"], &["planter", "box"]),
        "log" => (&["the log"], &["log", "tree", "stump"]),
        "stump" => (&["the stump"], &["stump", "log", "tree"]),
        "greenhouse frame" => (
            &["the greenhouse frame", "the frame"],
            &["greenhouse frame", "post", "building"],
        ),
        "bench" => (&["the bench"], &["bench"]),
        "mailbox" => (&["the mailbox"], &["mailbox", "post"]),
        "cairn" => (&["the cairn"], &["cairn", "rock"]),
        _ => (&[], &[]),
    }
}

/// A way of naming one object in a thought.
#[derive(Debug, Clone, PartialEq)]
pub struct Naming {
    /// With its article: "the wooden post".
    pub phrase: String,
    /// The frame's objects the phrase could be read as (the object itself among them).
    pub referents: Vec<u32>,
}

/// Names object `i` of `frame`: the target by the instruction's words (in full, its head,
/// or "the target"), others by a noun of their class (ground and path by any of the
/// ground's names).
pub fn name(frame: &Frame, i: u32, rng: &mut Rng) -> Naming {
    let o = &frame.truth.objects[i as usize];
    if o.target {
        return Naming {
            phrase: target_phrase(&frame.target, rng),
            referents: of_classes(frame, &[o.class.as_str()], i),
        };
    }
    let class = if o.class == "ground" || o.class == "path" {
        // Either name fits either surface; mostly the surface's own.
        let other = if o.class == "ground" {
            "path"
        } else {
            "ground"
        };
        if rng.chance(0.2) {
            other
        } else {
            o.class.as_str()
        }
    } else {
        o.class.as_str()
    };
    let (phrases, classes) = nouns(class);
    Naming {
        phrase: (*rng.pick(phrases)).to_string(),
        referents: of_classes(frame, classes, i),
    }
}

/// True when the object has a noun thoughts use.
pub fn nameable(o: &TrueObject) -> bool {
    kind(o).is_some() && (o.target || !nouns(&o.class).0.is_empty())
}

fn of_classes(frame: &Frame, classes: &[&str], me: u32) -> Vec<u32> {
    let mut out: Vec<u32> = (0..frame.truth.objects.len() as u32)
        .filter(|&j| {
            let o = &frame.truth.objects[j as usize];
            j == me || classes.contains(&o.class.as_str())
        })
        .collect();
    out.sort_unstable();
    out
}

/// The target in the instruction's words: in full ("the farmer in the red shirt"), by
/// its head ("the farmer"), or as the target.
fn target_phrase(full: &str, rng: &mut Rng) -> String {
    let head = head(full);
    let last = head.rsplit(' ').next().unwrap_or(head);
    match rng.int(0, 19) {
        0..=7 => full.to_string(),
        8..=13 => head.to_string(),
        14..=16 => format!("the target {last}"),
        _ => "the target".to_string(),
    }
}

/// A target's words up to its first qualifier: "the farmer in the red shirt" → "the
/// farmer".
pub fn head(full: &str) -> &str {
    [" in the ", " with ", " planted "]
        .iter()
        .filter_map(|q| full.find(q))
        .min()
        .map_or(full, |i| &full[..i])
}

/// The phrase without its article, for table cells and terse notes.
pub fn bare(phrase: &str) -> &str {
    phrase.strip_prefix("the ").unwrap_or(phrase)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heads_of_target_words() {
        assert_eq!(head("the farmer in the red shirt"), "the farmer");
        assert_eq!(
            head("the blue box with plants planted on it"),
            "the blue box"
        );
        assert_eq!(head("the blue water tank"), "the blue water tank");
        assert_eq!(bare("the crate"), "crate");
    }
}
