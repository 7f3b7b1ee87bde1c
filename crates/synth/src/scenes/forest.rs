//! Forest: dense broadleaf trees and conifers over leaf litter, undergrowth, rocks and
//! fallen logs beside a dirt trail; the target is a boulder, a stump or a signpost.

use super::super::class::ObjectClass;
use super::super::geometry::{Shape, Yaw};
use super::super::layout::Layout;
use super::super::material::{Material, Tex, srgb};
use super::super::math::Vec3;
use super::super::props::{self, Common};
use super::super::rng::Rng;
use super::super::scene::{Ground, SceneBuilder, Sky};
use super::{Generated, SceneText, scatter};

pub(super) fn generate(rng: &mut Rng, lay: &Layout) -> Generated {
    let mut b = SceneBuilder::default();
    let c = Common::register(&mut b);
    let moss = b.material(Material::new(srgb(0.42, 0.48, 0.36), Tex::Rock));
    let under = b.material(Material::new(srgb(0.24, 0.42, 0.16), Tex::Leaves));
    let conifers = rng.range(0.2, 0.6);
    scatter(rng, lay, 30.0, 700, 0.6, |rng, x, z| {
        let h = rng.range(7.0, 14.0);
        if rng.chance(conifers) {
            props::conifer(&mut b, &c, x, z, h);
        } else {
            props::tree(&mut b, &c, rng, x, z, h);
        }
    });
    scatter(rng, lay, 20.0, 500, 0.5, |rng, x, z| {
        if rng.chance(0.7) {
            {
                let size = rng.range(0.3, 0.8);
                props::bush(&mut b, under, rng, x, z, size);
            }
        } else {
            {
                let size = rng.range(0.2, 0.6);
                props::rock(&mut b, moss, rng, x, z, size);
            }
        }
    });
    let logs_start = b.mark();
    scatter(rng, lay, 15.0, 25, 2.5, |rng, x, z| {
        let yaw = rng.range(0.0, std::f32::consts::PI);
        if lay.clear_rect(x, z, yaw, 0.2, 2.0) {
            props::block(
                &mut b,
                x,
                z,
                0.0,
                yaw,
                Vec3::new(0.18, 0.16, rng.range(1.2, 2.2)),
                c.bark,
            );
        }
    });
    b.class_from(logs_start, ObjectClass::Log);
    let (tx, tz) = lay.target;
    let target_start = b.mark();
    let target = match rng.int(0, 2) {
        0 => {
            b.add(
                Shape::ellipsoid(
                    Vec3::new(tx, 0.25, tz),
                    Vec3::new(0.65, 0.7, 0.55),
                    Yaw::new(lay.end_yaw),
                ),
                moss,
            );
            b.class_from(target_start, ObjectClass::Rock);
            "the big mossy rock"
        }
        1 => {
            b.add(
                Shape::Cylinder {
                    base: Vec3::new(tx, 0.0, tz),
                    r: 0.4,
                    h: 0.55,
                },
                c.bark,
            );
            b.class_from(target_start, ObjectClass::Stump);
            "the tree stump"
        }
        _ => {
            let sign = b.material(Material::new(srgb(0.75, 0.6, 0.35), Tex::Planks));
            props::block(
                &mut b,
                tx,
                tz,
                0.0,
                lay.end_yaw,
                Vec3::new(0.06, 0.7, 0.06),
                c.wood,
            );
            props::block(
                &mut b,
                tx,
                tz,
                0.95,
                lay.end_yaw + 0.3,
                Vec3::new(0.4, 0.12, 0.03),
                sign,
            );
            b.class_from(target_start, ObjectClass::Sign);
            "the wooden signpost"
        }
    };
    b.target_from(target_start);
    let ground = Ground {
        base: srgb(0.30, 0.27, 0.17),
        patches: srgb(0.26, 0.36, 0.16),
        patch_size: 3.0,
        path: srgb(0.46, 0.38, 0.28),
        path_half: 0.5,
        path_line: lay.corridor_line.clone(),
        grain: 0.3,
        furrows: 0.0,
    };
    let sky = Sky {
        horizon: srgb(0.7, 0.78, 0.74),
        ambient: Vec3::new(0.5, 0.55, 0.55),
        fog: 0.022,
        clouds: 0.5,
        ..Sky::default()
    };
    Generated {
        scene: b.finish(ground, sky),
        text: SceneText {
            setting: "on a trail in a forest".into(),
            view: "There are many trees and bushes around you".into(),
            target: target.into(),
            turn_at: "where the trail bends".into(),
            way: "the trail".into(),
        },
    }
}
