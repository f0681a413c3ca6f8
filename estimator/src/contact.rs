//! Contact detection: the sole force with hysteresis (the hardware's strain-gauge threshold,
//! PnC `contact_threshold`, made two-sided so noise does not chatter), and the lab's kinematic
//! heel/toe check (PnC `DracoStateEstimator`, docs/draco3.md, Estimator: a sole corner within `contact_tol` of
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
    /// How long a sole must stay loaded before an estimator anchors on it (s): a landing sole
    /// settles, and Bullet's contact force chatters.
    pub settle_time: f64,
    /// Smallest share of the total sole load a sole must carry for an estimator to anchor on
    /// it: a sole being unloaded for lift-off can slide before it leaves the ground.
    pub min_load_share: f64,
}

impl Default for ContactConfig {
    fn default() -> Self {
        ContactConfig {
            on_force: 20.0,
            off_force: 8.0,
            foot_half_length: 0.11,
            foot_half_width: 0.0425,
            contact_tol: 0.003,
            settle_time: 0.03,
            min_load_share: 0.2,
        }
    }
}

/// Lowest corner height of a sole of the size in `cfg` at `p` with rotation `r` (world).
pub fn lowest_corner(cfg: &ContactConfig, p: &Vector3<f64>, r: &Matrix3<f64>) -> f64 {
    let (l, w) = (cfg.foot_half_length, cfg.foot_half_width);
    [(l, w), (l, -w), (-l, w), (-l, -w)]
        .iter()
        .map(|&(x, y)| (p + r * Vector3::new(x, y, 0.0)).z)
        .fold(f64::INFINITY, f64::min)
}

/// The detector's state.
#[derive(Clone, Debug)]
pub struct ContactDetector {
    cfg: ContactConfig,
    /// Touching the ground: loaded, or a corner on the ground by kinematics (left, right).
    pub contact: [bool; 2],
    /// Bearing load: the force with hysteresis (left, right). The estimators anchor on these.
    pub loaded: [bool; 2],
    /// How long each sole has been in its current loaded/unloaded state (s).
    pub dwell: [f64; 2],
    dt: f64,
    force: [f64; 2],
    /// Whether a sole corner touches the ground by kinematics (left, right).
    pub kinematic_touch: [bool; 2],
}

impl ContactDetector {
    /// A detector sampled every `dt` seconds, with both soles out of contact.
    pub fn new(cfg: ContactConfig, dt: f64) -> Self {
        ContactDetector {
            cfg,
            contact: [false; 2],
            loaded: [false; 2],
            dwell: [0.0; 2],
            dt,
            force: [0.0; 2],
            kinematic_touch: [false; 2],
        }
    }

    /// Lowest corner height of a sole at `p` with rotation `r` (world).
    pub fn lowest_corner(&self, p: &Vector3<f64>, r: &Matrix3<f64>) -> f64 {
        lowest_corner(&self.cfg, p, r)
    }

    /// Each sole's lowest-corner height above the other sole's plane, when the other bears
    /// load (a sole cannot see itself lift off the ground it anchors): `soles[k]` are the
    /// placements relative to the base, world-aligned.
    pub fn corner_heights(&self, soles: &[model::Se3; 2]) -> [Option<f64>; 2] {
        [0, 1].map(|k| {
            let o = 1 - k;
            self.loaded[o].then(|| {
                self.lowest_corner(&soles[k].translation, &soles[k].rotation)
                    - soles[o].translation.z
            })
        })
    }

    /// Whether an estimator may anchor on sole `k`: loaded for at least the settle time and
    /// carrying at least the minimum share of the load.
    pub fn anchorable(&self, k: usize) -> bool {
        let total = self.force[0] + self.force[1];
        self.loaded[k]
            && self.dwell[k] >= self.cfg.settle_time
            && self.force[k] >= self.cfg.min_load_share * total
    }

    /// One update: sole forces (N) and each sole's lowest-corner height above the ground
    /// (m; `None` when the ground is unknown). Returns [`ContactDetector::contact`].
    pub fn update(&mut self, force: [f64; 2], corner_height: [Option<f64>; 2]) -> [bool; 2] {
        self.force = force;
        for k in 0..2 {
            self.kinematic_touch[k] = corner_height[k].is_some_and(|h| h < self.cfg.contact_tol);
            let was = self.loaded[k];
            self.loaded[k] = if was {
                force[k] >= self.cfg.off_force
            } else {
                force[k] > self.cfg.on_force
            };
            self.dwell[k] = if self.loaded[k] == was {
                self.dwell[k] + self.dt
            } else {
                0.0
            };
            self.contact[k] = self.loaded[k] || self.kinematic_touch[k];
        }
        self.contact
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hysteresis_does_not_chatter_between_the_thresholds() {
        let c = ContactConfig::default();
        let mut d = ContactDetector::new(c, 0.001);
        let (on, off) = (c.on_force, c.off_force);
        let seq = [
            0.0,
            on - 1.0,
            on + 1.0,
            off + 1.0,
            off + 0.1,
            off - 0.1,
            on - 1.0,
            on + 5.0,
        ];
        let want = [false, false, true, true, true, false, false, true];
        for (f, w) in seq.iter().zip(want) {
            assert_eq!(d.update([*f, 0.0], [None, None])[0], w, "force {f}");
        }
        // a corner on the ground is touching before the force says so; not loaded yet
        let mut d = ContactDetector::new(c, 0.001);
        assert_eq!(
            d.update([5.0, 5.0], [Some(0.0005), Some(0.01)]),
            [true, false]
        );
        assert_eq!(d.loaded, [false, false]);
    }
}
