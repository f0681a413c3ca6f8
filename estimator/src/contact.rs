//! Contact detection: the sole force with hysteresis (the hardware's strain-gauge threshold,
//! PnC `contact_threshold`, made two-sided so noise does not chatter), and the lab's kinematic
//! heel/toe check (PnC `DracoStateEstimator`, facts §5: a sole corner within `contact_tol` of
//! the ground), which confirms a touchdown before the force reaches the upper threshold.

use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;

/// Thresholds and the sole's size.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ContactConfig {
    /// Force above which a sole comes into contact (N).
    pub on_force: f64,
    /// Force below which it leaves contact (N).
    pub off_force: f64,
    /// Half the sole's length (m), PnC `foot_half_length`.
    pub foot_half_length: f64,
    /// Half the sole's width (m), PnC `foot_half_width`.
    pub foot_half_width: f64,
    /// Height of a corner above the ground that still counts as touching (m), PnC `contact_tol`.
    pub contact_tol: f64,
}

impl Default for ContactConfig {
    fn default() -> Self {
        ContactConfig {
            on_force: 20.0,
            off_force: 8.0,
            foot_half_length: 0.11,
            foot_half_width: 0.0425,
            contact_tol: 0.002,
        }
    }
}

/// The detector's state.
#[derive(Clone, Debug)]
pub struct ContactDetector {
    cfg: ContactConfig,
    /// Contact states (left, right).
    pub contact: [bool; 2],
    /// Whether a sole corner touches the ground by kinematics (left, right).
    pub kinematic_touch: [bool; 2],
}

impl ContactDetector {
    /// A detector with both soles out of contact.
    pub fn new(cfg: ContactConfig) -> Self {
        ContactDetector {
            cfg,
            contact: [false; 2],
            kinematic_touch: [false; 2],
        }
    }

    /// Lowest corner height of a sole at `p` with rotation `r` (world).
    pub fn lowest_corner(&self, p: &Vector3<f64>, r: &Matrix3<f64>) -> f64 {
        let (l, w) = (self.cfg.foot_half_length, self.cfg.foot_half_width);
        [(l, w), (l, -w), (-l, w), (-l, -w)]
            .iter()
            .map(|&(x, y)| (p + r * Vector3::new(x, y, 0.0)).z)
            .fold(f64::INFINITY, f64::min)
    }

    /// One update: sole forces (N) and each sole's lowest-corner height above the ground
    /// (m; `None` when the ground is unknown).
    pub fn update(&mut self, force: [f64; 2], corner_height: [Option<f64>; 2]) -> [bool; 2] {
        for k in 0..2 {
            self.kinematic_touch[k] = corner_height[k].is_some_and(|h| h < self.cfg.contact_tol);
            let on = force[k] > self.cfg.on_force
                || (self.kinematic_touch[k] && force[k] > self.cfg.off_force);
            if self.contact[k] {
                self.contact[k] = force[k] >= self.cfg.off_force;
            } else {
                self.contact[k] = on;
            }
        }
        self.contact
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hysteresis_does_not_chatter_between_the_thresholds() {
        let mut d = ContactDetector::new(ContactConfig::default());
        let seq = [0.0, 15.0, 21.0, 12.0, 9.0, 7.9, 12.0, 19.0, 25.0];
        let want = [false, false, true, true, true, false, false, false, true];
        for (f, w) in seq.iter().zip(want) {
            assert_eq!(d.update([*f, 0.0], [None, None])[0], w, "force {f}");
        }
        // a corner on the ground confirms the touchdown before the upper threshold
        let mut d = ContactDetector::new(ContactConfig::default());
        assert!(d.update([10.0, 10.0], [Some(0.0005), Some(0.01)]) == [true, false]);
    }
}
