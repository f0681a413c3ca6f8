//! Swing-foot trajectory (docs/draco3.md "Swing"): the height through two quintic Hermite halves
//! with the apex `swing_height` above the mid-foot at mid-swing, rising there at the mean rate
//! of the swing, with zero velocity and acceleration at both ends (PnC
//! `FootSE3TrajectoryManager`'s vertical curve); the horizontal position and the orientation on
//! one minimum-jerk profile over the whole swing (the orientation about the fixed axis of
//! `q_start⁻¹ q_land`: the quaternion Hermite curve with zero end angular velocities). PnC's
//! horizontal curve, the same two Hermite halves through the mid-foot at the mean velocity,
//! accelerates and brakes the foot in each half, its peak acceleration 3.94 d/T² against
//! min-jerk's 5.77 (2d)/(2T)² = 2.89 d/T² (d, T: half the travel and half the swing time).
//!
//! A swing between levels more than [`LEVEL_CHANGE`] apart (a stair, docs/draco3.md
//! "Terrain") stops at its apex and moves horizontally only in part of its time: up a stair
//! late ([`WINDOW_UP`]), so the sole rises clear of the riser before it travels; down one
//! early ([`WINDOW_DOWN`]), so it travels clear of the edge before it descends.

use crate::curves::min_jerk;
use crate::footstep::SolePose;
use crate::hermite::{QuinticHermite, Sample3};
use nalgebra::{UnitQuaternion, Vector3};

/// Height difference between lift-off and landing above which a swing changes level (m).
pub const LEVEL_CHANGE: f64 = 0.02;
/// Fractions of a swing's time between which the sole moves horizontally, up to a higher
/// level: late, once it has risen.
pub const WINDOW_UP: [f64; 2] = [0.2, 0.8];
/// The same, down to a lower level: early, before it descends.
pub const WINDOW_DOWN: [f64; 2] = [0.1, 0.6];

/// A swing from lift-off to touchdown.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwingTrajectory {
    first: QuinticHermite,
    second: QuinticHermite,
    start: SolePose,
    land: Vector3<f64>,
    axis_angle: Vector3<f64>,
    duration: f64,
    /// Fractions of the duration between which the horizontal move and the turn happen.
    window: [f64; 2],
}

/// Pose, twist and acceleration of the swing sole at one time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwingSample {
    /// Position, linear velocity, linear acceleration (world).
    pub linear: Sample3,
    /// Orientation.
    pub orientation: UnitQuaternion<f64>,
    /// Angular velocity (world).
    pub angular_vel: Vector3<f64>,
    /// Angular acceleration (world).
    pub angular_acc: Vector3<f64>,
}

impl SwingTrajectory {
    /// From `start` to `land` over `duration`, with the apex `height` above the mid-foot.
    pub fn new(start: &SolePose, land: &SolePose, height: f64, duration: f64) -> Self {
        let (p0, p1) = (start.position, land.position);
        let changes_level = (p1.z - p0.z).abs() > LEVEL_CHANGE;
        // only the vertical entries of the halves are used; the apex rises at the mean rate,
        // or, between levels, is a true apex (at rest: each half then moves one way only)
        let mid = (p0 + p1) / 2.0 + Vector3::new(0.0, 0.0, height);
        let rate = if changes_level {
            0.0
        } else {
            (p1.z - p0.z) / duration.max(1e-9)
        };
        let v_mid = Vector3::new(0.0, 0.0, rate);
        let z = Vector3::zeros();
        let half = duration / 2.0;
        SwingTrajectory {
            first: QuinticHermite::new((p0, z, z), (mid, v_mid, z), half),
            second: QuinticHermite::new((mid, v_mid, z), (p1, z, z), half),
            start: *start,
            land: p1,
            axis_angle: (start.orientation.inverse() * land.orientation).scaled_axis(),
            duration,
            window: match (changes_level, p1.z > p0.z) {
                (false, _) => [0.0, 1.0],
                (true, true) => WINDOW_UP,
                (true, false) => WINDOW_DOWN,
            },
        }
    }

    /// Duration (s).
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// The sole's reference `t` seconds after lift-off (clamped to the swing).
    pub fn sample(&self, t: f64) -> SwingSample {
        let t = t.clamp(0.0, self.duration);
        let half = self.duration / 2.0;
        let vertical = if t < half {
            self.first.sample(t)
        } else {
            self.second.sample(t - half)
        };
        let [a, b] = self.window.map(|w| w * self.duration);
        let s = min_jerk(0.0, 1.0, b - a, t - a);
        let travel = self.land - self.start.position;
        let mut linear = Sample3 {
            pos: self.start.position + travel * s.pos,
            vel: travel * s.vel,
            acc: travel * s.acc,
        };
        linear.pos.z = vertical.pos.z;
        linear.vel.z = vertical.vel.z;
        linear.acc.z = vertical.acc.z;
        let r0 = self.start.orientation;
        let orientation = r0 * UnitQuaternion::from_scaled_axis(self.axis_angle * s.pos);
        SwingSample {
            linear,
            orientation,
            angular_vel: r0 * (self.axis_angle * s.vel),
            angular_acc: r0 * (self.axis_angle * s.acc),
        }
    }
}
