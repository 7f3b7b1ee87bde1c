//! Village: a lane between houses with gable roofs, garden walls, fences and trees, a
//! person outside; the target is a person, a green gate or a red mailbox.

use super::super::class::ObjectClass;
use super::super::geometry::Shape;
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
    let walls = [
        b.material(Material::new(srgb(0.9, 0.86, 0.76), Tex::Plain)),
        b.material(Material::new(srgb(0.8, 0.62, 0.45), Tex::Brick)),
        b.material(Material::new(srgb(0.93, 0.8, 0.5), Tex::Plain)),
        b.material(Material::new(srgb(0.7, 0.72, 0.7), Tex::Plain)),
    ];
    let roofs = [
        b.material(Material::new(srgb(0.6, 0.25, 0.18), Tex::Tiles)),
        b.material(Material::new(srgb(0.3, 0.3, 0.34), Tex::Tiles)),
    ];
    let door = b.material(Material::new(srgb(0.45, 0.26, 0.16), Tex::Planks));
    let glass = b.material(Material::new(srgb(0.3, 0.38, 0.45), Tex::Plain));
    let stone = b.material(Material::new(srgb(0.62, 0.6, 0.56), Tex::Brick));
    // Houses on both sides of the lane, a low wall in front of each.
    let mut sub = Rng::new(rng.next_u64());
    let mut houses = Vec::new();
    along_legs(lay, 8.5, &[6.0, -6.0], 0.0, 12.0, |x, z, yaw| {
        houses.push((x, z, yaw))
    });
    for (i, &(x, z, yaw)) in houses.iter().enumerate() {
        let side = if i % 2 == 0 { 1.0 } else { -1.0 };
        let (w, d, h) = (
            sub.range(4.5, 6.0),
            sub.range(5.5, 7.5),
            sub.range(2.6, 3.6),
        );
        let hyaw = if side > 0.0 {
            yaw
        } else {
            yaw + std::f32::consts::PI
        };
        let (s, cy) = yaw.sin_cos();
        let push = side * (w * 0.5 - 2.2);
        let (hx, hz) = (x + cy * push, z - s * push);
        if lay.clear_rect(hx, hz, hyaw, w * 0.5 + 0.3, d * 0.5 + 0.3) {
            let m = HouseMats {
                wall: *sub.pick(&walls),
                roof: *sub.pick(&roofs),
                door,
                window: glass,
            };
            props::house(&mut b, m, hx, hz, hyaw, w, d, h);
        }
        let wall_lat = side * 2.2;
        let (wx, wz) = (
            x - cy * (side * 6.0 - wall_lat),
            z + s * (side * 6.0 - wall_lat),
        );
        for seg in [-1.0f32, 1.0] {
            let (sx, sz) = (wx + s * seg * 2.3, wz + cy * seg * 2.3);
            if lay.clear_rect(sx, sz, yaw, 0.15, 1.8) {
                let wall = b.mark();
                props::block(&mut b, sx, sz, 0.0, yaw, Vec3::new(0.15, 0.45, 1.8), stone);
                b.class_from(wall, ObjectClass::Building);
            }
        }
    }
    scatter(rng, lay, 25.0, 80, 3.0, |rng, x, z| {
        if lay.distance(x, z) > 9.0 {
            {
                let size = rng.range(5.0, 9.0);
                props::tree(&mut b, &c, rng, x, z, size);
            }
        }
    });
    // Someone standing in a doorway along the way.
    let shirt = b.material(Material::new(srgb(0.2, 0.35, 0.75), Tex::Plain));
    let leg = lay.first_leg();
    let (px, pz) = leg.at(
        leg.len * 0.6 + 2.0,
        if rng.chance(0.5) { 1.8 } else { -1.8 },
    );
    if lay.clear(px, pz, 0.4) {
        props::person(&mut b, &c, shirt, px, pz, leg.yaw() + std::f32::consts::PI);
    }
    let (tx, tz) = lay.target;
    let target_start = b.mark();
    let target = match rng.int(0, 2) {
        0 => {
            let coat = b.material(Material::new(srgb(0.85, 0.55, 0.15), Tex::Plain));
            props::person(&mut b, &c, coat, tx, tz, lay.end_yaw + std::f32::consts::PI);
            b.class_from(target_start, ObjectClass::Person);
            "the person in the orange coat"
        }
        1 => {
            let green = b.material(Material::new(srgb(0.2, 0.5, 0.3), Tex::Planks));
            props::block(
                &mut b,
                tx,
                tz,
                0.0,
                // Across the path (thin along the heading), facing the robot.
                lay.end_yaw,
                Vec3::new(0.9, 0.6, 0.04),
                green,
            );
            // Posts either side of the panel, across the heading.
            for u in [-1.05f32, 1.05] {
                let (s, cy) = lay.end_yaw.sin_cos();
                props::block(
                    &mut b,
                    tx + cy * u,
                    tz - s * u,
                    0.0,
                    0.0,
                    Vec3::new(0.12, 0.75, 0.12),
                    stone,
                );
            }
            b.class_from(target_start, ObjectClass::Fence);
            "the green wooden gate"
        }
        _ => {
            let red = b.material(Material::new(srgb(0.8, 0.12, 0.1), Tex::Plain));
            props::block(
                &mut b,
                tx,
                tz,
                0.0,
                lay.end_yaw,
                Vec3::new(0.05, 0.5, 0.05),
                c.wood,
            );
            b.add(
                Shape::Box {
                    c: Vec3::new(tx, 1.15, tz),
                    h: Vec3::new(0.2, 0.17, 0.25),
                    yaw: super::super::geometry::Yaw::new(lay.end_yaw),
                },
                red,
            );
            b.class_from(target_start, ObjectClass::Mailbox);
            "the red mailbox"
        }
    };
    b.target_from(target_start);
    // A house closing the view beyond the target.
    let end = lay.final_leg(0.0);
    let (ex, ez) = end.at(end.len + 7.0, 0.0);
    if lay.clear(ex, ez, 3.0) {
        let m = HouseMats {
            wall: *rng.pick(&walls),
            roof: *rng.pick(&roofs),
            door,
            window: glass,
        };
        props::house(
            &mut b,
            m,
            ex,
            ez,
            end.yaw() + std::f32::consts::FRAC_PI_2,
            5.0,
            8.0,
            3.2,
        );
    }
    let ground = Ground {
        base: srgb(0.42, 0.5, 0.3),
        patches: srgb(0.5, 0.5, 0.4),
        patch_size: 4.0,
        path: srgb(0.5, 0.49, 0.47),
        path_half: 1.6,
        path_line: lay.corridor_line.clone(),
        grain: 0.3,
        furrows: 0.0,
    };
    let sky = Sky {
        clouds: rng.range(0.3, 0.6),
        ..Sky::default()
    };
    Generated {
        scene: b.finish(ground, sky),
        text: SceneText {
            setting: "on a lane in a village".into(),
            view: "There are houses on both sides of the lane".into(),
            target: target.into(),
            turn_at: "at the corner".into(),
            way: "the lane".into(),
        },
    }
}
