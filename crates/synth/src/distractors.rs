//! `synth --distractors`: near objects at the edges of the view at the stop, while the
//! target stays straight ahead, so the smallest depth values of the last frames sit away
//! from the target — the failure the MDE-AgriVLN paper describes ("misaligns an object
//! between the camera image and the depth image"), reproducible at will.
//!
//! Two objects per episode, one on each side of the final heading: a plant, a post or a
//! crate, 0.3 to 1.5 m ahead of the stop pose (depth along the optical axis), 35° to 44°
//! off the axis (the view is 100° wide, so they stand near a side; tall ones reach the
//! top corners, crates sit in the bottom ones). Their size is kept below a quarter of
//! their distance, so they never reach the target's part of the view. Everything is drawn
//! from the episode seed.

use serde_json::{Value, json};

use super::class::ObjectClass;
use super::geometry::{Shape, Yaw};
use super::material::{Material, Tex, srgb};
use super::math::Vec3;
use super::rng::{Rng, mix64};
use super::scene::{Object, Scene};
use super::trajectory::Trajectory;

/// One placed distractor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Distractor {
    /// Plant, post or crate.
    pub class: ObjectClass,
    /// Metres ahead of the stop pose, along the final heading.
    pub forward: f32,
    /// Metres to the right of the final heading (negative: left).
    pub(crate) lateral: f32,
    /// Height of its top above the ground.
    pub height: f32,
    /// World position (x, z).
    pub at: (f32, f32),
}

impl Distractor {
    /// The record info.json keeps under `"distractors"`.
    pub fn to_json(&self) -> Value {
        let r = |v: f32| (f64::from(v) * 1000.0).round() / 1000.0;
        json!({
            "class": self.class.name(),
            "side": if self.lateral < 0.0 { "left" } else { "right" },
            "forward_m": r(self.forward),
            "lateral_m": r(self.lateral),
            "height_m": r(self.height),
            "x": r(self.at.0),
            "z": r(self.at.1),
        })
    }
}

/// Draws the distractors of an episode from its seed and route.
pub fn place(seed: u64, trajectory: &Trajectory) -> Vec<Distractor> {
    let mut rng = Rng::new(mix64(seed ^ 0xD157_AC70));
    let end = trajectory.end_pose();
    let (hx, hz) = (end.yaw.sin() as f32, end.yaw.cos() as f32);
    let (px, pz) = (end.x as f32, end.z as f32);
    let kinds = [ObjectClass::Plant, ObjectClass::Post, ObjectClass::Crate];
    let first_left = rng.chance(0.5);
    (0..2)
        .map(|k| {
            let class = *rng.pick(&kinds);
            let side = if (k == 0) == first_left { -1.0 } else { 1.0 };
            let forward = rng.range(0.3, 1.5);
            let angle = rng.range(35.0, 44.0).to_radians();
            let lateral = side * forward * angle.tan();
            let height = match class {
                ObjectClass::Plant => rng.range(0.8, 1.4),
                ObjectClass::Post => rng.range(1.0, 1.4),
                _ => 0.0,
            };
            // Right of heading (hx, hz) is (hz, −hx).
            let at = (
                px + hx * forward + hz * lateral,
                pz + hz * forward - hx * lateral,
            );
            let mut d = Distractor {
                class,
                forward,
                lateral,
                height,
                at,
            };
            if class == ObjectClass::Crate {
                d.height = 2.0 * crate_half(&d);
            }
            d
        })
        .collect()
}

/// How far the object is from the camera along the ground.
fn reach(d: &Distractor) -> f32 {
    (d.forward * d.forward + d.lateral * d.lateral).sqrt()
}

fn crate_half(d: &Distractor) -> f32 {
    (0.25 * reach(d)).min(0.25)
}

/// Adds the distractors to a finished scene (its tree is built again; object order, and
/// so every other pixel, is unchanged).
pub(crate) fn add_to(scene: Scene, ds: &[Distractor]) -> Scene {
    let Scene {
        mut objects,
        mut materials,
        ground,
        sky,
        mut tags,
        ..
    } = scene;
    let mut material = |m: Material| {
        materials.push(m);
        (materials.len() - 1) as u16
    };
    let leaves = material(Material::new(srgb(0.30, 0.55, 0.18), Tex::Leaves));
    let wood = material(Material::new(srgb(0.50, 0.36, 0.22), Tex::Planks));
    let planks = material(Material::new(srgb(0.66, 0.52, 0.32), Tex::Planks));
    for d in ds {
        let (x, z) = d.at;
        let start = objects.len();
        match d.class {
            ObjectClass::Plant => {
                let r = (0.25 * reach(d)).min(0.2);
                objects.push(Object {
                    shape: Shape::ellipsoid(
                        Vec3::new(x, d.height * 0.5, z),
                        Vec3::new(r, d.height * 0.5, r),
                        Yaw::ZERO,
                    ),
                    material: leaves,
                });
            }
            ObjectClass::Post => objects.push(Object {
                shape: Shape::Cylinder {
                    base: Vec3::new(x, 0.0, z),
                    r: 0.05,
                    h: d.height,
                },
                material: wood,
            }),
            _ => {
                let h = crate_half(d);
                objects.push(Object {
                    shape: Shape::Box {
                        c: Vec3::new(x, h, z),
                        h: Vec3::splat(h),
                        yaw: Yaw::new(0.3),
                    },
                    material: planks,
                });
            }
        }
        tags.extend((start..objects.len()).map(|_| super::class::Tag {
            class: d.class,
            target: false,
        }));
    }
    let mut out = Scene::new(objects, materials, ground, sky);
    out.tags = tags;
    out
}
