//! What each ray of a synthetic frame hit, by kind: object classes, the label codes a label
//! map stores (one byte a pixel), and the tags a scene keeps per object.

/// The kinds of things synthetic scenes are made of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
#[repr(u8)]
pub enum ObjectClass {
    /// Nothing within range.
    Sky = 0,
    /// The ground plane off the path.
    Ground = 1,
    /// The worn path, track, aisle or lane.
    Path = 2,
    /// Crops planted in rows.
    CropRow = 3,
    /// A tree (trunk and crown).
    Tree = 4,
    /// A bush or hedge.
    Bush = 5,
    /// A rock or boulder.
    Rock = 6,
    /// A fence or gate.
    Fence = 7,
    /// A house, barn, hut or wall.
    Building = 8,
    Person = 9,
    Box = 10,
    /// A water tank.
    Tank = 11,
    /// A post or pole.
    Post = 12,
    Sign = 13,
    /// A hill, slope or mountain.
    Hill = 14,
    /// A single plant.
    Plant = 15,
    Crate = 16,
    /// A raised bed or planter.
    Planter = 17,
    /// A fallen log.
    Log = 18,
    /// A tree stump.
    Stump = 19,
    /// The greenhouse's film, posts and ribs.
    GreenhouseFrame = 20,
    Bench = 21,
    Mailbox = 22,
    /// A stone cairn.
    Cairn = 23,
    /// Anything not classed.
    #[default]
    Object = 24,
}

/// Label codes at or above this mark the instruction's target (code − TARGET = its class).
pub const TARGET: u8 = 128;

impl ObjectClass {
    /// Every class, by code.
    pub const ALL: [ObjectClass; 25] = [
        ObjectClass::Sky,
        ObjectClass::Ground,
        ObjectClass::Path,
        ObjectClass::CropRow,
        ObjectClass::Tree,
        ObjectClass::Bush,
        ObjectClass::Rock,
        ObjectClass::Fence,
        ObjectClass::Building,
        ObjectClass::Person,
        ObjectClass::Box,
        ObjectClass::Tank,
        ObjectClass::Post,
        ObjectClass::Sign,
        ObjectClass::Hill,
        ObjectClass::Plant,
        ObjectClass::Crate,
        ObjectClass::Planter,
        ObjectClass::Log,
        ObjectClass::Stump,
        ObjectClass::GreenhouseFrame,
        ObjectClass::Bench,
        ObjectClass::Mailbox,
        ObjectClass::Cairn,
        ObjectClass::Object,
    ];

    /// The class name a researcher reads (`crop row`).
    pub fn name(self) -> &'static str {
        use ObjectClass::*;
        match self {
            Sky => "sky",
            Ground => "ground",
            Path => "path",
            CropRow => "crop row",
            Tree => "tree",
            Bush => "bush",
            Rock => "rock",
            Fence => "fence",
            Building => "building",
            Person => "person",
            Box => "box",
            Tank => "tank",
            Post => "post",
            Sign => "sign",
            Hill => "hill",
            Plant => "plant",
            Crate => "crate",
            Planter => "planter",
            Log => "log",
            Stump => "stump",
            GreenhouseFrame => "greenhouse frame",
            Bench => "bench",
            Mailbox => "mailbox",
            Cairn => "cairn",
            Object => "object",
        }
    }

    /// The class of a label code (the target bit dropped); `None` for codes no class has.
    pub fn from_code(code: u8) -> Option<ObjectClass> {
        ObjectClass::ALL.get(usize::from(code & !TARGET)).copied()
    }
}

/// What a scene knows about one of its objects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Tag {
    pub class: ObjectClass,
    /// Part of the instruction's destination.
    pub target: bool,
}

impl Tag {
    /// The label code of the tag.
    pub fn code(self) -> u8 {
        self.class as u8 | if self.target { TARGET } else { 0 }
    }
}
