//! Surface materials and procedural textures: value noise evaluated at the hit point, so
//! every texture is continuous in world space and identical from frame to frame.

use super::math::{Vec3, smoothstep};
use super::rng::hash3_unit;

/// A colour given in display (sRGB-like) terms, converted to the linear light the shader
/// works in. Gamma 2 (square here, square root on output) is close to sRGB and cheap.
pub(crate) fn srgb(r: f32, g: f32, b: f32) -> Vec3 {
    Vec3::new(r * r, g * g, b * b)
}

/// The procedural pattern on a surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Tex {
    /// Flat colour with a faint blotchy variation.
    Plain,
    /// Foliage: strong dark/light clumps.
    Leaves,
    /// Tree bark: vertical streaks.
    Bark,
    /// Stone: multi-scale grey mottling.
    Rock,
    /// Wooden planks: dark seams every 0.15 m of height.
    Planks,
    /// Brick courses with mortar lines.
    Brick,
    /// Greenhouse film or metal cladding: vertical panel seams every 1 m.
    Panels,
    /// Roof tiles: horizontal courses.
    Tiles,
    /// Rock that turns to snow above the given height (distant mountains).
    Snow(f32),
}

/// A surface: base colour (linear), pattern, and whether it blocks sunlight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    /// Linear base colour.
    pub color: Vec3,
    /// Pattern.
    pub tex: Tex,
    /// False for the greenhouse film: it diffuses light rather than casting a shadow.
    pub(crate) casts_shadow: bool,
}

impl Material {
    /// An opaque, shadow-casting material.
    pub fn new(color: Vec3, tex: Tex) -> Self {
        Material {
            color,
            tex,
            casts_shadow: true,
        }
    }

    /// The colour at world point `p` with normal `n`, seen from `dist` metres away.
    pub(crate) fn albedo(&self, p: Vec3, n: Vec3, dist: f32) -> Vec3 {
        // Fine detail fades with distance: it would only alias into grain there.
        let fine = 1.0 - smoothstep(4.0, 14.0, dist);
        let c = self.color;
        match self.tex {
            Tex::Plain => c * (0.92 + 0.16 * vnoise(p * 1.7)),
            Tex::Leaves => {
                let big = vnoise(p * 2.3);
                // Far away `fine` is 0 and the fine term exactly 0: skip its noise there.
                let detail = if fine > 0.0 {
                    fine * 0.35 * (vnoise(p * 9.0) - 0.5)
                } else {
                    0.0
                };
                let v = 0.55 + 0.6 * big + detail;
                (c * v).mul_elem(Vec3::new(1.0 + 0.25 * (big - 0.5), 1.0, 1.0))
            }
            Tex::Bark => {
                let v = vnoise(Vec3::new(p.x * 14.0, p.y * 1.5, p.z * 14.0));
                c * (0.7 + 0.5 * v)
            }
            Tex::Rock => {
                let detail = if fine > 0.0 {
                    fine * 0.2 * vnoise(p * 13.0)
                } else {
                    0.0
                };
                let v = 0.6 * vnoise(p * 1.3) + 0.3 * vnoise(p * 4.1) + detail;
                c * (0.55 + 0.7 * v)
            }
            Tex::Planks => {
                let f = (p.y / 0.15).fract();
                let seam = if f < 0.08 { 0.55 } else { 1.0 };
                c * (seam
                    * (0.85 + 0.3 * vnoise(Vec3::new(p.x * 3.0 + p.z * 3.0, p.y * 20.0, 0.0))))
            }
            Tex::Brick => {
                let row = (p.y / 0.2).floor();
                let along = p.x + p.z + if row as i32 % 2 == 0 { 0.0 } else { 0.2 };
                let fy = (p.y / 0.2).fract();
                let fx = (along / 0.4).fract();
                let mortar = (fy < 0.1 || fx < 0.05) && fine > 0.05;
                if mortar {
                    Vec3::splat(0.35)
                } else {
                    let h = hash3_unit(row as i32 as u32, (along / 0.4).floor() as i32 as u32, 7);
                    c * (0.8 + 0.35 * h)
                }
            }
            Tex::Panels => {
                let along = (p.x + p.z).rem_euclid(1.0);
                let seam = if along < 0.03 { 0.8 } else { 1.0 };
                c * (seam * (0.94 + 0.1 * vnoise(p * 0.8)))
            }
            Tex::Tiles => {
                let f = (p.y / 0.12).fract();
                let edge = if f < 0.2 { 0.7 } else { 1.0 };
                c * (edge * (0.85 + 0.3 * vnoise(p * 2.0)))
            }
            Tex::Snow(line) => {
                let rock = c * (0.6 + 0.5 * vnoise(p * 0.08));
                let wobble = 6.0 * (vnoise(p * 0.05) - 0.5);
                let snow = smoothstep(line - 2.0, line + 2.0, p.y + wobble + 8.0 * n.y - 4.0);
                rock.lerp(srgb(0.93, 0.94, 0.97), snow)
            }
        }
    }
}

/// `f32::floor` without the library call it becomes on baseline x86_64 (no SSE4.1): the
/// same value for every input, via truncation where that is exact.
#[inline(always)]
fn floor(x: f32) -> f32 {
    if x.abs() < 8_388_608.0 {
        let t = x as i32 as f32;
        if t > x { t - 1.0 } else { t }
    } else {
        // Already an integer, or infinite or NaN.
        x.floor()
    }
}

/// Smooth value noise in `[0, 1]`: hashed lattice values, trilinear with a smoothstep fade.
#[inline]
pub(crate) fn vnoise(p: Vec3) -> f32 {
    let (fx, fy, fz) = (floor(p.x), floor(p.y), floor(p.z));
    let (ix, iy, iz) = (fx as i32 as u32, fy as i32 as u32, fz as i32 as u32);
    let (tx, ty, tz) = (p.x - fx, p.y - fy, p.z - fz);
    let (sx, sy, sz) = (
        tx * tx * (3.0 - 2.0 * tx),
        ty * ty * (3.0 - 2.0 * ty),
        tz * tz * (3.0 - 2.0 * tz),
    );
    let v = |dx: u32, dy: u32, dz: u32| {
        hash3_unit(
            ix.wrapping_add(dx),
            iy.wrapping_add(dy),
            iz.wrapping_add(dz),
        )
    };
    let x00 = v(0, 0, 0) + (v(1, 0, 0) - v(0, 0, 0)) * sx;
    let x10 = v(0, 1, 0) + (v(1, 1, 0) - v(0, 1, 0)) * sx;
    let x01 = v(0, 0, 1) + (v(1, 0, 1) - v(0, 0, 1)) * sx;
    let x11 = v(0, 1, 1) + (v(1, 1, 1) - v(0, 1, 1)) * sx;
    let y0 = x00 + (x10 - x00) * sy;
    let y1 = x01 + (x11 - x01) * sy;
    y0 + (y1 - y0) * sz
}

/// [`vnoise`] on the plane y = 0 (the ground, the cloud layer): the same value, bit for
/// bit, from four lattice hashes instead of eight. At y = 0 the y fade weight is exactly
/// zero, so the upper lattice layer never contributes.
#[inline]
pub(crate) fn vnoise_flat(x: f32, z: f32) -> f32 {
    let (fx, fz) = (floor(x), floor(z));
    let (ix, iz) = (fx as i32 as u32, fz as i32 as u32);
    let (tx, tz) = (x - fx, z - fz);
    let (sx, sz) = (tx * tx * (3.0 - 2.0 * tx), tz * tz * (3.0 - 2.0 * tz));
    let v = |dx: u32, dz: u32| hash3_unit(ix.wrapping_add(dx), 0, iz.wrapping_add(dz));
    let x00 = v(0, 0) + (v(1, 0) - v(0, 0)) * sx;
    let x01 = v(0, 1) + (v(1, 1) - v(0, 1)) * sx;
    x00 + (x01 - x00) * sz
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_noise_is_the_noise_at_height_zero() {
        let mut rng = super::super::rng::Rng::new(4);
        for _ in 0..20_000 {
            let (x, z) = (rng.range(-500.0, 500.0), rng.range(-500.0, 500.0));
            let s = [1.0, 0.05, 14.0][rng.int(0, 2) as usize];
            let want = vnoise(Vec3::new(x, 0.0, z) * s);
            assert_eq!(
                vnoise_flat(x * s, z * s).to_bits(),
                want.to_bits(),
                "{x} {z} {s}"
            );
        }
        assert_eq!(
            vnoise_flat(-0.0, 3.0).to_bits(),
            vnoise(Vec3::new(-0.0, 0.0, 3.0)).to_bits()
        );
    }

    #[test]
    fn fast_floor_matches_the_library() {
        for &x in &[
            0.0f32, -0.0, 0.5, -0.5, 1.0, -1.0, 2.999, -2.999, 1e7, -1e7, 8388607.5,
        ] {
            assert_eq!(floor(x), x.floor(), "{x}");
        }
        let mut x = -1000.0f32;
        while x < 1000.0 {
            assert_eq!(floor(x), x.floor(), "{x}");
            x += 0.0137;
        }
    }

    #[test]
    fn noise_is_bounded_and_continuous() {
        let mut prev = vnoise(Vec3::new(-3.0, 0.5, 0.25));
        for i in 1..2000 {
            let p = Vec3::new(-3.0 + i as f32 * 0.003, 0.5, 0.25);
            let v = vnoise(p);
            assert!((0.0..=1.0).contains(&v));
            assert!((v - prev).abs() < 0.02, "jump at {p:?}");
            prev = v;
        }
    }
}
