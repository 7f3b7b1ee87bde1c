//! The words that name each class of the label map (`farmer` names a person, `track` the
//! ground): what a thought's nouns are matched against, by the extractor and the truth alike.

use std::collections::HashMap;
use std::sync::LazyLock;

/// The nouns that name each class (the class's own words count too).
pub(crate) fn synonyms(class: &str) -> &'static [&'static str] {
    match class {
        "person" => &[
            "person",
            "man",
            "woman",
            "farmer",
            "worker",
            "gardener",
            "human",
            "figure",
            "villager",
            "hiker",
            "pedestrian",
        ],
        "box" => &["box", "crate", "container", "bin"],
        "crate" => &["crate", "box", "container"],
        "tank" => &["tank", "barrel", "container", "drum"],
        "post" => &["post", "pole", "stake", "marker", "signpost"],
        "sign" => &["sign", "signpost", "post", "board", "marker"],
        "plant" => &[
            "plant",
            "crop",
            "corn",
            "seedling",
            "stalk",
            "leaf",
            "foliage",
            "vegetation",
            "bush",
        ],
        "crop row" => &[
            "crop",
            "plant",
            "corn",
            "seedling",
            "stalk",
            "leaf",
            "foliage",
            "vegetation",
            "row",
        ],
        "tree" => &[
            "tree", "trunk", "branch", "conifer", "pine", "foliage", "leaf",
        ],
        "bush" => &["bush", "shrub", "hedge", "plant", "foliage"],
        "rock" => &["rock", "stone", "boulder"],
        "stump" => &["stump", "log"],
        "log" => &["log", "trunk"],
        "fence" => &["fence", "railing"],
        "building" => &[
            "house", "building", "barn", "shed", "wall", "door", "hut", "cabin", "cottage", "shack",
        ],
        // A model says ground, floor, soil, path, track or trail for what is underfoot,
        // whichever the label map calls it.
        "path" | "ground" => &[
            "ground", "floor", "soil", "dirt", "earth", "terrain", "grass", "path", "track",
            "trail", "road", "aisle", "lane",
        ],
        "hill" => &["hill", "mountain", "slope"],
        "sky" => &["sky"],
        "planter" => &["planter", "bed", "pot", "table", "bench", "box"],
        "greenhouse frame" => &["frame", "pillar", "greenhouse", "wall"],
        _ => &[],
    }
}

/// The classes [`synonyms`] knows, in the order a noun is looked up.
const CLASSES: &[&str] = &[
    "person",
    "box",
    "crate",
    "tank",
    "post",
    "sign",
    "plant",
    "crop row",
    "tree",
    "bush",
    "rock",
    "stump",
    "log",
    "fence",
    "building",
    "path",
    "ground",
    "hill",
    "sky",
    "planter",
    "greenhouse frame",
];

/// Each noun's class: the first of [`CLASSES`] whose words or synonyms hold it. The
/// extractor asks for every word of every thought, so this is a table built once, not a
/// scan of the lists.
static BY_NOUN: LazyLock<HashMap<&'static str, &'static str>> = LazyLock::new(|| {
    let mut m = HashMap::new();
    for &c in CLASSES {
        for w in c.split(' ').chain(synonyms(c).iter().copied()) {
            m.entry(w).or_insert(c);
        }
    }
    m
});

/// The class a noun names (`farmer` → `person`), for objects known by a name only (marks).
pub fn class_of(noun: &str) -> Option<&'static str> {
    BY_NOUN.get(noun).copied()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_noun_names_the_first_class_that_lists_it() {
        // Listed by several classes: the first in CLASSES wins.
        assert_eq!(class_of("crate"), Some("box"));
        assert_eq!(class_of("container"), Some("box"));
        assert_eq!(class_of("foliage"), Some("plant"));
        assert_eq!(class_of("signpost"), Some("post"));
        assert_eq!(class_of("trunk"), Some("tree"));
        // A class's own words, a two-word class's second word, a ground synonym.
        assert_eq!(class_of("farmer"), Some("person"));
        assert_eq!(class_of("frame"), Some("greenhouse frame"));
        assert_eq!(class_of("row"), Some("crop row"));
        assert_eq!(class_of("trail"), Some("path"));
        assert_eq!(class_of("sky"), Some("sky"));
        assert_eq!(class_of("horizon"), None);
        assert_eq!(class_of(""), None);
        // Every listed word against the order of the lists.
        for &c in CLASSES {
            for w in c.split(' ').chain(synonyms(c).iter().copied()) {
                let first = CLASSES
                    .iter()
                    .copied()
                    .find(|k| k.split(' ').any(|x| x == w) || synonyms(k).contains(&w));
                assert_eq!(class_of(w), first, "{w}");
            }
        }
    }
}
