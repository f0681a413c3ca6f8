//! Accuracy of an estimator against ground truth (issue 7, `draco est-eval`): the estimate's
//! world frame is tied to the truth's at the first evaluated sample (translation only: both
//! share gravity and the IMU's heading), then
//!
//! - `pos_drift_m`: horizontal base-position error at the last sample;
//! - `pos_err_max_m`: its largest value;
//! - `vel_rmse_mps`: RMS of the world base-velocity error;
//! - `ori_err_max_rad`: largest angle between estimated and true base orientation;
//! - contact events: every true touchdown and lift-off (the sole bearing more than
//!   `truth_force` or a corner within `ground_tol` of the ground) matched with the detector's nearest transition of the same kind within 50 ms. Both
//!   sides count a transition only when the new state lasts [`DWELL`] (Bullet's contact
//!   chatters for a few milliseconds as a sole peels off), timed at its first sample.

use crate::Estimate;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// How long a contact state must last to count as a touchdown or lift-off (s).
pub const DWELL: f64 = 0.02;

/// A contact state debounced by [`DWELL`].
#[derive(Clone, Copy, Debug, Default)]
struct Debounced {
    stable: Option<bool>,
    since: Option<f64>,
}

impl Debounced {
    /// Feeds the raw state at `t`; returns a transition (time, new state) once it has lasted.
    fn feed(&mut self, t: f64, raw: bool) -> Option<(f64, bool)> {
        let Some(s) = self.stable else {
            self.stable = Some(raw);
            return None;
        };
        if raw == s {
            self.since = None;
            return None;
        }
        let t0 = *self.since.get_or_insert(t);
        if t - t0 >= DWELL - 1e-9 {
            self.stable = Some(raw);
            self.since = None;
            return Some((t0, raw));
        }
        None
    }
}

/// One true sample.
#[derive(Clone, Copy, Debug)]
pub struct Truth {
    /// Time (s).
    pub t: f64,
    /// Base position (world).
    pub base_pos: [f64; 3],
    /// Base orientation (w, x, y, z).
    pub base_quat: [f64; 4],
    /// Base linear velocity (world).
    pub base_lin_vel: [f64; 3],
    /// True sole normal forces (N).
    pub foot_force_z: [f64; 2],
    /// Height of each sole's lowest corner above the ground (m), from the true configuration.
    pub sole_corner_z: [f64; 2],
}

/// Default height of a sole corner above the ground that still counts as touching (m).
pub const GROUND_TOL: f64 = 0.003;

/// Accumulated errors of one estimator.
#[derive(Clone, Debug, Default)]
pub struct Accuracy {
    origin: Option<Vector3<f64>>,
    /// Samples evaluated.
    pub samples: u64,
    /// Horizontal position error at the last sample (m).
    pub pos_drift_m: f64,
    /// Largest horizontal position error (m).
    pub pos_err_max_m: f64,
    vel_sq: f64,
    /// Largest orientation error (rad).
    pub ori_err_max_rad: f64,
    det_state: [Debounced; 2],
    truth_state: [Debounced; 2],
    /// Detector transitions (time, foot, into contact).
    detected: Vec<(f64, usize, bool)>,
    /// True transitions (time, foot, into contact).
    truth: Vec<(f64, usize, bool)>,
    /// True horizontal path length of the base (m).
    pub distance_m: f64,
    last_pos: Option<Vector3<f64>>,
}

/// Summary of contact timing.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactTiming {
    /// True transitions.
    pub events: usize,
    /// True transitions with no detected one of the same kind within 50 ms.
    pub missed: usize,
    /// Largest |detected − true| time over the matched ones (s).
    pub err_max_s: f64,
}

impl Accuracy {
    /// Adds one estimate with its true sample: a sole truly touches the ground when it bears
    /// more than `truth_force` (N) or a corner lies within `ground_tol` (m) of it.
    pub fn add(&mut self, e: &Estimate, tr: &Truth, truth_force: f64, ground_tol: f64) {
        let p_est = Vector3::new(e.q[0], e.q[1], e.q[2]);
        let p_true = Vector3::from(tr.base_pos);
        let o = *self.origin.get_or_insert(p_true - p_est);
        let err = p_est + o - p_true;
        let h = err.xy().norm();
        self.pos_drift_m = h;
        self.pos_err_max_m = self.pos_err_max_m.max(h);
        let dv = Vector3::from(e.base_lin_vel_world) - Vector3::from(tr.base_lin_vel);
        self.vel_sq += dv.norm_squared();
        let qe = UnitQuaternion::from_quaternion(Quaternion::new(e.q[6], e.q[3], e.q[4], e.q[5]));
        let [w, x, y, z] = tr.base_quat;
        let qt = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z));
        self.ori_err_max_rad = self.ori_err_max_rad.max(qe.angle_to(&qt));
        self.samples += 1;
        if let Some(l) = self.last_pos {
            self.distance_m += (p_true - l).xy().norm();
        }
        self.last_pos = Some(p_true);
        let tc =
            [0, 1].map(|k| tr.foot_force_z[k] > truth_force || tr.sole_corner_z[k] < ground_tol);
        for (k, &c) in tc.iter().enumerate() {
            if let Some((t, on)) = self.det_state[k].feed(tr.t, e.touching[k]) {
                self.detected.push((t, k, on));
            }
            if let Some((t, on)) = self.truth_state[k].feed(tr.t, c) {
                self.truth.push((t, k, on));
            }
        }
    }

    /// RMS velocity error (m/s).
    pub fn vel_rmse_mps(&self) -> f64 {
        (self.vel_sq / self.samples.max(1) as f64).sqrt()
    }

    /// Contact timing against the truth.
    pub fn contact_timing(&self) -> ContactTiming {
        let mut c = ContactTiming {
            events: self.truth.len(),
            ..Default::default()
        };
        for &(t, k, on) in &self.truth {
            let best = self
                .detected
                .iter()
                .filter(|d| d.1 == k && d.2 == on)
                .map(|d| (d.0 - t).abs())
                .fold(f64::INFINITY, f64::min);
            if best <= 0.05 {
                c.err_max_s = c.err_max_s.max(best);
            } else {
                c.missed += 1;
            }
        }
        c
    }
}
