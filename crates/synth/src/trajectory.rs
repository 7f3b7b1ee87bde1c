//! Robot trajectories: a list of timed moves, the pose at any time, and the A2A labels.
//!
//! Durations are whole milliseconds so label boundaries are exact 3-decimal numbers and
//! consecutive segments meet exactly.

use agrivln_core::episode::{Action, Labels, Segment};

/// Walking speed, metres per second (A2A's constant).
pub const SPEED: f64 = 1.3;

/// In-place rotation rate, degrees per second. A2A's turns are short; at 45°/s a right
/// angle takes 2 s.
pub const ROTATION_DEGREES_PER_SECOND: f64 = 45.0;

/// One move and how long it lasts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Move {
    /// What the robot does.
    pub action: Action,
    /// Duration in milliseconds.
    pub ms: u32,
}

/// The robot's position on the ground and heading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Pose {
    /// Metres, right.
    pub x: f64,
    /// Metres, forward at yaw 0.
    pub z: f64,
    /// Radians; positive turns right.
    pub(crate) yaw: f64,
}

impl Pose {
    /// Unit heading (x, z).
    pub fn heading(&self) -> (f64, f64) {
        (self.yaw.sin(), self.yaw.cos())
    }
}

/// A whole trajectory starting at the origin facing +z.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Trajectory {
    /// Moves in order; the last is `[STOP]`.
    pub moves: Vec<Move>,
}

impl Trajectory {
    /// The label segments: one per move, contiguous, in seconds.
    pub fn labels(&self) -> Labels {
        let mut t = 0u32;
        let segments = self
            .moves
            .iter()
            .map(|m| {
                let s = Segment {
                    action: m.action,
                    start: f64::from(t) / 1000.0,
                    end: f64::from(t + m.ms) / 1000.0,
                };
                t += m.ms;
                s
            })
            .collect();
        Labels::new(segments)
    }

    /// Seconds spent moving forward.
    pub fn forward_seconds(&self) -> f64 {
        let ms: u32 = self
            .moves
            .iter()
            .filter(|m| m.action == Action::Forward)
            .map(|m| m.ms)
            .sum();
        f64::from(ms) / 1000.0
    }

    /// Path length in metres (forward time × speed), rounded to 3 decimals for info.json.
    pub fn length(&self) -> f64 {
        (self.forward_seconds() * SPEED * 1000.0).round() / 1000.0
    }

    /// The label stop time: the start of the `[STOP]` move.
    pub fn stop_time(&self) -> f64 {
        let ms: u32 = self
            .moves
            .iter()
            .take_while(|m| m.action != Action::Stop)
            .map(|m| m.ms)
            .sum();
        f64::from(ms) / 1000.0
    }

    /// The pose at `t` seconds (held after the last move).
    pub(crate) fn pose_at(&self, t: f64) -> Pose {
        let mut pose = Pose {
            x: 0.0,
            z: 0.0,
            yaw: 0.0,
        };
        let mut start = 0.0;
        for m in &self.moves {
            let dur = f64::from(m.ms) / 1000.0;
            let dt = (t - start).clamp(0.0, dur);
            advance(&mut pose, m.action, dt);
            if t <= start + dur {
                break;
            }
            start += dur;
        }
        pose
    }

    /// Corners of the route on the ground: the start, every point where forward motion
    /// ends, in order (the last is the stop position).
    pub fn route(&self) -> Vec<(f64, f64)> {
        let mut pose = Pose {
            x: 0.0,
            z: 0.0,
            yaw: 0.0,
        };
        let mut pts = vec![(0.0, 0.0)];
        for m in &self.moves {
            advance(&mut pose, m.action, f64::from(m.ms) / 1000.0);
            if m.action == Action::Forward {
                pts.push((pose.x, pose.z));
            }
        }
        pts
    }

    /// The turns in order: true for left.
    pub fn turns(&self) -> Vec<bool> {
        self.moves
            .iter()
            .filter_map(|m| match m.action {
                Action::LeftRotate => Some(true),
                Action::RightRotate => Some(false),
                _ => None,
            })
            .collect()
    }

    /// The final pose (at the stop).
    pub(crate) fn end_pose(&self) -> Pose {
        self.pose_at(self.stop_time())
    }
}

fn advance(pose: &mut Pose, action: Action, dt: f64) {
    let rate = ROTATION_DEGREES_PER_SECOND.to_radians();
    match action {
        Action::Forward => {
            let (hx, hz) = pose.heading();
            pose.x += hx * SPEED * dt;
            pose.z += hz * SPEED * dt;
        }
        Action::LeftRotate => pose.yaw -= rate * dt,
        Action::RightRotate => pose.yaw += rate * dt,
        Action::Stop | Action::Wait => {}
    }
}

/// Milliseconds to walk `metres`.
pub(crate) fn walk_ms(metres: f64) -> u32 {
    (metres / SPEED * 1000.0).round() as u32
}

/// Milliseconds to turn `degrees`.
pub(crate) fn turn_ms(degrees: f64) -> u32 {
    (degrees / ROTATION_DEGREES_PER_SECOND * 1000.0).round() as u32
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Trajectory {
        Trajectory {
            moves: vec![
                Move {
                    action: Action::Forward,
                    ms: walk_ms(3.0),
                },
                Move {
                    action: Action::Wait,
                    ms: 600,
                },
                Move {
                    action: Action::LeftRotate,
                    ms: turn_ms(90.0),
                },
                Move {
                    action: Action::Forward,
                    ms: 1500,
                },
                Move {
                    action: Action::Stop,
                    ms: 800,
                },
            ],
        }
    }

    #[test]
    fn poses_follow_the_moves() {
        let tr = sample();
        let p = tr.pose_at(tr.stop_time() + 5.0);
        // 3 m forward, turn left 90° (towards −x), then 1.5 s × 1.3 m/s.
        assert!(
            (p.z - 3.0).abs() < 1e-3 && (p.x + 1.95).abs() < 1e-3,
            "{p:?}"
        );
        assert!((p.yaw + std::f64::consts::FRAC_PI_2).abs() < 1e-9);
        let mid = tr.pose_at(1.0);
        assert!((mid.z - 1.3).abs() < 1e-9);
        assert_eq!(tr.route().len(), 3);
        assert_eq!(tr.turns(), vec![true]);
    }

    #[test]
    fn labels_are_contiguous_and_match_the_length() {
        let tr = sample();
        let l = tr.labels();
        for w in l.segments.windows(2) {
            assert_eq!(w[0].end, w[1].start);
        }
        assert_eq!(l.segments[0].start, 0.0);
        assert_eq!(l.stop_time(), Some(tr.stop_time()));
        assert_eq!(l.movement_count(), 4);
        assert!((tr.forward_seconds() * SPEED - tr.length()).abs() < 5e-4);
    }
}
