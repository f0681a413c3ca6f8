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
/// * `push_impulse`: 0.1 s pushes of 2, 3, 4 … 20 N·s (`push_step`: 10, 12, … 20 N·s), one
///   every 3 s (after the robot has settled), lateral unless `--push-axis` says otherwise. An impulse is survived if the robot is standing 3 s later (torso below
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
    /// The impulses tried: the first, the increment and the largest (N·s).
    pub impulses: ImpulseLevels,
    /// Sole forces over the last 20 ms (Bullet's per-step contact force chatters).
    pub fz_window: std::collections::VecDeque<[f64; 2]>,
    /// Where each sole in the air lifted off (world x, y), from truth.
    pub lifted_at: [Option<nalgebra::Vector2<f64>>; 2],
    /// Steps (lift-offs) during the current level.
    pub level_steps: u32,
    /// The most steps a survived level took.
    pub steps_max: u32,
    /// Steps over every survived level.
    pub steps_total: u32,
}

/// The impulses of an impulse ramp (N·s): `first`, then `increment` more each time, up to
/// `cap`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImpulseLevels {
    /// The first impulse (N·s).
    pub first: f64,
    /// The increment (N·s).
    pub increment: f64,
    /// The largest tried (N·s).
    pub cap: f64,
}

impl ImpulseLevels {
    /// `push_impulse`'s: 2, 3, … 20 N·s.
    pub const ANKLE: ImpulseLevels = ImpulseLevels {
        first: 2.0,
        increment: 1.0,
        cap: 20.0,
    };
    /// `push_step`'s: 10, 12, … 20 N·s, from below the ankle's limit (14–15 N·s sagittally)
    /// to the goal of issue 19 §4 (docs/draco3.md "Push recovery by stepping").
    pub const STEPPING: ImpulseLevels = ImpulseLevels {
        first: 10.0,
        increment: 2.0,
        cap: 20.0,
    };

    /// How many impulses the ramp tries at most.
    pub fn count(&self) -> usize {
        ((self.cap - self.first) / self.increment).round() as usize + 1
    }
}

impl Default for ImpulseLevels {
    fn default() -> Self {
        Self::ANKLE
    }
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
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
#[value(rename_all = "snake_case")]
pub enum PushAxis {
    /// Toward +y, from the robot's right.
    #[default]
    Lateral,
    /// Toward +x, from behind.
    Forward,
    /// Toward −x, from the front.
    Backward,
}

impl PushAxis {
    /// The unit force direction.
    pub fn unit(self) -> [f64; 3] {
        match self {
            PushAxis::Lateral => [0.0, 1.0, 0.0],
            PushAxis::Forward => [1.0, 0.0, 0.0],
            PushAxis::Backward => [-1.0, 0.0, 0.0],
        }
    }

    /// The name on the command line and in summaries.
    pub fn name(self) -> &'static str {
        match self {
            PushAxis::Lateral => "lateral",
            PushAxis::Forward => "forward",
            PushAxis::Backward => "backward",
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

    /// A sole this high (m) is in the air; one this low has landed.
    const AIRBORNE_Z: f64 = 0.01;
    const LANDED_Z: f64 = 0.005;
    /// A sole that lands this far (m) from where it lifted off has taken a step (a sole a
    /// tipping robot lifts comes down where it was).
    const STEP_MIN: f64 = 0.03;

    /// Counts the steps of the true soles `soles` (world): a lift-off, and a landing
    /// `STEP_MIN` or more from it.
    fn count_steps(&mut self, soles: &[nalgebra::Vector3<f64>; 2]) {
        for (lifted, p) in self.lifted_at.iter_mut().zip(soles) {
            match *lifted {
                None if p.z > Self::AIRBORNE_Z => *lifted = Some(p.xy()),
                Some(from) if p.z < Self::LANDED_Z => {
                    if (p.xy() - from).norm() >= Self::STEP_MIN {
                        self.level_steps += 1;
                    }
                    *lifted = None;
                }
                _ => {}
            }
        }
    }

    /// Feeds one truth sample, with the true soles `soles` (world), and adds the pushes to
    /// start now to `out`: a level's when it begins, and for a held push that is failing, its
    /// release.
    pub fn on_truth(
        &mut self,
        s: &sim_truth_t,
        soles: &[nalgebra::Vector3<f64>; 2],
        out: &mut Vec<LevelPush>,
    ) {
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
        self.count_steps(soles);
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
                    self.steps_max = self.steps_max.max(self.level_steps);
                    self.steps_total += self.level_steps;
                }
                if !self.ok || self.unloaded {
                    self.done = true;
                    return;
                }
            }
            let l = self.impulses;
            if self.impulse && self.level >= l.cap {
                self.done = true;
                return;
            }
            self.level += if self.impulse { l.increment } else { 5.0 };
            if self.impulse && self.level < l.first {
                self.level = l.first;
            }
            self.t_level = t;
            self.ok = true;
            self.unloaded = false;
            self.level_steps = 0;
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

    /// The 0.1 s impulses `levels` along `axis`: `push_impulse`'s and `push_step`'s.
    pub fn impulses(axis: PushAxis, levels: ImpulseLevels) -> Self {
        Self::of(vec![PushRamp {
            impulses: levels,
            ..PushRamp::new(true, axis, T_BALANCE + 1.0)
        }])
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

    /// Feeds one truth sample, with the true soles (world), to the running ramp; the next
    /// starts `SETTLE` after it ended.
    pub fn on_truth(&mut self, s: &sim_truth_t, soles: &[nalgebra::Vector3<f64>; 2]) {
        let Some(r) = self.ramps.get_mut(self.current) else {
            return;
        };
        r.on_truth(s, soles, &mut self.pending);
        if r.done {
            self.current += 1;
            if let Some(next) = self.ramps.get_mut(self.current) {
                next.not_before = s.utime as f64 * 1e-6 + Self::SETTLE;
            }
        }
    }

    /// The recovery steps of the impulse ramps: the most a survived impulse took, and all
    /// the survived impulses took.
    pub fn steps(&self) -> Option<(u32, u32)> {
        let r = self.ramps.iter().find(|r| r.impulse)?;
        Some((r.steps_max, r.steps_total))
    }

    /// The summary's entries: each ramp's largest level held or survived.
    pub fn summary(&self) -> impl Iterator<Item = (&'static str, f64)> + '_ {
        self.ramps.iter().map(|r| {
            let key = match (r.impulse, r.axis) {
                (true, _) => "impulse_max_ns",
                (false, PushAxis::Lateral) => "push_max_held_n",
                (false, PushAxis::Forward) => "push_fwd_max_held_n",
                (false, PushAxis::Backward) => "push_back_max_held_n",
            };
            (key, r.max_held)
        })
    }
}
