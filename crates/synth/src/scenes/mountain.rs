//! Mountain: a stony trail between rising slopes, boulders, sparse conifers and snowy peaks
//! in the distance; the target is a stone cairn, a boulder or a small hut.

use super::super::class::ObjectClass;
use super::super::geometry::{Plane, Shape, Yaw};
use super::super::layout::Layout;
use super::super::material::{Material, Tex, srgb};
use super::super::math::Vec3;
use super::super::props::{self, Common, HouseMats};
use super::super::rng::Rng;
use super::super::scene::{Ground, SceneBuilder, Sky};
use super::{Generated, SceneText, along_legs, scatter};

pub(super) fn generate(rng: &mut Rng, lay: &Layout) -> Generated {
    let mut b = SceneBuilder::default();
    let c = Common::register(&mut b);
    let slope = b.material(Material::new(srgb(0.50, 0.50, 0.36), Tex::Rock));
    let scree = b.material(Material::new(srgb(0.58, 0.56, 0.53), Tex::Rock));
    let peak = b.material(Material::new(srgb(0.45, 0.44, 0.46), Tex::Snow(70.0)));
    // Slopes rise away from the trail on both sides, in 4 m pieces.
    let near = rng.range(2.0, 3.0);
    let steep = rng.range(0.35, 0.6);
    let mut pieces = Vec::new();
    along_legs(lay, 3.5, &[1.0, -1.0], 2.0, 20.0, |x, z, yaw| {
        pieces.push((x, z, yaw))
    });
    for (i, &(x, z, yaw)) in pieces.iter().enumerate() {
        let side = if i % 2 == 0 { 1.0 } else { -1.0 };
        let width = 14.0;
        let rise = width * steep * rng.range(0.8, 1.2);
        // Origin at the foot of the slope, `near` m to the side of the leg's centre line.
        let y = Yaw::new(yaw);
        let o = y.to_world(Vec3::new(side * (near - 1.0), 0.0, 0.0));
        let (fx, fz) = (x + o.x, z + o.z);
        // Footprint check: the whole wedge must stay out of the corridor.
        let mid = y.to_world(Vec3::new(side * width * 0.5, 0.0, 0.0));
        if !lay.clear_rect(fx + mid.x, fz + mid.z, yaw, width * 0.5, 2.2) {
            continue;
        }
        let piece = b.mark();
        b.add(
            wedge(Vec3::new(fx, 0.0, fz), y, side, width, rise, 2.2),
            slope,
        );
        b.class_from(piece, ObjectClass::Hill);
    }
    scatter(rng, lay, 25.0, 260, 0.5, |rng, x, z| {
        let d = lay.distance(x, z);
        if d < near + 1.0 {
            {
                let size = rng.range(0.15, 0.45);
                props::rock(&mut b, scree, rng, x, z, size);
            }
        } else if rng.chance(0.15) {
            props::conifer(&mut b, &c, x, z, rng.range(4.0, 8.0));
        } else if rng.chance(0.3) {
            {
                let size = rng.range(0.5, 1.6);
                props::rock(&mut b, c.rock, rng, x, z, size);
            }
        }
    });
    let leg = lay.final_leg(0.0);
    let peaks = b.mark();
    for k in 0..7 {
        let a = leg.yaw() + (k as f32 - 3.0) * 0.45 + rng.range(-0.15, 0.15);
        let dist = rng.range(220.0, 330.0);
        let r = rng.range(80.0, 140.0);
        b.add(
            Shape::Cone {
                base: Vec3::new(a.sin() * dist, -10.0, a.cos() * dist),
                r,
                h: r * rng.range(0.6, 0.95),
            },
            peak,
        );
    }
    b.class_from(peaks, ObjectClass::Hill);
    let (tx, tz) = lay.target;
    let target_start = b.mark();
    let target = match rng.int(0, 2) {
        0 => {
            for k in 0..4 {
                let r = 0.32 - k as f32 * 0.06;
                b.add(
                    Shape::ellipsoid(
                        Vec3::new(tx, 0.1 + k as f32 * 0.22, tz),
                        Vec3::new(r, 0.13, r * 0.9),
                        Yaw::new(k as f32),
                    ),
                    c.rock,
                );
            }
            b.class_from(target_start, ObjectClass::Cairn);
            "the stone cairn"
        }
        1 => {
            b.add(
                Shape::ellipsoid(
                    Vec3::new(tx, 0.3, tz),
                    Vec3::new(0.8, 0.75, 0.6),
                    Yaw::new(lay.end_yaw),
                ),
                c.rock,
            );
            b.class_from(target_start, ObjectClass::Rock);
            "the large boulder"
        }
        _ => {
            let wall = b.material(Material::new(srgb(0.5, 0.38, 0.26), Tex::Planks));
            let roof = b.material(Material::new(srgb(0.3, 0.28, 0.27), Tex::Tiles));
            let dark = b.material(Material::new(srgb(0.2, 0.16, 0.12), Tex::Plain));
            let (hx, hz) = (tx + lay.end_yaw.sin() * 1.2, tz + lay.end_yaw.cos() * 1.2);
            props::house(
                &mut b,
                HouseMats {
                    wall,
                    roof,
                    door: dark,
                    window: dark,
                },
                hx,
                hz,
                lay.end_yaw - std::f32::consts::FRAC_PI_2,
                2.6,
                3.2,
                2.1,
            );
            b.class_from(target_start, ObjectClass::Building);
            "the small wooden hut"
        }
    };
    b.target_from(target_start);
    let ground = Ground {
        base: srgb(0.45, 0.47, 0.32),
        patches: srgb(0.52, 0.5, 0.45),
        patch_size: 5.0,
        path: srgb(0.6, 0.56, 0.5),
        path_half: 0.55,
        path_line: lay.corridor_line.clone(),
        grain: 0.3,
        furrows: 0.0,
    };
    let sky = Sky {
        zenith: srgb(0.3, 0.5, 0.85),
        fog: 0.004,
        clouds: rng.range(0.2, 0.5),
        ..Sky::default()
    };
    Generated {
        scene: b.finish(ground, sky),
        text: SceneText {
            setting: "on a mountain trail".into(),
            view: "There are rocky slopes on both sides of you".into(),
            target: target.into(),
            turn_at: "where the trail turns".into(),
            way: "the stony trail".into(),
        },
    }
}

/// A slope piece: its foot runs along local z at x = 0, and it rises to `rise` at
/// x = side·width; `half_len` long either way.
fn wedge(c: Vec3, yaw: Yaw, side: f32, width: f32, rise: f32, half_len: f32) -> Shape {
    let planes = [
        Plane::through(Vec3::new(0.0, -1.0, 0.0), Vec3::splat(0.0)),
        Plane::through(Vec3::new(0.0, 0.0, 1.0), Vec3::new(0.0, 0.0, half_len)),
        Plane::through(Vec3::new(0.0, 0.0, -1.0), Vec3::new(0.0, 0.0, -half_len)),
        Plane::through(Vec3::new(side, 0.0, 0.0), Vec3::new(side * width, 0.0, 0.0)),
        // The slope face: outward normal points up and back towards the trail.
        Plane::through(Vec3::new(-side * rise, width, 0.0), Vec3::splat(0.0)),
    ];
    let (x0, x1) = if side < 0.0 {
        (-width, 0.0)
    } else {
        (0.0, width)
    };
    Shape::hull(
        c,
        yaw,
        &planes,
        Vec3::new(x0, 0.0, -half_len),
        Vec3::new(x1, rise, half_len),
    )
}
