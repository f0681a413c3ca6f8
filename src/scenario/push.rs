//! The push drivers of `push_const` and `push_impulse`, closed on simulator truth.

use super::{roll_pitch, T_BALANCE};
use lcmtypes::draco::sim_truth_t;

/// The push drivers, closed on simulator truth.
///
/// * `push_const`: a lateral (+y) force at the torso CoM raised in 5 N levels held 2 s each. A
///   level is held if both soles keep >= 15 N (mean over 20 ms) and the torso tilts <= 0.05 rad; the ramp stops at
///   the first level not held, and the run goes on to end standing.
/// * `push_impulse`: lateral 0.1 s pushes of 2, 3, 4 … 20 N·s, one every 3 s (after the robot
///   has settled). An impulse is survived if the robot is standing 3 s later (torso below
///   0.1 rad); the ramp stops after the first impulse that tipped the torso past 0.08 rad, so
///   the next, larger one is never tried from a marginal state.
#[derive(Clone, Debug, Default)]
pub struct PushRamp {
    /// `true` for push_impulse.
    pub impulse: bool,
    /// Current level (N for push_const, N·s for push_impulse), 0 before the first.
    pub level: f64,
    /// Start of the current level (s).
    pub t_level: f64,
    /// Largest level held / survived so far.
    pub max_held: f64,
    /// The ramp has ended.
    pub done: bool,
    /// The current level is holding.
    pub ok: bool,
    /// The current impulse was marginal (torso past 0.08 rad).
    pub unloaded: bool,
    /// Sole forces over the last 20 ms (Bullet's per-step contact force chatters).
    pub fz_window: std::collections::VecDeque<[f64; 2]>,
}

impl PushRamp {
    /// Push duration of each impulse (s).
    pub const IMPULSE_DURATION: f64 = 0.1;
    /// Largest impulse tried (N·s).
    pub const IMPULSE_CAP: f64 = 20.0;

    fn period(&self) -> f64 {
        if self.impulse {
            3.0
        } else {
            2.0
        }
    }

    /// Duration of the push to start for a new level.
    pub fn push_duration(&self) -> f64 {
        if self.impulse {
            Self::IMPULSE_DURATION
        } else {
            self.period()
        }
    }

    /// Feeds one truth sample; returns the lateral force (N) to apply now when a level begins.
    pub fn on_truth(&mut self, s: &sim_truth_t) -> Option<f64> {
        let t = s.utime as f64 * 1e-6;
        if self.done || t < T_BALANCE + 1.0 {
            return None;
        }
        let (roll, pitch) = roll_pitch(&s.base_quat);
        let tilt = roll.abs().max(pitch.abs());
        // a sole lifts when its mean force over 20 ms falls below 15 N
        self.fz_window
            .push_back([s.lfoot_wrench[5], s.rfoot_wrench[5]]);
        if self.fz_window.len() > 20 {
            self.fz_window.pop_front();
        }
        let n = self.fz_window.len() as f64;
        let mean = |k: usize| self.fz_window.iter().map(|f| f[k]).sum::<f64>() / n;
        let unloaded = mean(0) < 15.0 || mean(1) < 15.0;
        if self.level > 0.0 {
            if self.impulse {
                // marginal: the torso tipped past 0.08 rad while recovering
                self.unloaded |= tilt > 0.08;
                self.ok = tilt <= 0.1 && s.base_pos[2] > 0.5;
            } else if unloaded || tilt > 0.05 {
                self.ok = false;
            }
        }
        if self.level == 0.0 || t - self.t_level >= self.period() {
            if self.level > 0.0 {
                if self.ok {
                    self.max_held = self.level;
                }
                if !self.ok || self.unloaded {
                    self.done = true;
                    return None;
                }
            }
            if self.impulse && self.level >= Self::IMPULSE_CAP {
                self.done = true;
                return None;
            }
            self.level += if self.impulse { 1.0 } else { 5.0 };
            if self.impulse && self.level < 2.0 {
                self.level = 2.0;
            }
            self.t_level = t;
            self.ok = true;
            self.unloaded = false;
            return Some(if self.impulse {
                self.level / Self::IMPULSE_DURATION
            } else {
                self.level
            });
        }
        None
    }
}
