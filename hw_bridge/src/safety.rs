//! What the bridge enforces whatever the controller sends (docs/safety.md): no torque until
//! armed, gains and set points ramped in from the measured posture on arming, every command
//! clamped to the actuator's limits (gains included), non-finite commands refused, a watchdog
//! on the age of the sample a command answers that latches damping until an explicit re-arm,
//! e-stop (damping, then off) and bus faults (damping). Pure logic on actuator-side values,
//! ticked by the bridge's cycle.

use crate::bus::BusConfig;
use crate::mapping::{ActuationMap, ActuatorCommand, ActuatorState};
use model::JointLimits;

/// Upper bounds of one actuator's impedance gains (board side).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainLimits {
    /// Largest stiffness [N m/rad].
    pub kp_max: f64,
    /// Largest damping [N m s/rad].
    pub kd_max: f64,
}

/// Settings of the gate (from the bus description, limits from [`ActuationMap::limits`]).
#[derive(Debug, Clone)]
pub struct SafetyConfig {
    /// A command answering a sample older than this trips the watchdog [s].
    pub watchdog_s: f64,
    /// Gain ramp after arming [s].
    pub gain_ramp_s: f64,
    /// Damping gain in damping mode [N m s/rad, actuator side].
    pub damping_kd: f64,
    /// E-stop: damping for this long, then off [s].
    pub estop_off_after_s: f64,
    /// Per-actuator limits.
    pub limits: Vec<JointLimits>,
    /// Per-actuator gain bounds.
    pub gains: Vec<GainLimits>,
}

impl SafetyConfig {
    /// The gate's settings for `bus` with actuator `limits` (in `map`'s order): each
    /// actuator's gain bounds are its entry's `kp_max`/`kd_max`, else follow from its effort
    /// by the bus's `[gain_bounds]`.
    pub fn new(bus: &BusConfig, map: &ActuationMap, limits: Vec<JointLimits>) -> Self {
        let b = bus.gain_bounds;
        let gains = map
            .names()
            .iter()
            .zip(&limits)
            .map(|(name, l)| {
                let spec = bus.subdevice.iter().find(|s| &s.name == name);
                GainLimits {
                    kp_max: spec
                        .and_then(|s| s.kp_max)
                        .unwrap_or(l.effort / b.kp_full_effort_rad),
                    kd_max: spec
                        .and_then(|s| s.kd_max)
                        .unwrap_or(l.effort / b.kd_full_effort_rad_s),
                }
            })
            .collect();
        SafetyConfig {
            watchdog_s: bus.watchdog_ms * 1e-3,
            gain_ramp_s: bus.gain_ramp_s,
            damping_kd: bus.damping_kd,
            estop_off_after_s: bus.estop_off_after_s,
            limits,
            gains,
        }
    }
}

/// What the outputs are doing (`DRACO_BRIDGE_STATUS.mode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// No torque (not armed, or after an e-stop's damping).
    Off,
    /// Damping: no command, a stale one, or an e-stop.
    Damping,
    /// The controller's commands, clamped.
    Running,
    /// A bus fault: damping until re-armed.
    Fault,
}

/// Counters for `DRACO_BRIDGE_STATUS`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SafetyStats {
    /// Commands refused (a non-finite field, or the wrong length).
    pub refused: u64,
    /// Commands with at least one field clamped.
    pub clamped: u64,
    /// Times the watchdog tripped.
    pub watchdog_trips: u64,
    /// At the last trip: how old the newest answered sample was [µs] (above the watchdog).
    pub watchdog_age_us: u64,
    /// E-stops.
    pub estops: u64,
    /// Bus faults.
    pub faults: u64,
}

/// Whether commands may reach the actuators.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Arming {
    /// Never armed, or after an e-stop.
    Unarmed,
    /// Armed at this time: commands pass, gains ramping in.
    Armed(f64),
    /// The watchdog tripped: damping until [`SafetyGate::arm`].
    Tripped,
}

/// The safety gate between the controller's commands and the actuators.
#[derive(Debug, Clone)]
pub struct SafetyGate {
    cfg: SafetyConfig,
    arming: Arming,
    estop_at: Option<f64>,
    fault: bool,
    last: Vec<ActuatorCommand>,
    last_t: Option<f64>,
    /// The measured posture the set points ramp from, taken at the first output after arming.
    posture: Vec<f64>,
    posture_taken: bool,
    stats: SafetyStats,
}

impl SafetyGate {
    /// A gate, unarmed.
    pub fn new(cfg: SafetyConfig) -> Self {
        let n = cfg.limits.len();
        SafetyGate {
            cfg,
            arming: Arming::Unarmed,
            estop_at: None,
            fault: false,
            last: vec![ActuatorCommand::default(); n],
            last_t: None,
            posture: vec![0.0; n],
            posture_taken: false,
            stats: SafetyStats::default(),
        }
    }

    /// Counters so far.
    pub fn stats(&self) -> SafetyStats {
        self.stats
    }

    /// The settings.
    pub fn config(&self) -> &SafetyConfig {
        &self.cfg
    }

    /// Whether the outputs follow the controller (armed, no trip, e-stop or fault).
    fn running(&self) -> bool {
        matches!(self.arming, Arming::Armed(_)) && self.estop_at.is_none() && !self.fault
    }

    /// Arm at `now`: commands answering samples from `now` on pass, gains and set points ramp
    /// in over `gain_ramp_s` from the measured posture. Clears a watchdog trip, e-stop or
    /// fault. Already running: nothing changes (returns false), so a repeated request never
    /// drops the gains.
    pub fn arm(&mut self, now: f64) -> bool {
        if self.running() {
            return false;
        }
        self.arming = Arming::Armed(now);
        self.posture_taken = false;
        self.estop_at = None;
        self.fault = false;
        true
    }

    /// E-stop (user command or the Medulla input): damping from this cycle on, then off.
    pub fn estop(&mut self, now: f64) {
        if self.estop_at.is_none() {
            self.estop_at = Some(now);
            self.stats.estops += 1;
        }
        self.arming = Arming::Unarmed;
    }

    /// A lost SubDevice or a working-counter mismatch: damping until re-armed.
    pub fn bus_fault(&mut self) {
        if !self.fault {
            self.fault = true;
            self.stats.faults += 1;
        }
    }

    /// Offer a command answering the sample of time `t`. Non-finite fields (or a wrong
    /// length) refuse it whole; out-of-limit positions, velocities, torques and gains
    /// (negative, or above the actuator's bound) are clamped. Returns whether it was accepted.
    pub fn command(&mut self, t: f64, cmd: &[ActuatorCommand]) -> bool {
        let finite =
            |c: &ActuatorCommand| [c.q, c.qd, c.tau, c.kp, c.kd].iter().all(|v| v.is_finite());
        if cmd.len() != self.last.len() || !cmd.iter().all(finite) {
            self.stats.refused += 1;
            return false;
        }
        let mut clamped = false;
        let bounds = self.cfg.limits.iter().zip(&self.cfg.gains);
        for ((o, c), (l, g)) in self.last.iter_mut().zip(cmd).zip(bounds) {
            let mut clamp = |v: f64, lo: f64, hi: f64| {
                let r = v.clamp(lo, hi);
                clamped |= r != v;
                r
            };
            *o = ActuatorCommand {
                q: clamp(c.q, l.lower, l.upper),
                qd: clamp(c.qd, -l.velocity, l.velocity),
                tau: clamp(c.tau, -l.effort, l.effort),
                kp: clamp(c.kp, 0.0, g.kp_max),
                kd: clamp(c.kd, 0.0, g.kd_max),
            };
        }
        self.stats.clamped += clamped as u64;
        self.last_t = Some(t);
        true
    }

    /// The outputs for this cycle at `now` given the measured `state`; returns the mode.
    pub fn output(
        &mut self,
        now: f64,
        state: &[ActuatorState],
        out: &mut [ActuatorCommand],
    ) -> Mode {
        if let Some(t) = self.estop_at {
            if now - t < self.cfg.estop_off_after_s {
                self.damping(state, out);
                return Mode::Damping;
            }
            out.fill(ActuatorCommand::default());
            return Mode::Off;
        }
        if self.fault {
            self.damping(state, out);
            return Mode::Fault;
        }
        let armed = match self.arming {
            Arming::Unarmed => {
                out.fill(ActuatorCommand::default());
                return Mode::Off;
            }
            Arming::Tripped => {
                self.damping(state, out);
                return Mode::Damping;
            }
            Arming::Armed(at) => at,
        };
        let answered_since_armed = self.last_t.is_some_and(|t| t >= armed);
        if !answered_since_armed {
            // armed, waiting for the first command
            self.damping(state, out);
            return Mode::Damping;
        }
        if let Some(age) = self
            .last_t
            .map(|t| now - t)
            .filter(|a| *a > self.cfg.watchdog_s)
        {
            self.stats.watchdog_trips += 1;
            self.stats.watchdog_age_us = (age * 1e6).round() as u64;
            self.arming = Arming::Tripped;
            self.damping(state, out);
            return Mode::Damping;
        }
        if !self.posture_taken {
            for (p, s) in self.posture.iter_mut().zip(state) {
                *p = s.q;
            }
            self.posture_taken = true;
        }
        self.ramp(now - armed, out);
        Mode::Running
    }

    /// The last command ramped in, `since` s after arming: gains and feed-forward scaled by
    /// r = since / gain_ramp_s ∈ [0, 1], the position set point moved from the posture
    /// measured at arming, q* = q₀ + r (q_cmd − q₀), the velocity set point scaled by r.
    fn ramp(&self, since: f64, out: &mut [ActuatorCommand]) {
        let r = if self.cfg.gain_ramp_s > 0.0 {
            (since / self.cfg.gain_ramp_s).clamp(0.0, 1.0)
        } else {
            1.0
        };
        for ((o, c), q0) in out.iter_mut().zip(&self.last).zip(&self.posture) {
            *o = ActuatorCommand {
                q: q0 + r * (c.q - q0),
                qd: r * c.qd,
                tau: r * c.tau,
                kp: r * c.kp,
                kd: r * c.kd,
            };
        }
    }

    /// Damping about the measured posture.
    fn damping(&self, state: &[ActuatorState], out: &mut [ActuatorCommand]) {
        for (o, s) in out.iter_mut().zip(state) {
            *o = ActuatorCommand {
                q: s.q,
                kd: self.cfg.damping_kd,
                ..Default::default()
            };
        }
    }
}
