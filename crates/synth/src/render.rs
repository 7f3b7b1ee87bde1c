//! The ray caster: colour frames and exact depth maps, one rayon task per image row.
//!
//! Each pixel is a pure function of the scene, the camera, its coordinates and a seed, and
//! rows are written into fixed slots, so the output is identical for any thread count.

use image::RgbImage;
use ndarray::Array2;
use rayon::prelude::*;

use super::camera::Camera;
use super::geometry::Ray;
use super::math::{Vec3, smoothstep};
use super::rng::{hash3, hash3_unit};
use super::scene::{Hit, Scene, Surface};

/// Depth reported for the sky and anything farther, in metres. It matches the range of
/// outdoor metric depth models (Depth Anything V2 metric outdoor: 80 m) and is never inf/NaN.
pub const SKY_DEPTH: f32 = 80.0;

/// Angular radius of the sun's disc as the shadow sampler sees it (radians). Wider than the
/// real sun (0.0047) so shadow edges soften like those under a hazy sky.
const SUN_SPREAD: f32 = 0.035;

/// Strength of the per-pixel sensor grain (in linear units).
const GRAIN: f32 = 0.012;

/// Renders a colour frame. `seed` varies the sensor grain and the soft-shadow samples.
pub fn render_rgb(scene: &Scene, cam: &Camera, width: usize, height: usize, seed: u32) -> RgbImage {
    let rays = cam.rays(width, height);
    let mut buf = vec![0u8; width * height * 3];
    buf.par_chunks_mut(width * 3)
        .enumerate()
        .for_each(|(y, row)| {
            for x in 0..width {
                let (ray, _) = rays.ray(x, y);
                let c = shade(scene, &ray, hash3(x as u32, y as u32, seed));
                let px = &mut row[x * 3..x * 3 + 3];
                px[0] = to_byte(c.x);
                px[1] = to_byte(c.y);
                px[2] = to_byte(c.z);
            }
        });
    RgbImage::from_raw(width as u32, height as u32, buf).expect("buffer matches the image size")
}

/// Renders metric depth along the optical axis (z-depth), metres, capped at [`SKY_DEPTH`].
pub fn render_depth(scene: &Scene, cam: &Camera, width: usize, height: usize) -> Array2<f32> {
    let rays = cam.rays(width, height);
    let mut buf = vec![0f32; width * height];
    buf.par_chunks_mut(width).enumerate().for_each(|(y, row)| {
        for (x, out) in row.iter_mut().enumerate() {
            let (ray, to_z) = rays.ray(x, y);
            *out = match scene.intersect(&ray) {
                Some(h) => (h.t * to_z).min(SKY_DEPTH),
                None => SKY_DEPTH,
            };
        }
    });
    Array2::from_shape_vec((height, width), buf).expect("buffer matches the array shape")
}

#[inline]
fn to_byte(v: f32) -> u8 {
    // Gamma 2 encode (the inverse of `material::srgb`).
    (v.max(0.0).sqrt() * 255.0 + 0.5).min(255.0) as u8
}

/// The colour seen along `ray` (linear light).
fn shade(scene: &Scene, ray: &Ray, h: u32) -> Vec3 {
    let sky = &scene.sky;
    let grain = (((h >> 8) & 0xFFFF) as f32 / 65535.0 - 0.5) * GRAIN;
    let Some(hit) = scene.intersect(ray) else {
        return sky.color(ray.d) + Vec3::splat(grain);
    };
    let p = ray.at(hit.t);
    let (albedo, contact) = surface(scene, &hit, p);
    let n = hit.n;
    let ndl = n.dot(sky.sun);
    let mut light = sky.ambient * ((0.6 + 0.4 * n.y) * contact);
    // Light bounced off the ground onto faces that look down or sideways.
    light += sky.ambient * (0.12 * (1.0 - n.y.max(0.0)));
    if ndl > 0.0 {
        // Past 40 m fog and size hide shadows; skipping them saves a ray per far pixel.
        let vis = if hit.t < 40.0 {
            sun_visible(scene, p, n, h)
        } else {
            1.0
        };
        light += sky.sun_color * (ndl * vis);
    }
    let c = albedo.mul_elem(light);
    let fog = 1.0 - (-sky.fog * hit.t).exp();
    c.lerp(sky.horizon, fog) + Vec3::splat(grain)
}

/// Albedo at the hit and a contact-shadow factor that darkens object bases and the ground
/// right beside them (a cheap stand-in for ambient occlusion).
fn surface(scene: &Scene, hit: &Hit, p: Vec3) -> (Vec3, f32) {
    match hit.surface {
        Surface::Ground => (scene.ground.albedo(p.x, p.z, hit.t), 1.0),
        Surface::Object(i) => {
            let m = &scene.materials[scene.objects[i as usize].material as usize];
            let contact = 0.65 + 0.35 * smoothstep(0.0, 0.35, p.y);
            (m.albedo(p, hit.n, hit.t), contact)
        }
    }
}

/// Fraction of sunlight reaching `p`: one shadow ray towards a jittered point on a widened
/// sun disc. Per-pixel jitter turns penumbrae into soft, slightly grainy edges.
fn sun_visible(scene: &Scene, p: Vec3, n: Vec3, h: u32) -> f32 {
    let sun = scene.sky.sun;
    let u = if sun.y.abs() < 0.9 {
        sun.cross(Vec3::new(0.0, 1.0, 0.0)).normalized()
    } else {
        Vec3::new(1.0, 0.0, 0.0)
    };
    let v = sun.cross(u);
    let j1 = hash3_unit(h, 1, 0) - 0.5;
    let j2 = hash3_unit(h, 2, 0) - 0.5;
    let d = sun + u * (2.0 * SUN_SPREAD * j1) + v * (2.0 * SUN_SPREAD * j2);
    let r = Ray::new(p + n * 2e-3, d);
    if scene.occluded(&r, 60.0) { 0.0 } else { 1.0 }
}

#[cfg(test)]
mod tests {
    use super::super::geometry::{Shape, Yaw};
    use super::super::material::{Material, Tex, srgb};
    use super::super::scene::{Ground, SceneBuilder, Sky};
    use super::*;

    fn flat_scene() -> Scene {
        SceneBuilder::default().finish(Ground::plain(srgb(0.4, 0.5, 0.3)), Sky::default())
    }

    /// Analytic z-depth of flat ground under a camera at height `h` and pitch `p`: the ray
    /// through a pixel centre is f + a·r + b·u with unit f·(that ray) = 1, so its z-depth is
    /// the ray parameter at y = 0: h / −(sin p + b cos p).
    #[test]
    fn flat_ground_depth_matches_the_analytic_value() {
        let scene = flat_scene();
        let cam = Camera::robot(1.0, 2.0, 0.7);
        let (w, hgt) = (640, 360);
        let depth = render_depth(&scene, &cam, w, hgt);
        let f = cam.focal_px(w);
        for &row in &[190usize, 200, 250, 300, 359] {
            let b = (hgt as f32 * 0.5 - (row as f32 + 0.5)) / f;
            let want = 0.38 / -(cam.pitch.sin() + b * cam.pitch.cos());
            for &col in &[0usize, 320, 639] {
                let got = depth[(row, col)];
                assert!(
                    (got - want.min(SKY_DEPTH)).abs() < 1e-3 * want,
                    "row {row} col {col}: {got} vs {want}"
                );
            }
        }
        // Rows above the horizon see sky: capped, finite.
        assert_eq!(depth[(0, 0)], SKY_DEPTH);
        assert!(depth.iter().all(|d| d.is_finite() && *d > 0.0));
    }

    #[test]
    fn a_box_face_has_constant_z_depth() {
        let mut b = SceneBuilder::default();
        let m = b.material(Material::new(srgb(0.2, 0.3, 0.8), Tex::Plain));
        // Near face at z = 5 m, 4 m wide and tall, in front of a level camera.
        b.add(
            Shape::Box {
                c: Vec3::new(0.0, 1.0, 6.0),
                h: Vec3::new(2.0, 2.0, 1.0),
                yaw: Yaw::ZERO,
            },
            m,
        );
        let scene = b.finish(Ground::plain(srgb(0.4, 0.4, 0.4)), Sky::default());
        let cam = Camera {
            pos: Vec3::new(0.0, 0.38, 0.0),
            yaw: 0.0,
            pitch: 0.0,
            hfov: 100f32.to_radians(),
        };
        let depth = render_depth(&scene, &cam, 640, 360);
        // The face spans ±2 m at 5 m: |x − 320| < 2/5 · f.
        let f = cam.focal_px(640);
        let reach = (0.39 * f) as usize;
        for &(r, c) in &[
            (180usize, 320usize),
            (150, 320 - reach),
            (190, 320 + reach),
            (120, 300),
        ] {
            assert!(
                (depth[(r, c)] - 5.0).abs() < 1e-4,
                "({r},{c}) = {}",
                depth[(r, c)]
            );
        }
        // Just outside the face: sky (above the horizon) at the cap.
        assert_eq!(depth[(100, 320 + (0.45 * f) as usize)], SKY_DEPTH);
    }

    #[test]
    fn colour_frames_are_repeatable_across_thread_counts() {
        let scene = flat_scene();
        let cam = Camera::robot(0.0, 0.0, 0.0);
        let a = render_rgb(&scene, &cam, 160, 90, 5);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let b = pool.install(|| render_rgb(&scene, &cam, 160, 90, 5));
        assert_eq!(a.as_raw(), b.as_raw());
        let c = render_rgb(&scene, &cam, 160, 90, 6);
        assert_ne!(a.as_raw(), c.as_raw());
    }
}
