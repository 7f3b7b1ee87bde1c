//! Farm: crop rows on furrowed soil either side of a dirt track, a fence, a red barn, tree
//! lines and low hills; the target is a farmer, a water tank or a marker post.

use super::super::class::ObjectClass;
use super::super::geometry::{Shape, Yaw};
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
    let crops = [
        b.material(Material::new(srgb(0.33, 0.55, 0.17), Tex::Leaves)),
        b.material(Material::new(srgb(0.42, 0.60, 0.20), Tex::Leaves)),
    ];
    let crop = crops[rng.int(0, 1) as usize];
    let plant_r = rng.range(0.14, 0.2);
    let spacing = 0.32;
    let row_gap = rng.range(0.65, 0.8);
    let laterals: Vec<f32> = (0..7)
        .flat_map(|k| {
            let l = 0.85 + k as f32 * row_gap;
            [l, -l]
        })
        .collect();
    let mut jitter = Rng::new(rng.next_u64());
    let crops_start = b.mark();
    along_legs(lay, spacing, &laterals, 2.0, 14.0, |x, z, _| {
        let r = plant_r * jitter.range(0.75, 1.15);
        let (x, z) = (x + jitter.range(-0.04, 0.04), z + jitter.range(-0.04, 0.04));
        if lay.clear(x, z, r) {
            b.add(
                Shape::ellipsoid(
                    Vec3::new(x, r * 0.9, z),
                    Vec3::new(r, r * jitter.range(1.1, 1.6), r),
                    Yaw::ZERO,
                ),
                crop,
            );
        }
    });
    b.class_from(crops_start, ObjectClass::CropRow);
    // A fence along the field edge on one side, beyond the rows.
    let leg = lay.first_leg();
    let side = if rng.chance(0.5) { 1.0 } else { -1.0 };
    let edge = side * (0.85 + 7.0 * row_gap + 0.8);
    let fence_mat = c.wood;
    let (a, e) = (leg.at(-3.0, edge), leg.at(leg.len + 25.0, edge));
    if lay.clear_rect((a.0 + e.0) * 0.5, (a.1 + e.1) * 0.5, leg.yaw(), 0.1, 0.1) {
        props::fence(&mut b, fence_mat, a, e, 1.1);
    }
    // A barn off to the side, far enough to sit behind the crops.
    let red = b.material(Material::new(srgb(0.62, 0.18, 0.14), Tex::Planks));
    let roof = b.material(Material::new(srgb(0.35, 0.33, 0.32), Tex::Tiles));
    let white = b.material(Material::new(srgb(0.9, 0.88, 0.82), Tex::Plain));
    let glass = b.material(Material::new(srgb(0.25, 0.3, 0.35), Tex::Plain));
    let (bx, bz) = leg.at(
        leg.len + rng.range(8.0, 16.0),
        -side * rng.range(13.0, 18.0),
    );
    if lay.clear(bx, bz, 6.0) {
        props::house(
            &mut b,
            HouseMats {
                wall: red,
                roof,
                door: white,
                window: glass,
            },
            bx,
            bz,
            leg.yaw() + 1.2,
            7.0,
            10.0,
            4.0,
        );
    }
    // Tree lines and hills on the horizon.
    scatter(rng, lay, 45.0, 90, 4.0, |rng, x, z| {
        let d = lay.distance(x, z);
        if d > 22.0 {
            {
                let size = rng.range(5.0, 9.0);
                props::tree(&mut b, &c, rng, x, z, size);
            }
        }
    });
    let hill = b.material(Material::new(srgb(0.45, 0.55, 0.30), Tex::Plain));
    let hills_start = b.mark();
    for k in 0..6 {
        let a = leg.yaw() + (k as f32 - 2.5) * 0.6 + rng.range(-0.2, 0.2);
        let dist = rng.range(140.0, 220.0);
        let r = rng.range(60.0, 110.0);
        b.add(
            Shape::ellipsoid(
                Vec3::new(a.sin() * dist, -r * 0.75, a.cos() * dist),
                Vec3::new(r * 1.6, r, r),
                Yaw::new(a),
            ),
            hill,
        );
    }
    b.class_from(hills_start, ObjectClass::Hill);
    // The target.
    let (tx, tz) = lay.target;
    let target_start = b.mark();
    let target = match rng.int(0, 2) {
        0 => {
            let shirt = b.material(Material::new(srgb(0.78, 0.15, 0.12), Tex::Plain));
            props::person(
                &mut b,
                &c,
                shirt,
                tx,
                tz,
                lay.end_yaw + std::f32::consts::PI,
            );
            "the farmer in the red shirt"
        }
        1 => {
            let tank = b.material(Material::new(srgb(0.2, 0.38, 0.7), Tex::Plain));
            b.add(
                Shape::Cylinder {
                    base: Vec3::new(tx, 0.0, tz),
                    r: 0.45,
                    h: 1.1,
                },
                tank,
            );
            b.class_from(target_start, ObjectClass::Tank);
            "the blue water tank"
        }
        _ => {
            let post = b.material(Material::new(srgb(0.92, 0.9, 0.85), Tex::Plain));
            props::block(
                &mut b,
                tx,
                tz,
                0.0,
                lay.end_yaw,
                Vec3::new(0.06, 0.6, 0.06),
                c.wood,
            );
            props::block(
                &mut b,
                tx,
                tz,
                0.85,
                lay.end_yaw,
                Vec3::new(0.3, 0.2, 0.03),
                post,
            );
            b.class_from(target_start, ObjectClass::Sign);
            "the white sign post"
        }
    };
    b.target_from(target_start);
    let ground = Ground {
        base: srgb(0.42, 0.31, 0.21),
        patches: srgb(0.36, 0.27, 0.18),
        patch_size: 6.0,
        path: srgb(0.55, 0.46, 0.35),
        path_half: 0.55,
        path_line: lay.corridor_line.clone(),
        grain: 0.25,
        furrows: row_gap,
    };
    let sky = Sky {
        clouds: rng.range(0.2, 0.55),
        ..Sky::default()
    };
    Generated {
        scene: b.finish(ground, sky),
        text: SceneText {
            setting: "in the middle of a farm field".into(),
            view: "There are rows of crops on both sides of you".into(),
            target: target.into(),
            turn_at: "where the crop rows end".into(),
            way: "the track between the crop rows".into(),
        },
    }
}
