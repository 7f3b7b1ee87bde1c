//! The words that name each class of the label map (`farmer` names a person, `track` the
//! ground): what a thought's nouns are matched against, by the extractor and the truth alike.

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

/// The class a noun names (`farmer` → `person`), for objects known by a name only (marks).
pub fn class_of(noun: &str) -> Option<&'static str> {
    CLASSES
        .iter()
        .copied()
        .find(|c| c.split(' ').any(|w| w == noun) || synonyms(c).contains(&noun))
}
