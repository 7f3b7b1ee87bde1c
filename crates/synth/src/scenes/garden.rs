//! Garden: a lawn with a gravel path, raised flower beds, clipped hedges, round bushes, a
//! low picket fence and a few trees; the target is a bench, a flower bed or a big bush.

use super::super::class::ObjectClass;
use super::super::layout::Layout;
use super::super::material::{Material, Tex, srgb};
use super::super::math::Vec3;
use super::super::props::{self, Common};
use super::super::rng::Rng;
use super::super::scene::{Ground, SceneBuilder, Sky};
use super::{Generated, SceneText, along_legs, scatter};

pub(super) fn generate(rng: &mut Rng, lay: &Layout) -> Generated {
    let mut b = SceneBuilder::default();
    let c = Common::register(&mut b);
    let flowers = [
        b.material(Material::new(srgb(0.85, 0.2, 0.25), Tex::Leaves)),
        b.material(Material::new(srgb(0.95, 0.8, 0.2), Tex::Leaves)),
        b.material(Material::new(srgb(0.65, 0.35, 0.8), Tex::Leaves)),
        b.material(Material::new(srgb(0.95, 0.95, 0.92), Tex::Leaves)),
    ];
    let hedge = b.material(Material::new(srgb(0.2, 0.42, 0.17), Tex::Leaves));
    let paint = b.material(Material::new(srgb(0.93, 0.93, 0.9), Tex::Plain));
    // Raised beds and hedge blocks alternate along both sides of the path.
    let mut k = 0u32;
    let mut sub = Rng::new(rng.next_u64());
    along_legs(lay, 3.2, &[1.5, -1.5], 0.0, 10.0, |x, z, yaw| {
        k += 1;
        match k % 4 {
            0 | 1 => {
                if lay.clear_rect(x, z, yaw, 0.5, 1.3) {
                    let f = *sub.pick(&flowers);
                    props::planter(&mut b, &c, &mut sub, x, z, yaw, 2.6, f);
                }
            }
            2 => {
                if lay.clear_rect(x, z, yaw, 0.4, 1.4) {
                    let hedge_start = b.mark();
                    props::block(
                        &mut b,
                        x,
                        z,
                        0.0,
                        yaw,
                        Vec3::new(0.4, sub.range(0.4, 0.6), 1.4),
                        hedge,
                    );
                    b.class_from(hedge_start, ObjectClass::Bush);
                }
            }
            _ => {
                if lay.clear(x, z, 0.7) {
                    {
                        let size = sub.range(0.5, 0.75);
                        props::bush(&mut b, c.leaves[1], &mut sub, x, z, size);
                    }
                }
            }
        }
    });
    // A picket fence farther out on both sides.
    let fence_start = b.mark();
    along_legs(lay, 0.25, &[3.3, -3.3], 1.0, 8.0, |x, z, yaw| {
        if lay.clear(x, z, 0.1) {
            props::block(&mut b, x, z, 0.0, yaw, Vec3::new(0.04, 0.42, 0.015), paint);
        }
    });
    b.class_from(fence_start, ObjectClass::Fence);
    scatter(rng, lay, 20.0, 60, 3.5, |rng, x, z| {
        if lay.distance(x, z) > 5.0 {
            if rng.chance(0.5) {
                {
                    let size = rng.range(4.0, 7.0);
                    props::tree(&mut b, &c, rng, x, z, size);
                }
            } else {
                {
                    let size = rng.range(0.6, 1.1);
                    props::bush(&mut b, c.leaves[0], rng, x, z, size);
                }
            }
        }
    });
    let (tx, tz) = lay.target;
    let yaw = lay.end_yaw + std::f32::consts::FRAC_PI_2;
    let target_start = b.mark();
    let target = match rng.int(0, 2) {
        0 => {
            let seat = b.material(Material::new(srgb(0.6, 0.42, 0.25), Tex::Planks));
            props::block(&mut b, tx, tz, 0.4, yaw, Vec3::new(0.7, 0.03, 0.22), seat);
            let back = Vec3::new(0.7, 0.2, 0.03);
            let o = (lay.end_yaw.sin() * 0.2, lay.end_yaw.cos() * 0.2);
            props::block(&mut b, tx + o.0, tz + o.1, 0.55, yaw, back, seat);
            for &u in &[-0.6f32, 0.6] {
                let (s, cy) = yaw.sin_cos();
                props::block(
                    &mut b,
                    tx + cy * u,
                    tz - s * u,
                    0.0,
                    yaw,
                    Vec3::new(0.04, 0.2, 0.2),
                    c.wood,
                );
            }
            b.class_from(target_start, ObjectClass::Bench);
            "the wooden bench"
        }
        1 => {
            props::planter(&mut b, &c, rng, tx, tz, yaw, 1.6, flowers[0]);
            b.class_from(target_start, ObjectClass::Planter);
            "the raised flower bed with red flowers"
        }
        _ => {
            props::bush(&mut b, c.leaves[2], rng, tx, tz, 0.7);
            b.class_from(target_start, ObjectClass::Bush);
            "the big round bush"
        }
    };
    b.target_from(target_start);
    let ground = Ground {
        base: srgb(0.36, 0.55, 0.22),
        patches: srgb(0.42, 0.58, 0.25),
        patch_size: 4.0,
        path: srgb(0.72, 0.68, 0.6),
        path_half: 0.65,
        path_line: lay.corridor_line.clone(),
        grain: 0.25,
        furrows: 0.0,
    };
    let sky = Sky {
        clouds: rng.range(0.3, 0.6),
        ..Sky::default()
    };
    Generated {
        scene: b.finish(ground, sky),
        text: SceneText {
            setting: "on a gravel path in a garden".into(),
            view: "There are flower beds and bushes beside the path".into(),
            target: target.into(),
            turn_at: "where the path turns".into(),
            way: "the gravel path".into(),
        },
    }
}
