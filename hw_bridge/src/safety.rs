//! What the bridge enforces whatever the controller sends (issue 9 §4): no torque until armed,
//! gains ramped in on arming, every command clamped to the actuator's limits, non-finite
//! commands refused, a watchdog on the command's age, e-stop (damping, then off) and bus faults
//! (damping). Pure logic on actuator-side values, ticked by the bridge's cycle.

use crate::bus::BusConfig;
use crate::mapping::{ActuatorCommand, ActuatorState};
use model::JointLimits;

/// Settings of the gate (from the bus description, limits from [`crate::ActuationMap::limits`]).
#[derive(Debug, Clone)]
pub struct SafetyConfig {
    /// A command older than this trips the watchdog [s].
    pub watchdog_s: f64,
    /// Gain ramp after arming [s].
    pub gain_ramp_s: f64,
    /// Damping gain in damping mode [N m s/rad, actuator side].
    pub damping_kd: f64,
    /// E-stop: damping for this long, then off [s].
    pub estop_off_after_s: f64,
    /// Per-actuator limits.
    pub limits: Vec<JointLimits>,
}

impl SafetyConfig {
    /// The gate's settings for `bus` with actuator `limits`.
    pub fn new(bus: &BusConfig, limits: Vec<JointLimits>) -> Self {
        SafetyConfig {
            watchdog_s: bus.watchdog_ms * 1e-3,
            gain_ramp_s: bus.gain_ramp_s,
            damping_kd: bus.damping_kd,
            estop_off_after_s: bus.estop_off_after_s,
            limits,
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
    /// E-stops.
    pub estops: u64,
    /// Bus faults.
    pub faults: u64,
}

/// The safety gate between the controller's commands and the actuators.
#[derive(Debug, Clone)]
pub struct SafetyGate {
    cfg: SafetyConfig,
    armed_at: Option<f64>,
    estop_at: Option<f64>,
    fault: bool,
    last: Vec<ActuatorCommand>,
    last_t: Option<f64>,
    tripped: bool,
    stats: SafetyStats,
}

impl SafetyGate {
    /// A gate, unarmed.
    pub fn new(cfg: SafetyConfig) -> Self {
        let n = cfg.limits.len();
        SafetyGate {
            cfg,
            armed_at: None,
            estop_at: None,
            fault: false,
            last: vec![ActuatorCommand::default(); n],
            last_t: None,
            tripped: false,
            stats: SafetyStats::default(),
        }
    }

    /// Counters so far.
    pub fn stats(&self) -> SafetyStats {
        self.stats
    }

    /// Arm at `now`: the gains ramp in over `gain_ramp_s`. Clears an e-stop or fault.
    pub fn arm(&mut self, now: f64) {
        self.armed_at = Some(now);
        self.estop_at = None;
        self.fault = false;
    }

    /// E-stop (user command or the Medulla input): damping from this cycle on, then off.
    pub fn estop(&mut self, now: f64) {
        if self.estop_at.is_none() {
            self.estop_at = Some(now);
            self.stats.estops += 1;
        }
        self.armed_at = None;
    }

    /// A lost SubDevice or a working-counter mismatch: damping until re-armed.
    pub fn bus_fault(&mut self) {
        if !self.fault {
            self.fault = true;
            self.stats.faults += 1;
        }
    }

    /// Offer a command received at `now`. Non-finite fields (or a wrong length) refuse it
    /// whole; out-of-limit positions, velocities, torques and negative gains are clamped.
    /// Returns whether it was accepted.
    pub fn command(&mut self, now: f64, cmd: &[ActuatorCommand]) -> bool {
        let finite =
            |c: &ActuatorCommand| [c.q, c.qd, c.tau, c.kp, c.kd].iter().all(|v| v.is_finite());
        if cmd.len() != self.last.len() || !cmd.iter().all(finite) {
            self.stats.refused += 1;
            return false;
        }
        let mut clamped = false;
        for ((o, c), l) in self.last.iter_mut().zip(cmd).zip(&self.cfg.limits) {
            let mut clamp = |v: f64, lo: f64, hi: f64| {
                let r = v.clamp(lo, hi);
                clamped |= r != v;
                r
            };
            *o = ActuatorCommand {
                q: clamp(c.q, l.lower, l.upper),
                qd: clamp(c.qd, -l.velocity, l.velocity),
                tau: clamp(c.tau, -l.effort, l.effort),
                kp: clamp(c.kp, 0.0, f64::MAX),
                kd: clamp(c.kd, 0.0, f64::MAX),
            };
        }
        self.stats.clamped += clamped as u64;
        self.last_t = Some(now);
        true
    }

    /// The outputs for this cycle at `now` given the measured `state`; returns the mode.
    pub fn output(
        &mut self,
        now: f64,
        state: &[ActuatorState],
        out: &mut [ActuatorCommand],
    ) -> Mode {
        let damping = |out: &mut [ActuatorCommand], kd: f64| {
            for (o, s) in out.iter_mut().zip(state) {
                *o = ActuatorCommand {
                    q: s.q,
                    kd,
                    ..Default::default()
                };
            }
        };
        if let Some(t) = self.estop_at {
            if now - t < self.cfg.estop_off_after_s {
                damping(out, self.cfg.damping_kd);
                return Mode::Damping;
            }
            out.fill(ActuatorCommand::default());
            return Mode::Off;
        }
        if self.fault {
            damping(out, self.cfg.damping_kd);
            return Mode::Fault;
        }
        let Some(armed) = self.armed_at else {
            out.fill(ActuatorCommand::default());
            return Mode::Off;
        };
        let fresh = self
            .last_t
            .is_some_and(|t| now - t <= self.cfg.watchdog_s && t >= armed);
        if !fresh {
            if !self.tripped && self.last_t.is_some_and(|t| t >= armed) {
                self.stats.watchdog_trips += 1;
                self.tripped = true;
            }
            damping(out, self.cfg.damping_kd);
            return Mode::Damping;
        }
        self.tripped = false;
        let ramp = if self.cfg.gain_ramp_s > 0.0 {
            ((now - armed) / self.cfg.gain_ramp_s).clamp(0.0, 1.0)
        } else {
            1.0
        };
        for (o, c) in out.iter_mut().zip(&self.last) {
            *o = ActuatorCommand {
                kp: c.kp * ramp,
                kd: c.kd * ramp,
                tau: c.tau * ramp,
                ..*c
            };
        }
        Mode::Running
    }
}
