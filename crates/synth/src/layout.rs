//! The route as scene generators see it: legs on the ground, the target ahead of the stop,
//! and a corridor that must stay free so the robot never walks through anything.

use super::trajectory::Trajectory;

/// One straight stretch of the route.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leg {
    /// Start (x, z).
    pub start: (f32, f32),
    /// Unit direction (x, z).
    pub dir: (f32, f32),
    /// Length in metres.
    pub len: f32,
}

impl Leg {
    /// The point `s` metres along the leg and `lateral` metres to its right.
    pub fn at(&self, s: f32, lateral: f32) -> (f32, f32) {
        let (dx, dz) = self.dir;
        // Right of heading (dx, dz) is (dz, −dx).
        (
            self.start.0 + dx * s + dz * lateral,
            self.start.1 + dz * s - dx * lateral,
        )
    }

    /// Heading angle (radians, 0 along +z, positive towards +x).
    pub(crate) fn yaw(&self) -> f32 {
        self.dir.0.atan2(self.dir.1)
    }
}

/// The route, the target and the free corridor.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// The walked legs, in order (zero-length legs dropped).
    pub(crate) legs: Vec<Leg>,
    /// Centre line of the free corridor: the route, extended to just before the target.
    pub(crate) corridor_line: Vec<(f32, f32)>,
    /// Half width of the free corridor.
    pub(crate) corridor: f32,
    /// Where the target stands.
    pub target: (f32, f32),
    /// Heading at the stop.
    pub(crate) end_yaw: f32,
}

impl Layout {
    /// The layout of `traj` with the target `target_ahead` metres in front of the stop.
    pub fn new(traj: &Trajectory, target_ahead: f32, corridor: f32) -> Layout {
        let route: Vec<(f32, f32)> = traj
            .route()
            .iter()
            .map(|&(x, z)| (x as f32, z as f32))
            .collect();
        let end = traj.end_pose();
        let (hx, hz) = (end.yaw.sin() as f32, end.yaw.cos() as f32);
        let last = *route.last().expect("a route has a start");
        let target = (last.0 + hx * target_ahead, last.1 + hz * target_ahead);
        let mut legs = Vec::new();
        for w in route.windows(2) {
            let (dx, dz) = (w[1].0 - w[0].0, w[1].1 - w[0].1);
            let len = (dx * dx + dz * dz).sqrt();
            if len > 1e-3 {
                legs.push(Leg {
                    start: w[0],
                    dir: (dx / len, dz / len),
                    len,
                });
            }
        }
        let mut corridor_line = route.clone();
        let stop_gap = (target_ahead - 0.6).max(0.0);
        corridor_line.push((last.0 + hx * stop_gap, last.1 + hz * stop_gap));
        Layout {
            legs,
            corridor_line,
            corridor,
            target,
            end_yaw: end.yaw as f32,
        }
    }

    /// Distance from (x, z) to the corridor's centre line.
    pub fn distance(&self, x: f32, z: f32) -> f32 {
        let mut best = f32::INFINITY;
        for w in self.corridor_line.windows(2) {
            let (ax, az) = w[0];
            let (dx, dz) = (w[1].0 - ax, w[1].1 - az);
            let l2 = dx * dx + dz * dz;
            let t = if l2 > 0.0 {
                (((x - ax) * dx + (z - az) * dz) / l2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let (px, pz) = (ax + dx * t - x, az + dz * t - z);
            best = best.min((px * px + pz * pz).sqrt());
        }
        best
    }

    /// True when a round footprint of radius `r` at (x, z) stays out of the corridor and
    /// clear of the target.
    pub fn clear(&self, x: f32, z: f32, r: f32) -> bool {
        let (tx, tz) = self.target;
        let dt = ((x - tx).powi(2) + (z - tz).powi(2)).sqrt();
        self.distance(x, z) > r + self.corridor && dt > r + 0.8
    }

    /// True when a turned rectangle (half sizes `hx` across, `hz` along its yaw) stays
    /// clear; sampled on a grid at most 0.5 m apart, finer than the corridor's width.
    pub(crate) fn clear_rect(&self, x: f32, z: f32, yaw: f32, hx: f32, hz: f32) -> bool {
        let (s, c) = yaw.sin_cos();
        let nx = ((2.0 * hx / 0.5).ceil() as usize).max(2);
        let nz = ((2.0 * hz / 0.5).ceil() as usize).max(2);
        let r = (hx.min(hz) * 0.5).min(0.3);
        (0..=nx).all(|i| {
            (0..=nz).all(|j| {
                let u = hx * (2.0 * i as f32 / nx as f32 - 1.0);
                let v = hz * (2.0 * j as f32 / nz as f32 - 1.0);
                self.clear(x + c * u + s * v, z - s * u + c * v, r)
            })
        })
    }

    /// The first leg (every route has one; a zero-length route gets a nominal +z leg).
    pub(crate) fn first_leg(&self) -> Leg {
        self.legs.first().copied().unwrap_or(Leg {
            start: (0.0, 0.0),
            dir: (0.0, 1.0),
            len: 0.0,
        })
    }

    /// A leg from the stop position on to the target and `beyond` metres past it.
    pub(crate) fn final_leg(&self, beyond: f32) -> Leg {
        let start = *self.corridor_line.last().expect("corridor has points");
        let dir = (self.end_yaw.sin(), self.end_yaw.cos());
        let (tx, tz) = self.target;
        let len = ((tx - start.0).powi(2) + (tz - start.1).powi(2)).sqrt() + beyond;
        Leg { start, dir, len }
    }
}
