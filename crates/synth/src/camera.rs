//! The robot's front camera: a pinhole with A2A's super-wide view, mounted low on a
//! quadruped.

use super::geometry::Ray;
use super::math::Vec3;

/// Height of the camera above the ground, metres (the quadruped's front camera).
pub const CAMERA_HEIGHT: f32 = 0.38;

/// Horizontal field of view in degrees. A 13 mm lens on a full-frame sensor gives ≈108°;
/// the A2A frames look a little narrower, and 100° keeps the edges of a pinhole projection
/// from stretching too much. The vertical field of view follows from the 16:9 aspect
/// (≈67.4°).
pub const HFOV_DEGREES: f32 = 100.0;

/// Downward tilt of the camera in degrees: the A2A camera looks slightly at the ground.
pub(crate) const PITCH_DEGREES: f32 = -6.0;

/// A pinhole camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Optical centre.
    pub pos: Vec3,
    /// Heading in radians: 0 looks along +z, positive turns towards +x (right).
    pub(crate) yaw: f32,
    /// Tilt in radians, positive up.
    pub(crate) pitch: f32,
    /// Horizontal field of view in radians.
    pub(crate) hfov: f32,
}

/// The camera's unit basis vectors.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Basis {
    /// Optical axis.
    pub forward: Vec3,
    /// Image right.
    pub right: Vec3,
    /// Image up.
    pub up: Vec3,
}

impl Camera {
    /// The A2A camera on a robot standing at (x, z) with heading `yaw`.
    pub fn robot(x: f32, z: f32, yaw: f32) -> Camera {
        Camera {
            pos: Vec3::new(x, CAMERA_HEIGHT, z),
            yaw,
            pitch: PITCH_DEGREES.to_radians(),
            hfov: HFOV_DEGREES.to_radians(),
        }
    }

    /// Optical axis, right and up.
    pub(crate) fn basis(&self) -> Basis {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        let forward = Vec3::new(sy * cp, sp, cy * cp);
        let right = Vec3::new(cy, 0.0, -sy);
        let up = forward.cross(right);
        Basis { forward, right, up }
    }

    /// Focal length in pixels for an image `width` pixels wide.
    pub(crate) fn focal_px(&self, width: usize) -> f32 {
        width as f32 * 0.5 / (self.hfov * 0.5).tan()
    }

    /// A generator of the rays through pixel centres of a `width`×`height` image.
    pub fn rays(&self, width: usize, height: usize) -> PixelRays {
        PixelRays {
            basis: self.basis(),
            origin: self.pos,
            f_inv: 1.0 / self.focal_px(width),
            cx: width as f32 * 0.5,
            cy: height as f32 * 0.5,
        }
    }
}

/// Turns pixel coordinates into rays.
#[derive(Debug, Clone, Copy)]
pub struct PixelRays {
    basis: Basis,
    origin: Vec3,
    f_inv: f32,
    cx: f32,
    cy: f32,
}

impl PixelRays {
    /// The ray through the centre of pixel (x, y) (y grows downwards) and the factor that
    /// turns distance along it into depth along the optical axis.
    #[inline]
    pub fn ray(&self, x: usize, y: usize) -> (Ray, f32) {
        let a = (x as f32 + 0.5 - self.cx) * self.f_inv;
        let b = (self.cy - (y as f32 + 0.5)) * self.f_inv;
        let d = self.basis.forward + self.basis.right * a + self.basis.up * b;
        let len = d.length();
        // d·forward = 1, so z-depth = t · (d̂·forward) = t / |d|.
        (Ray::new(self.origin, d), 1.0 / len)
    }

    /// The optical axis.
    pub fn forward(&self) -> Vec3 {
        self.basis.forward
    }
}
