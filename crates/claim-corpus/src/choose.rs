//! What one claim of a thought is about, drawn from a frame: the object the text names
//! and the object whose cells the value really comes from — the same one for an aligned
//! claim, another for a misaligned claim or a negation. The cells themselves are drawn
//! by [`draw`](super::draw).

use agrivln_synth::rng::Rng;

use super::draw::{Draw, Uses};
use super::family::{About, ClaimSpec, Pick};
use super::formats::Written;
use super::frames::Frame;
use super::margin::{FAR, hull};
use super::objects::{self, Kind, Naming};
use super::regions::Dir;
use super::shuffle::shuffle;

/// A drawn claim.
#[derive(Debug, Clone)]
pub struct Choice {
    /// The object the text names, with its phrase; `None` for claims about nothing.
    pub named: Option<(u32, Naming)>,
    /// The object the value was taken from, with a phrase for corrections.
    pub cited: (u32, Naming),
    /// The cells the value was taken from.
    pub cells: Vec<(usize, usize)>,
    /// One per value format, in text order.
    pub written: Vec<Written>,
    /// The region's direction and whether it is true of the cells.
    pub region: Option<(Dir, bool)>,
}

impl Choice {
    /// Whether the named object holds the value.
    pub fn object_ok(&self) -> Option<bool> {
        self.named.as_ref().map(|(n, _)| *n == self.cited.0)
    }
}

/// What the thought's earlier claims took.
#[derive(Debug, Clone, Default)]
pub struct Taken {
    /// Objects already named: named again only when nothing else fits.
    pub objects: Vec<u32>,
    /// Values already cited: never cited twice, so each claim reads as its own.
    pub values: Vec<f64>,
}

/// Draws a claim of `spec` on `frame`; `misaligned` asks for a value from another object
/// than the named one (negations always take one). `None` when the frame offers no such
/// claim.
pub fn choose(
    frame: &Frame,
    spec: &ClaimSpec,
    uses: &Uses,
    misaligned: bool,
    taken: &Taken,
    rng: &mut Rng,
) -> Option<Choice> {
    let other = misaligned || spec.negated;
    let named: Vec<Option<u32>> = if spec.about == About::None {
        vec![None]
    } else {
        let mut c = candidates(frame, spec.about, rng);
        if spec.about == About::Any {
            by_talk(frame, &mut c, rng);
        }
        c.sort_by_key(|i| taken.objects.contains(i));
        c.into_iter().map(Some).collect()
    };
    for n in named {
        let naming = n.map(|i| (i, objects::name(frame, i, rng)));
        let refs: Vec<u32> = naming
            .as_ref()
            .map(|(_, nm)| nm.referents.clone())
            .unwrap_or_default();
        let mut cited: Vec<u32> = match (n, other) {
            (Some(i), false) => vec![i],
            _ => {
                let mut c = candidates(frame, About::Any, rng);
                c.retain(|i| !refs.contains(i));
                if rng.chance(0.75) {
                    c.sort_by_key(|&i| misleading(frame, i));
                }
                c
            }
        };
        if spec.pick == Pick::GlobalMin {
            let owners: Vec<u32> = frame
                .global_min()
                .iter()
                .map(|&(r, c)| frame.truth.cells[r][c])
                .collect();
            cited.retain(|i| owners.contains(i));
        }
        let draw = Draw {
            frame,
            spec,
            uses,
            hull: hull(frame, &refs),
            other,
            taken: &taken.values,
        };
        for c in cited {
            if let Some((cells, written, region)) = draw.from_object(c, rng) {
                return Some(Choice {
                    named: naming,
                    cited: (c, objects::name(frame, c, rng)),
                    cells,
                    written,
                    region,
                });
            }
        }
    }
    None
}

/// How often thoughts talk about each kind of object, in percent: mostly the target.
const TALK: [(Kind, u32); 4] = [
    (Kind::Target, 40),
    (Kind::Distractor, 25),
    (Kind::Surface, 15),
    (Kind::Scenery, 20),
];

/// Puts the objects of one kind first, the kind drawn by [`TALK`].
fn by_talk(frame: &Frame, objs: &mut [u32], rng: &mut Rng) {
    let mut x = rng.int(0, 99);
    let mut kind = Kind::Scenery;
    for (k, w) in TALK {
        if x < w {
            kind = k;
            break;
        }
        x -= w;
    }
    objs.sort_by_key(|&i| objects::kind(&frame.truth.objects[i as usize]) != Some(kind));
}

/// The order in which objects lend their values to misaligned claims: the distractors
/// (the failure `--distractors` stages), then objects with a near cell, then the rest.
fn misleading(frame: &Frame, i: u32) -> u8 {
    if objects::kind(&frame.truth.objects[i as usize]) == Some(Kind::Distractor) {
        return 0;
    }
    let near = frame.cells[i as usize]
        .iter()
        .any(|&p| frame.value(p) < 3.0);
    if near { 1 } else { 2 }
}

/// The frame's objects of a kind that show in at least one cell, in random order.
fn candidates(frame: &Frame, about: About, rng: &mut Rng) -> Vec<u32> {
    let mut out: Vec<u32> = (0..frame.truth.objects.len() as u32)
        .filter(|&i| {
            let o = &frame.truth.objects[i as usize];
            let shows = frame.cells[i as usize]
                .iter()
                .any(|&p| frame.value(p) < FAR);
            let kind = objects::kind(o);
            shows
                && objects::nameable(o)
                && match about {
                    About::Any | About::None => true,
                    About::Target => kind == Some(Kind::Target),
                    About::Distractor => kind == Some(Kind::Distractor),
                    About::Surface => kind == Some(Kind::Surface),
                    About::Scenery => kind == Some(Kind::Scenery),
                }
        })
        .collect();
    shuffle(&mut out, rng);
    out
}
