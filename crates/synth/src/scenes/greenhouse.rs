//! Greenhouse: a film-covered hall with steel posts and roof ribs, rows of blue plastic
//! boxes along the aisles; the target is the one box with plants growing in it.

use super::super::class::ObjectClass;
use super::super::geometry::{Plane, Shape, Yaw};
use super::super::layout::Layout;
use super::super::material::{Material, Tex, srgb};
use super::super::math::Vec3;
use super::super::props::{self, Common};
use super::super::rng::Rng;
use super::super::scene::{Ground, SceneBuilder, Sky};
use super::{Generated, SceneText};

pub(super) fn generate(rng: &mut Rng, lay: &Layout) -> Generated {
    let mut b = SceneBuilder::default();
    let c = Common::register(&mut b);
    let yaw0 = lay.first_leg().yaw();
    let y0 = Yaw::new(yaw0);
    let world = |u: f32, v: f32| {
        let o = y0.to_world(Vec3::new(u, 0.0, v));
        (o.x, o.z)
    };
    // The hall covers the route in the first leg's frame, with room on every side.
    let (mut ulo, mut uhi, mut vlo, mut vhi) = (0f32, 0f32, 0f32, 0f32);
    for &(x, z) in lay.corridor_line.iter().chain(std::iter::once(&lay.target)) {
        let l = y0.to_local(Vec3::new(x, 0.0, z));
        ulo = ulo.min(l.x);
        uhi = uhi.max(l.x);
        vlo = vlo.min(l.z);
        vhi = vhi.max(l.z);
    }
    let (ulo, uhi) = (ulo - rng.range(2.8, 4.0), uhi + rng.range(2.8, 4.0));
    let (vlo, vhi) = (vlo - 4.0, vhi + rng.range(6.0, 12.0));
    let (uc, vc) = ((ulo + uhi) * 0.5, (vlo + vhi) * 0.5);
    let (hw, hd) = ((uhi - ulo) * 0.5, (vhi - vlo) * 0.5);
    let wall_h = 2.3;
    let rise = hw * 0.35;

    let mut film = Material::new(srgb(0.86, 0.9, 0.88), Tex::Panels);
    film.casts_shadow = false;
    let film = b.material(film);
    let steel = b.material(Material::new(srgb(0.62, 0.64, 0.66), Tex::Plain));
    let blue = b.material(Material::new(srgb(0.12, 0.32, 0.72), Tex::Plain));

    let (cx, cz) = world(uc, vc);
    let frame_start = b.mark();
    // Walls: two long sides and two ends, as thin boxes of film.
    for &(u, v, hu, hv) in &[
        (ulo, vc, 0.03, hd),
        (uhi, vc, 0.03, hd),
        (uc, vlo, hw, 0.03),
        (uc, vhi, hw, 0.03),
    ] {
        let (x, z) = world(u, v);
        props::block(
            &mut b,
            x,
            z,
            0.0,
            yaw0,
            Vec3::new(hu, wall_h * 0.5, hv),
            film,
        );
    }
    // The roof's ridge runs along the hall (the gable's local z is the hall's v axis).
    b.add(
        props::gable(Vec3::new(cx, wall_h, cz), y0, hw, rise, hd),
        film,
    );
    // Posts, ribs and a ridge beam every 3 m.
    let bays = ((vhi - vlo) / 3.0).floor() as usize;
    for i in 0..=bays {
        let v = vlo + i as f32 * (vhi - vlo) / bays as f32;
        for &u in &[ulo + 0.08, uhi - 0.08] {
            let (x, z) = world(u, v);
            props::block(
                &mut b,
                x,
                z,
                0.0,
                yaw0,
                Vec3::new(0.04, wall_h * 0.5, 0.04),
                steel,
            );
        }
        for side in [-1.0f32, 1.0] {
            let (x, z) = world(uc, v);
            b.add(rib(Vec3::new(x, wall_h, z), y0, hw, rise, side), steel);
        }
    }
    let (rx, rz) = world(uc, vc);
    b.add(
        Shape::Box {
            c: Vec3::new(rx, wall_h + rise - 0.12, rz),
            h: Vec3::new(0.05, 0.05, hd),
            yaw: y0,
        },
        steel,
    );
    b.class_from(frame_start, ObjectClass::GreenhouseFrame);
    // Rows of blue boxes along the hall, broken where the route crosses them.
    let row_gap = 1.3;
    let mut u = uc - hw + 0.7;
    while u < uhi - 0.6 {
        let mut v = vlo + 0.8;
        while v < vhi - 0.6 {
            let (x, z) = world(u, v);
            if lay.clear_rect(x, z, yaw0, 0.34, 0.26) {
                let seedlings = if rng.chance(0.15) { 2 } else { 0 };
                props::blue_box(&mut b, &c, blue, rng, x, z, yaw0, 0.0, 0);
                if rng.chance(0.25) {
                    props::blue_box(&mut b, &c, blue, rng, x, z, yaw0, 0.33, seedlings);
                } else if seedlings > 0 {
                    // A lone seedling in an otherwise empty box.
                    let r = 0.07;
                    let seedling = b.mark();
                    b.add(
                        Shape::ellipsoid(
                            Vec3::new(x, 0.36, z),
                            Vec3::new(r, r * 1.4, r),
                            Yaw::ZERO,
                        ),
                        c.leaves[2],
                    );
                    b.class_from(seedling, ObjectClass::Plant);
                }
            }
            v += 0.72;
        }
        u += row_gap;
    }
    // The target: a blue box with big plants on it.
    let (tx, tz) = lay.target;
    let target_start = b.mark();
    props::blue_box(
        &mut b,
        &c,
        blue,
        rng,
        tx,
        tz,
        lay.end_yaw + std::f32::consts::FRAC_PI_2,
        0.0,
        3,
    );
    let fruit = b.material(Material::new(srgb(0.85, 0.2, 0.12), Tex::Plain));
    for k in 0..3 {
        let a = k as f32 * 2.1;
        b.add(
            Shape::ellipsoid(
                Vec3::new(
                    tx + a.sin() * 0.12,
                    0.62 + 0.05 * k as f32,
                    tz + a.cos() * 0.12,
                ),
                Vec3::splat(0.045),
                Yaw::ZERO,
            ),
            fruit,
        );
    }
    b.class_from(target_start, ObjectClass::Box);
    b.target_from(target_start);
    let ground = Ground {
        base: srgb(0.40, 0.33, 0.26),
        patches: srgb(0.46, 0.40, 0.33),
        patch_size: 3.0,
        path: srgb(0.62, 0.6, 0.56),
        path_half: 0.6,
        path_line: lay.corridor_line.clone(),
        grain: 0.25,
        furrows: 0.0,
    };
    let sky = Sky {
        ambient: Vec3::new(0.55, 0.58, 0.6),
        sun_color: Vec3::new(0.8, 0.78, 0.72),
        fog: 0.01,
        ..Sky::default()
    };
    Generated {
        scene: b.finish(ground, sky),
        text: SceneText {
            setting: "on the ground of a greenhouse".into(),
            view: "There are lots of blue boxes in your view".into(),
            target: "the blue box with plants planted on it".into(),
            turn_at: "at the end of the aisle".into(),
            way: "the aisle between the boxes".into(),
        },
    }
}

/// One half (`side` −1 left, +1 right) of a roof rib: a 4 cm steel strip just under the
/// film, from the eave to the ridge, in a frame at the hall's centre line at eave height.
fn rib(c: Vec3, yaw: Yaw, hw: f32, rise: f32, side: f32) -> Shape {
    let slope = Vec3::new(side * rise, hw, 0.0);
    let eave = Vec3::new(side * hw, 0.0, 0.0);
    let n = slope.normalized();
    let under = 0.03;
    let depth = 0.1;
    let planes = [
        Plane {
            n,
            d: n.dot(eave) - under,
        },
        Plane {
            n: -n,
            d: -(n.dot(eave) - under - depth),
        },
        Plane::through(Vec3::new(0.0, 0.0, 1.0), Vec3::new(0.0, 0.0, 0.03)),
        Plane::through(Vec3::new(0.0, 0.0, -1.0), Vec3::new(0.0, 0.0, -0.03)),
        Plane::through(Vec3::new(-side, 0.0, 0.0), Vec3::splat(0.0)),
        Plane::through(Vec3::new(side, 0.0, 0.0), eave),
    ];
    let (x0, x1) = if side < 0.0 { (-hw, 0.0) } else { (0.0, hw) };
    Shape::hull(
        c,
        yaw,
        &planes,
        Vec3::new(x0, -0.15, -0.03),
        Vec3::new(x1, rise, 0.03),
    )
}
