//! The push drivers of `push_const` and `push_impulse`, closed on simulator truth.

use super::{roll_pitch, T_BALANCE};
use lcmtypes::draco::sim_truth_t;

/// The push drivers, closed on simulator truth.
///
/// * `push_const`: a lateral (+y) force at the torso CoM raised in 5 N levels held 2 s each, then
///   (3 s after the lateral ramp ended) a forward (+x) one. A level is held if, for all of its
///   2 s, both soles keep >= 15 N (mean over 20 ms), the torso tilts <= 0.02 rad and the CoM
///   moves with the push at <= 0.05 m/s; at the first sample that breaks one the push is let go
///   over 1 s and the ramp ends, and the run goes on to end standing.
/// * `push_impulse`: lateral 0.1 s pushes of 2, 3, 4 … 20 N·s, one every 3 s (after the robot
///   has settled). An impulse is survived if the robot is standing 3 s later (torso below
///   0.1 rad); the ramp stops after the first impulse that tipped the torso past 0.08 rad, so
///   the next, larger one is never tried from a marginal state.
#[derive(Clone, Debug, Default)]
pub struct PushRamp {
    /// `true` for push_impulse.
    pub impulse: bool,
    /// The push's direction.
    pub axis: PushAxis,
    /// Earliest time of the first level (s).
    pub not_before: f64,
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

/// A push a ramp starts: a world force (N) for a duration (s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LevelPush {
    /// Force, world frame (N).
    pub force: [f64; 3],
    /// How long it acts (s).
    pub duration: f64,
}

/// A push ramp's direction in the world frame (the robot starts facing +x).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PushAxis {
    /// Toward +y, from the robot's right.
    #[default]
    Lateral,
    /// Toward +x, from behind.
    Forward,
}

impl PushAxis {
    /// The unit force direction.
    pub fn unit(self) -> [f64; 3] {
        match self {
            PushAxis::Lateral => [0.0, 1.0, 0.0],
            PushAxis::Forward => [1.0, 0.0, 0.0],
        }
    }
}

impl PushRamp {
    /// A ramp along `axis` starting no earlier than `not_before`.
    pub fn new(impulse: bool, axis: PushAxis, not_before: f64) -> Self {
        PushRamp {
            impulse,
            axis,
            not_before,
            ..Default::default()
        }
    }

    /// Push duration of each impulse (s).
    pub const IMPULSE_DURATION: f64 = 0.1;
    /// Largest impulse tried (N·s).
    pub const IMPULSE_CAP: f64 = 20.0;
    /// How long a failing held push takes to be let go (s).
    pub const RELEASE_TIME: f64 = 1.0;
    /// Largest torso tilt of a held push (rad): the walking scenarios' bound.
    pub const HELD_TILT: f64 = 0.02;
    /// Fastest CoM motion along a held push (m/s): a robot that holds it stands still, and
    /// one tipping over its soles' edge passes this before its torso tilts.
    pub const HELD_SPEED: f64 = 0.05;

    fn period(&self) -> f64 {
        if self.impulse {
            3.0
        } else {
            2.0
        }
    }

    /// Duration of the push to start for a new level.
    fn push_duration(&self) -> f64 {
        if self.impulse {
            Self::IMPULSE_DURATION
        } else {
            self.period()
        }
    }

    /// The CoM moves with the push faster than a held push allows.
    fn yielding(&self, s: &sim_truth_t) -> bool {
        let u = self.axis.unit();
        let v: f64 = (0..3).map(|k| s.com_vel[k] * u[k]).sum();
        v > Self::HELD_SPEED
    }

    /// A failing held push let go over `RELEASE_TIME` in ten steps, as a hand eases off: the
    /// level cancelled for the rest of its time, and ten tenths of it lasting 0.1, 0.2 … 1 s.
    /// (A sudden release of 70 N is itself a push the other way, larger than the ones held.)
    fn release(&self, t: f64, out: &mut Vec<LevelPush>) {
        out.push(self.along(-self.level, (self.t_level + self.period() - t).max(0.0)));
        out.extend(
            (1..=10).map(|k| self.along(self.level / 10.0, Self::RELEASE_TIME * k as f64 / 10.0)),
        );
    }

    /// A push of `force` (N) along the ramp's axis for `duration` (s).
    fn along(&self, force: f64, duration: f64) -> LevelPush {
        LevelPush {
            force: self.axis.unit().map(|u| u * force),
            duration,
        }
    }

    /// Feeds one truth sample and adds the pushes to start now to `out`: a level's when it
    /// begins, and for a held push that is failing, its release.
    pub fn on_truth(&mut self, s: &sim_truth_t, out: &mut Vec<LevelPush>) {
        let t = s.utime as f64 * 1e-6;
        if self.done || t < self.not_before {
            return;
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
            } else if self.ok && (unloaded || tilt > Self::HELD_TILT || self.yielding(s)) {
                self.ok = false;
                self.release(t, out);
                return;
            }
        }
        if self.level == 0.0 || t - self.t_level >= self.period() {
            if self.level > 0.0 {
                if self.ok {
                    self.max_held = self.level;
                }
                if !self.ok || self.unloaded {
                    self.done = true;
                    return;
                }
            }
            if self.impulse && self.level >= Self::IMPULSE_CAP {
                self.done = true;
                return;
            }
            self.level += if self.impulse { 1.0 } else { 5.0 };
            if self.impulse && self.level < 2.0 {
                self.level = 2.0;
            }
            self.t_level = t;
            self.ok = true;
            self.unloaded = false;
            let force = if self.impulse {
                self.level / Self::IMPULSE_DURATION
            } else {
                self.level
            };
            out.push(self.along(force, self.push_duration()));
        }
    }
}

/// The push ramps of a scenario, run one after the other, and the force to apply next.
#[derive(Clone, Debug)]
pub struct PushDrive {
    /// The ramps in the order they run.
    pub ramps: Vec<PushRamp>,
    current: usize,
    /// The pushes to start now, taken by the scenario driver.
    pub pending: Vec<LevelPush>,
}

impl PushDrive {
    /// How long the robot stands between two ramps (s).
    const SETTLE: f64 = 3.0;

    /// `push_impulse`'s lateral impulses.
    pub fn impulses() -> Self {
        Self::of(vec![PushRamp::new(
            true,
            PushAxis::Lateral,
            T_BALANCE + 1.0,
        )])
    }

    /// `push_const`'s lateral, then forward, held pushes.
    pub fn held() -> Self {
        Self::of(vec![
            PushRamp::new(false, PushAxis::Lateral, T_BALANCE + 1.0),
            PushRamp::new(false, PushAxis::Forward, f64::INFINITY),
        ])
    }

    fn of(ramps: Vec<PushRamp>) -> Self {
        PushDrive {
            ramps,
            current: 0,
            pending: Vec::new(),
        }
    }

    /// Feeds one truth sample to the running ramp; the next starts `SETTLE` after it ended.
    pub fn on_truth(&mut self, s: &sim_truth_t) {
        let Some(r) = self.ramps.get_mut(self.current) else {
            return;
        };
        r.on_truth(s, &mut self.pending);
        if r.done {
            self.current += 1;
            if let Some(next) = self.ramps.get_mut(self.current) {
                next.not_before = s.utime as f64 * 1e-6 + Self::SETTLE;
            }
        }
    }

    /// The summary's entries: each ramp's largest level held or survived.
    pub fn summary(&self) -> impl Iterator<Item = (&'static str, f64)> + '_ {
        self.ramps.iter().map(|r| {
            let key = match (r.impulse, r.axis) {
                (true, _) => "impulse_max_ns",
                (false, PushAxis::Lateral) => "push_max_held_n",
                (false, PushAxis::Forward) => "push_fwd_max_held_n",
            };
            (key, r.max_held)
        })
    }
}
