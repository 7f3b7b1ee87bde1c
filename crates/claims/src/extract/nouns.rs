//! The words that name objects of A2A scenes, and the words that never do.

/// Nouns that name things in A2A scenes besides the names of the label map's classes and
/// their synonyms (`classes::class_of`, which the finder asks first), singular; plurals
/// (`-s`, `-es`) are matched too.
pub(crate) const OBJECT_NOUNS: &[&str] = &[
    "mailbox",
    "cairn",
    "stem",
    "scarecrow",
    "flower",
    "obstacle",
    "target",
    "destination",
    "goal",
    "cart",
    "wheelbarrow",
    "bucket",
    "well",
    "statue",
    "car",
    "tractor",
];

/// Words that stand between an article and a noun without being adjectives of it.
pub(crate) const NOT_ADJECTIVES: &[&str] = &[
    "is",
    "are",
    "at",
    "of",
    "to",
    "in",
    "on",
    "from",
    "by",
    "as",
    "and",
    "or",
    "which",
    "that",
    "be",
    "with",
    "about",
    "approximately",
    "around",
    "meters",
    "metres",
    "m",
];

/// Words of the picture and the prompt, which a target's name may share ("greenhouse
/// frame") but which in a thought speak of the image: "this frame shows 0.54".
pub(crate) const NOT_OBJECTS: &[&str] = &[
    "frame", "image", "view", "picture", "photo", "matrix", "depth", "value", "cell", "row",
    "column", "camera", "scene", "map", "step", "subtask", "distance", "region", "side", "part",
    "area", "portion", "section", "reading", "metre", "meter",
];
