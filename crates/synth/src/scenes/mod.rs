//! The six scene generators. Each lays its scene out around the route (aisles, rows,
//! lanes and trails follow the legs), keeps the corridor free, and puts the described
//! target just ahead of the stop.

mod farm;
mod forest;
mod garden;
mod greenhouse;
mod mountain;
mod village;

use super::layout::Layout;
use super::rng::Rng;
use super::scene::Scene;
use agrivln_core::episode::Place;

/// Words a generator gives the instruction writer.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SceneText {
    /// Where the robot stands, e.g. "on the ground of a greenhouse".
    pub(crate) setting: String,
    /// What it sees, e.g. "There are lots of blue boxes in your view".
    pub view: String,
    /// The destination, e.g. "the blue box with plants planted on it".
    pub target: String,
    /// Where turns happen, e.g. "at the end of the aisle".
    pub(crate) turn_at: String,
    /// What the robot walks along, e.g. "the aisle".
    pub way: String,
}

/// A generated scene and its words.
#[derive(Debug, Clone)]
pub struct Generated {
    pub scene: Scene,
    /// Its description.
    pub text: SceneText,
}

/// Builds the scene for `place` around `layout`.
pub fn generate(place: Place, rng: &mut Rng, layout: &Layout) -> Generated {
    match place {
        Place::Farm => farm::generate(rng, layout),
        Place::Greenhouse => greenhouse::generate(rng, layout),
        Place::Forest => forest::generate(rng, layout),
        Place::Mountain => mountain::generate(rng, layout),
        Place::Garden => garden::generate(rng, layout),
        Place::Village => village::generate(rng, layout),
    }
}

/// The turn angles a scene's routes use, in degrees (greenhouse aisles and village lanes
/// meet at right angles; open scenes turn by anything from 40° to 90°).
pub(crate) fn turn_range(place: Place) -> (f64, f64) {
    match place {
        Place::Greenhouse | Place::Village => (90.0, 90.0),
        _ => (40.0, 90.0),
    }
}

/// Metres from the stop position to the target's centre.
pub(crate) fn target_ahead(place: Place) -> f32 {
    match place {
        Place::Greenhouse => 0.9,
        Place::Village | Place::Farm => 1.3,
        _ => 1.2,
    }
}

/// Scatters about `count` candidate points uniformly over a rectangle around the route
/// (`margin` metres beyond its extent) and calls `f` for each one outside the corridor.
pub(crate) fn scatter(
    rng: &mut Rng,
    layout: &Layout,
    margin: f32,
    count: usize,
    clearance: f32,
    mut f: impl FnMut(&mut Rng, f32, f32),
) {
    let (mut lo, mut hi) = ((f32::MAX, f32::MAX), (f32::MIN, f32::MIN));
    for &(x, z) in layout
        .corridor_line
        .iter()
        .chain(std::iter::once(&layout.target))
    {
        lo = (lo.0.min(x), lo.1.min(z));
        hi = (hi.0.max(x), hi.1.max(z));
    }
    for _ in 0..count {
        let x = rng.range(lo.0 - margin, hi.0 + margin);
        let z = rng.range(lo.1 - margin, hi.1 + margin);
        if layout.clear(x, z, clearance) {
            f(rng, x, z);
        }
    }
}

/// Calls `f(x, z, yaw)` every `step` metres along each leg at each lateral offset. Legs
/// reach `before` metres past both ends; the last one runs on past the target by `after`.
pub(crate) fn along_legs(
    layout: &Layout,
    step: f32,
    laterals: &[f32],
    before: f32,
    after: f32,
    mut f: impl FnMut(f32, f32, f32),
) {
    let mut legs = layout.legs.clone();
    let reach = layout.final_leg(0.0).len;
    match legs.last_mut() {
        Some(last) => last.len += reach,
        None => legs.push(layout.final_leg(0.0)),
    }
    let count = legs.len();
    for (k, leg) in legs.iter().enumerate() {
        let yaw = leg.yaw();
        let tail = if k + 1 == count { after } else { before };
        let n = ((leg.len + before + tail) / step).ceil() as usize;
        for i in 0..=n {
            let s = -before + i as f32 * step;
            for &lat in laterals {
                let (x, z) = leg.at(s, lat);
                f(x, z, yaw);
            }
        }
    }
}
