//! Reusable objects built from primitives: trees, bushes, rocks, fences, houses, planters,
//! the greenhouse's blue boxes and a person-shaped figure.

use super::class::ObjectClass;
use super::geometry::{Plane, Shape, Yaw};
use super::material::{Material, Tex, srgb};
use super::math::Vec3;
use super::rng::Rng;
use super::scene::SceneBuilder;

/// Materials most scenes share, registered once per scene.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Common {
    /// Tree bark.
    pub(crate) bark: u16,
    /// Broadleaf foliage, three shades.
    pub leaves: [u16; 3],
    /// Conifer needles.
    pub(crate) needles: u16,
    /// Grey stone.
    pub rock: u16,
    /// Weathered wood.
    pub(crate) wood: u16,
    pub(crate) skin: u16,
    /// Dark trousers.
    pub(crate) trousers: u16,
    /// Dark soil (planter tops).
    pub soil: u16,
}

impl Common {
    /// Registers the shared materials.
    pub fn register(b: &mut SceneBuilder) -> Common {
        Common {
            bark: b.material(Material::new(srgb(0.36, 0.27, 0.19), Tex::Bark)),
            leaves: [
                b.material(Material::new(srgb(0.28, 0.48, 0.18), Tex::Leaves)),
                b.material(Material::new(srgb(0.22, 0.40, 0.16), Tex::Leaves)),
                b.material(Material::new(srgb(0.38, 0.52, 0.20), Tex::Leaves)),
            ],
            needles: b.material(Material::new(srgb(0.16, 0.32, 0.18), Tex::Leaves)),
            rock: b.material(Material::new(srgb(0.55, 0.54, 0.52), Tex::Rock)),
            wood: b.material(Material::new(srgb(0.55, 0.40, 0.26), Tex::Planks)),
            skin: b.material(Material::new(srgb(0.85, 0.66, 0.52), Tex::Plain)),
            trousers: b.material(Material::new(srgb(0.18, 0.2, 0.28), Tex::Plain)),
            soil: b.material(Material::new(srgb(0.30, 0.22, 0.15), Tex::Rock)),
        }
    }
}

/// A box resting on the ground (or on `y0`), turned by `yaw`.
pub fn block(b: &mut SceneBuilder, x: f32, z: f32, y0: f32, yaw: f32, half: Vec3, m: u16) {
    b.add(
        Shape::Box {
            c: Vec3::new(x, y0 + half.y, z),
            h: half,
            yaw: Yaw::new(yaw),
        },
        m,
    );
}

/// A broadleaf tree of height about `h`.
pub fn tree(b: &mut SceneBuilder, c: &Common, rng: &mut Rng, x: f32, z: f32, h: f32) {
    let start = b.mark();
    let trunk_h = h * rng.range(0.35, 0.5);
    b.add(
        Shape::Cylinder {
            base: Vec3::new(x, 0.0, z),
            r: 0.08 + h * 0.02,
            h: trunk_h + 0.5,
        },
        c.bark,
    );
    let crown = (h - trunk_h) * 0.55;
    for k in 0..3 {
        let a = k as f32 * 2.1 + rng.range(0.0, 1.0);
        let off = if k == 0 { 0.0 } else { crown * 0.45 };
        let r = crown * rng.range(0.7, 1.0);
        b.add(
            Shape::ellipsoid(
                Vec3::new(
                    x + a.sin() * off,
                    trunk_h + crown * (if k == 0 { 1.0 } else { 0.75 }),
                    z + a.cos() * off,
                ),
                Vec3::new(r, r * 0.85, r),
                Yaw::ZERO,
            ),
            *rng.pick(&c.leaves),
        );
    }
    b.class_from(start, ObjectClass::Tree);
}

/// A conifer of height `h`.
pub fn conifer(b: &mut SceneBuilder, c: &Common, x: f32, z: f32, h: f32) {
    let start = b.mark();
    b.add(
        Shape::Cylinder {
            base: Vec3::new(x, 0.0, z),
            r: 0.05 + h * 0.015,
            h: h * 0.3,
        },
        c.bark,
    );
    b.add(
        Shape::Cone {
            base: Vec3::new(x, h * 0.15, z),
            r: h * 0.3,
            h: h * 0.55,
        },
        c.needles,
    );
    b.add(
        Shape::Cone {
            base: Vec3::new(x, h * 0.45, z),
            r: h * 0.22,
            h: h * 0.55,
        },
        c.needles,
    );
    b.class_from(start, ObjectClass::Tree);
}

/// A rounded bush of radius about `r`.
pub fn bush(b: &mut SceneBuilder, m: u16, rng: &mut Rng, x: f32, z: f32, r: f32) {
    let start = b.mark();
    let ry = r * rng.range(0.6, 0.85);
    b.add(
        Shape::ellipsoid(
            Vec3::new(x, ry * 0.7, z),
            Vec3::new(r, ry, r * rng.range(0.8, 1.1)),
            Yaw::new(rng.range(0.0, std::f32::consts::PI)),
        ),
        m,
    );
    b.class_from(start, ObjectClass::Bush);
}

/// A half-buried rock of size about `r`.
pub fn rock(b: &mut SceneBuilder, m: u16, rng: &mut Rng, x: f32, z: f32, r: f32) {
    let start = b.mark();
    let ry = r * rng.range(0.5, 0.8);
    b.add(
        Shape::ellipsoid(
            Vec3::new(x, ry * 0.35, z),
            Vec3::new(r * rng.range(0.8, 1.2), ry, r * rng.range(0.7, 1.1)),
            Yaw::new(rng.range(0.0, std::f32::consts::PI)),
        ),
        m,
    );
    b.class_from(start, ObjectClass::Rock);
}

/// A post-and-rail fence from `a` to `b` with posts about every 2 m.
pub fn fence(bld: &mut SceneBuilder, m: u16, a: (f32, f32), b: (f32, f32), height: f32) {
    let (dx, dz) = (b.0 - a.0, b.1 - a.1);
    let len = (dx * dx + dz * dz).sqrt();
    if len < 0.1 {
        return;
    }
    let start = bld.mark();
    let yaw = dx.atan2(dz);
    let posts = (len / 2.0).ceil() as usize;
    for i in 0..=posts {
        let t = i as f32 / posts as f32;
        block(
            bld,
            a.0 + dx * t,
            a.1 + dz * t,
            0.0,
            yaw,
            Vec3::new(0.05, height * 0.5, 0.05),
            m,
        );
    }
    for &y in &[height * 0.45, height * 0.85] {
        bld.add(
            Shape::Box {
                c: Vec3::new(a.0 + dx * 0.5, y, a.1 + dz * 0.5),
                h: Vec3::new(0.025, 0.04, len * 0.5),
                yaw: Yaw::new(yaw),
            },
            m,
        );
    }
    bld.class_from(start, ObjectClass::Fence);
}

/// Materials of a house.
#[derive(Debug, Clone, Copy)]
pub(crate) struct HouseMats {
    pub wall: u16,
    pub(crate) roof: u16,
    pub door: u16,
    pub window: u16,
}

/// A house with a gable roof. Its front (door side) faces local −x, i.e. to the left of
/// `yaw`; the ridge runs along `yaw`. `w` across, `d` along, `h` to the eaves.
#[allow(clippy::too_many_arguments)]
pub fn house(b: &mut SceneBuilder, m: HouseMats, x: f32, z: f32, yaw: f32, w: f32, d: f32, h: f32) {
    let start = b.mark();
    let y = Yaw::new(yaw);
    b.add(
        Shape::Box {
            c: Vec3::new(x, h * 0.5, z),
            h: Vec3::new(w * 0.5, h * 0.5, d * 0.5),
            yaw: y,
        },
        m.wall,
    );
    let over = 0.3;
    let ww = w * 0.5 + over;
    let rise = w * 0.35;
    b.add(
        gable(Vec3::new(x, h - 0.1, z), y, ww, rise, d * 0.5 + over),
        m.roof,
    );
    let at = |u: f32, v: f32| {
        let o = y.to_world(Vec3::new(u, 0.0, v));
        (x + o.x, z + o.z)
    };
    let (dx, dz) = at(-w * 0.5 - 0.03, 0.0);
    block(b, dx, dz, 0.0, yaw, Vec3::new(0.06, 1.0, 0.45), m.door);
    for &v in &[-d * 0.3, d * 0.3] {
        let (wx, wz) = at(-w * 0.5 - 0.02, v);
        block(b, wx, wz, 1.0, yaw, Vec3::new(0.04, 0.45, 0.4), m.window);
    }
    b.class_from(start, ObjectClass::Building);
}

/// A gable-roof prism: base at `c` (height `c.y`), `half_w` to the eaves either side of the
/// ridge (local x), `rise` high, `half_d` long either way (local z).
pub(crate) fn gable(c: Vec3, yaw: Yaw, half_w: f32, rise: f32, half_d: f32) -> Shape {
    let planes = [
        Plane::through(Vec3::new(0.0, -1.0, 0.0), Vec3::splat(0.0)),
        Plane::through(Vec3::new(0.0, 0.0, 1.0), Vec3::new(0.0, 0.0, half_d)),
        Plane::through(Vec3::new(0.0, 0.0, -1.0), Vec3::new(0.0, 0.0, -half_d)),
        Plane::through(Vec3::new(-rise, half_w, 0.0), Vec3::new(-half_w, 0.0, 0.0)),
        Plane::through(Vec3::new(rise, half_w, 0.0), Vec3::new(half_w, 0.0, 0.0)),
    ];
    Shape::hull(
        c,
        yaw,
        &planes,
        Vec3::new(-half_w, 0.0, -half_d),
        Vec3::new(half_w, rise, half_d),
    )
}

/// A standing person about 1.7 m tall facing `yaw`.
pub fn person(b: &mut SceneBuilder, c: &Common, shirt: u16, x: f32, z: f32, yaw: f32) {
    let start = b.mark();
    let y = Yaw::new(yaw);
    let at = |u: f32| {
        let o = y.to_world(Vec3::new(u, 0.0, 0.0));
        (x + o.x, z + o.z)
    };
    for &u in &[-0.11, 0.11] {
        let (lx, lz) = at(u);
        b.add(
            Shape::Cylinder {
                base: Vec3::new(lx, 0.0, lz),
                r: 0.075,
                h: 0.85,
            },
            c.trousers,
        );
    }
    block(b, x, z, 0.8, yaw, Vec3::new(0.21, 0.31, 0.12), shirt);
    for &u in &[-0.28, 0.28] {
        let (ax, az) = at(u);
        block(b, ax, az, 0.78, yaw, Vec3::new(0.055, 0.31, 0.06), shirt);
    }
    b.add(
        Shape::ellipsoid(Vec3::new(x, 1.57, z), Vec3::new(0.1, 0.125, 0.11), y),
        c.skin,
    );
    b.class_from(start, ObjectClass::Person);
}

/// The greenhouse's blue plastic box, with soil and optionally plants on it.
#[allow(clippy::too_many_arguments)]
pub(crate) fn blue_box(
    b: &mut SceneBuilder,
    c: &Common,
    blue: u16,
    rng: &mut Rng,
    x: f32,
    z: f32,
    yaw: f32,
    y0: f32,
    plants: usize,
) {
    let half = Vec3::new(0.32, 0.16, 0.22);
    let start = b.mark();
    block(b, x, z, y0, yaw, half, blue);
    block(b, x, z, y0 + 0.3, yaw, Vec3::new(0.29, 0.025, 0.19), c.soil);
    b.class_from(start, ObjectClass::Box);
    let plants_start = b.mark();
    let yw = Yaw::new(yaw);
    for k in 0..plants {
        let u = -0.18 + 0.36 * (k as f32 + 0.5) / plants as f32;
        let o = yw.to_world(Vec3::new(u, 0.0, rng.range(-0.06, 0.06)));
        let r = rng.range(0.1, 0.15);
        b.add(
            Shape::ellipsoid(
                Vec3::new(x + o.x, y0 + 0.33 + r * 0.8, z + o.z),
                Vec3::new(r, r * 1.2, r),
                Yaw::ZERO,
            ),
            *rng.pick(&c.leaves),
        );
    }
    b.class_from(plants_start, ObjectClass::Plant);
}

/// A raised wooden planter with flowers of the given material.
#[allow(clippy::too_many_arguments)]
pub fn planter(
    b: &mut SceneBuilder,
    c: &Common,
    rng: &mut Rng,
    x: f32,
    z: f32,
    yaw: f32,
    len: f32,
    flowers: u16,
) {
    let start = b.mark();
    let h = 0.4;
    block(
        b,
        x,
        z,
        0.0,
        yaw,
        Vec3::new(0.5, h * 0.5, len * 0.5),
        c.wood,
    );
    block(
        b,
        x,
        z,
        h - 0.01,
        yaw,
        Vec3::new(0.46, 0.02, len * 0.5 - 0.04),
        c.soil,
    );
    let yw = Yaw::new(yaw);
    let n = (len / 0.3) as usize;
    for i in 0..n {
        for &u in &[-0.22, 0.22] {
            let v = -len * 0.5 + 0.15 + i as f32 * 0.3 + rng.range(-0.05, 0.05);
            let o = yw.to_world(Vec3::new(u, 0.0, v));
            let r = rng.range(0.1, 0.15);
            let m = if rng.chance(0.55) {
                flowers
            } else {
                c.leaves[0]
            };
            b.add(
                Shape::ellipsoid(
                    Vec3::new(x + o.x, h + r * 0.7, z + o.z),
                    Vec3::splat(r),
                    Yaw::ZERO,
                ),
                m,
            );
        }
    }
    b.class_from(start, ObjectClass::Planter);
}
