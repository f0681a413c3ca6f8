//! Actuation mapping: model joints (27) ⇄ actuator boards (25).
//!
//! The rolling knee (Bang et al. 2023 §2.1; docs/draco3.md, Model) is one actuator of the total knee angle
//! q_knee = q_jp + q_jd. On the way in the bridge sets q_jp = q_jd = q_knee/2 (the same for
//! rates) and gives the measured knee torque to the distal joint as τ_jd = 2 τ_knee (the
//! proximal joint is passive). On the way out it sends q_knee = 2 q_jd, q̇_knee = 2 q̇_jd and
//! τ_knee = τ_jd / 2, as the lab's nodelet does, and the gains that give the same joint torque:
//! τ_jd = kp_jd (q_jd* − q_jd) = 2 kp_knee (q_knee* − q_knee) ⇒ kp_knee = kp_jd / 4 (kd alike).
//! A board with a motor-side transmission r takes q_m = r q, q̇_m = r q̇, τ_m = τ / r,
//! kp_m = kp / r², kd_m = kd / r² (paper §3.4).

use crate::bus::{Board, BusConfig, BusError};
use model::{JointLimits, Model};

/// What an actuator board reports, on its own side (joint side, or motor side with a ratio).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ActuatorState {
    /// Position [rad].
    pub q: f64,
    /// Velocity [rad/s].
    pub qd: f64,
    /// Torque [N m].
    pub tau: f64,
}

/// What an actuator board is told: τ = τ_ff + kp (q* − q) + kd (q̇* − q̇) on its side.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ActuatorCommand {
    /// Position set point [rad].
    pub q: f64,
    /// Velocity set point [rad/s].
    pub qd: f64,
    /// Feed-forward torque [N m].
    pub tau: f64,
    /// Stiffness [N m/rad].
    pub kp: f64,
    /// Damping [N m s/rad].
    pub kd: f64,
}

/// Joint-space state in the model's order.
#[derive(Debug, Clone, PartialEq)]
pub struct JointState {
    /// Positions [rad].
    pub q: Vec<f64>,
    /// Velocities [rad/s].
    pub qd: Vec<f64>,
    /// Torques [N m].
    pub tau: Vec<f64>,
}

/// Joint-space impedance command in the model's order (as in `DRACO_COMMAND`).
#[derive(Debug, Clone, PartialEq)]
pub struct JointCommand {
    /// Position set points [rad].
    pub q: Vec<f64>,
    /// Velocity set points [rad/s].
    pub qd: Vec<f64>,
    /// Feed-forward torques [N m].
    pub tau: Vec<f64>,
    /// Stiffness [N m/rad].
    pub kp: Vec<f64>,
    /// Damping [N m s/rad].
    pub kd: Vec<f64>,
}

impl JointCommand {
    /// No set point, no gain, no torque on `n` joints.
    pub fn zeros(n: usize) -> Self {
        JointCommand {
            q: vec![0.0; n],
            qd: vec![0.0; n],
            tau: vec![0.0; n],
            kp: vec![0.0; n],
            kd: vec![0.0; n],
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Actuator {
    board: Board,
    ratio: f64,
}

/// The mapping of one bus onto one model.
#[derive(Debug, Clone)]
pub struct ActuationMap {
    actuators: Vec<Actuator>,
    names: Vec<String>,
    njoints: usize,
}

impl ActuationMap {
    /// The mapping described by `bus` for `model`'s joints (actuator boards only, ring order).
    pub fn new(bus: &BusConfig, model: &Model) -> Result<Self, BusError> {
        let boards = bus.boards(&model.joint_names)?;
        let mut actuators = Vec::new();
        let mut names = Vec::new();
        for (b, s) in boards.into_iter().zip(&bus.subdevice) {
            if matches!(b, Board::Joint(_) | Board::RollingKnee(..)) {
                actuators.push(Actuator {
                    board: b,
                    ratio: s.motor_ratio.unwrap_or(1.0),
                });
                names.push(s.name.clone());
            }
        }
        Ok(ActuationMap {
            actuators,
            names,
            njoints: model.joint_names.len(),
        })
    }

    /// Number of actuators.
    pub fn len(&self) -> usize {
        self.actuators.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.actuators.is_empty()
    }

    /// Board names, in ring order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Actuators → joints (model order); joints no board drives read 0.
    pub fn joint_state(&self, act: &[ActuatorState], out: &mut JointState) {
        for v in [&mut out.q, &mut out.qd, &mut out.tau] {
            v.clear();
            v.resize(self.njoints, 0.0);
        }
        for (a, s) in self.actuators.iter().zip(act) {
            let r = a.ratio;
            let (q, qd, tau) = (s.q / r, s.qd / r, s.tau * r);
            match a.board {
                Board::Joint(j) => {
                    (out.q[j], out.qd[j], out.tau[j]) = (q, qd, tau);
                }
                Board::RollingKnee(p, d) => {
                    (out.q[p], out.qd[p], out.tau[p]) = (q / 2.0, qd / 2.0, 0.0);
                    (out.q[d], out.qd[d], out.tau[d]) = (q / 2.0, qd / 2.0, 2.0 * tau);
                }
                _ => {}
            }
        }
    }

    /// Joints (model order) → actuator commands, in ring order.
    pub fn actuator_commands(&self, c: &JointCommand, out: &mut [ActuatorCommand]) {
        for (a, o) in self.actuators.iter().zip(out.iter_mut()) {
            let joint_side = match a.board {
                Board::Joint(j) => ActuatorCommand {
                    q: c.q[j],
                    qd: c.qd[j],
                    tau: c.tau[j],
                    kp: c.kp[j],
                    kd: c.kd[j],
                },
                Board::RollingKnee(_, d) => ActuatorCommand {
                    q: 2.0 * c.q[d],
                    qd: 2.0 * c.qd[d],
                    tau: c.tau[d] / 2.0,
                    kp: c.kp[d] / 4.0,
                    kd: c.kd[d] / 4.0,
                },
                _ => ActuatorCommand::default(),
            };
            let r = a.ratio;
            *o = ActuatorCommand {
                q: joint_side.q * r,
                qd: joint_side.qd * r,
                tau: joint_side.tau / r,
                kp: joint_side.kp / (r * r),
                kd: joint_side.kd / (r * r),
            };
        }
    }

    /// The board of actuator `a` (ring order among the actuators).
    pub fn board(&self, a: usize) -> Board {
        self.actuators[a].board
    }

    /// Actuator commands (ring order, board side) → the joint command that maps onto them
    /// ([`ActuationMap::actuator_commands`] inverted): q = q_m / r, τ = r τ_m, kp = r² kp_m; a
    /// knee's q_jp = q_jd = q_knee / 2, τ_jd = 2 τ_knee, kp_jd = 4 kp_knee (kd alike).
    pub fn joint_command(&self, act: &[ActuatorCommand], out: &mut JointCommand) {
        for (a, c) in self.actuators.iter().zip(act) {
            let r = a.ratio;
            let (q, qd, tau, kp, kd) = (c.q / r, c.qd / r, c.tau * r, c.kp * r * r, c.kd * r * r);
            let mut set = |j: usize, s: f64, g: f64| {
                out.q[j] = q * s;
                out.qd[j] = qd * s;
                out.tau[j] = tau / s;
                out.kp[j] = kp * g;
                out.kd[j] = kd * g;
            };
            match a.board {
                Board::Joint(j) => set(j, 1.0, 1.0),
                Board::RollingKnee(p, d) => {
                    set(d, 0.5, 4.0);
                    set(p, 0.5, 4.0);
                }
                _ => {}
            }
        }
    }

    /// Joints (model order) → what each actuator measures, ring order (the board's view, used
    /// by the software SubDevices): q_knee = q_jp + q_jd, q̇ alike, τ_knee = τ_jd / 2; then the
    /// transmission (q_m = r q, τ_m = τ / r).
    pub fn actuator_state(&self, js: &JointState, out: &mut [ActuatorState]) {
        for (a, o) in self.actuators.iter().zip(out.iter_mut()) {
            let (q, qd, tau) = match a.board {
                Board::Joint(j) => (js.q[j], js.qd[j], js.tau[j]),
                Board::RollingKnee(p, d) => {
                    (js.q[p] + js.q[d], js.qd[p] + js.qd[d], js.tau[d] / 2.0)
                }
                _ => (0.0, 0.0, 0.0),
            };
            let r = a.ratio;
            *o = ActuatorState {
                q: q * r,
                qd: qd * r,
                tau: tau / r,
            };
        }
    }

    /// Actuator torques (ring order, board side) → joint torques (model order): τ = r τ_m; a
    /// knee's goes to its distal joint doubled (τ_jd = 2 τ_knee), the proximal one is passive.
    pub fn joint_torques(&self, tau_act: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        for (a, t) in self.actuators.iter().zip(tau_act) {
            let t = t * a.ratio;
            match a.board {
                Board::Joint(j) => out[j] = t,
                Board::RollingKnee(_, d) => out[d] = 2.0 * t,
                _ => {}
            }
        }
    }

    /// Each actuator's limits on its own side, from the model's (URDF) joint limits: a knee's
    /// range, speed and effort are the sums of its two joints' (so 2× each, the firmware's
    /// values, docs/draco3.md, Model); a transmission scales them by r (effort by 1/r).
    pub fn limits(&self, model: &Model) -> Vec<JointLimits> {
        self.actuators
            .iter()
            .map(|a| {
                let l = match a.board {
                    Board::Joint(j) => model.limits[j],
                    Board::RollingKnee(p, d) => {
                        let (lp, ld) = (model.limits[p], model.limits[d]);
                        JointLimits {
                            lower: lp.lower + ld.lower,
                            upper: lp.upper + ld.upper,
                            effort: ld.effort * 2.0,
                            velocity: lp.velocity + ld.velocity,
                        }
                    }
                    _ => unreachable!("actuators only"),
                };
                let r = a.ratio;
                let (lo, hi) = if r > 0.0 {
                    (l.lower * r, l.upper * r)
                } else {
                    (l.upper * r, l.lower * r)
                };
                JointLimits {
                    lower: lo,
                    upper: hi,
                    effort: l.effort / r.abs(),
                    velocity: l.velocity * r.abs(),
                }
            })
            .collect()
    }
}
