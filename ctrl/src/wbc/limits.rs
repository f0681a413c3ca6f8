//! The torque and acceleration limits of a tick (Bang et al. 2023 eq. 1e, 1f; docs/ihwbc.md,
//! "Limits"), enforced by certification: the condensed solution stands when it already respects
//! every limit (a constraint the optimum satisfies does not move it); otherwise the QP is solved
//! again in the bounded form with the limit rows.
//!
//! The actuator's torque is the feed-forward torque plus its joint impedance's feedback
//! `kp (q_des - q) + kd (q̇_des - q̇)`, and the limit applies to the sum. Through the
//! integrator's next step (`integrator.rs`) the feedback is affine in the joint's `q̈`:
//! `f = f₀ + (kp dt² + kd dt) q̈` with `f₀` the feedback at `q̈ = 0`, so the torque row of
//! actuator `k` is `|Φ_k x + τ₀,k + f₀,k + c_k q̈_k| <= τ_max,k - kp_k |q̇_k| τ_lat`: the
//! actuator computes its feedback on its own encoder, which runs ahead of the estimate by the
//! loop's latency `τ_lat`, and the bound keeps that much of the feedback's error free.

use super::{active_contacts, Wbc};
use crate::ihwbc::{QpBounds, WbcError};
use crate::integrator::JointIntegrator;
use crate::limits::LimitsConfig;
use crate::limits::{actuated_joints, viable_acceleration, AccelerationBounds, ActuatedJoint};
use model::Model;
use nalgebra::{DMatrix, DVector};

/// Relative slack under which a solution counts as inside a limit.
const CERTIFY_TOL: f64 = 1e-9;
/// Relative distance under which a limit counts as active.
const ACTIVE_TOL: f64 = 1e-6;

/// What the limits did at the last tick.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LimitActivity {
    /// The condensed solution broke a limit and the bounded form was solved.
    pub bounded: bool,
    /// The torque and acceleration rows together had no solution; the acceleration rows were
    /// dropped (the actuators' torque cannot be exceeded; a joint's range can).
    pub accel_dropped: bool,
    /// The bounded form had no solution (the condensed one was kept, the actuators clamp).
    pub infeasible: bool,
    /// Largest predicted actuator torque (feed-forward plus impedance feedback) over its
    /// effort limit (not scaled by `torque_fraction`).
    pub tau_ratio_max: f64,
    /// Actuators at their torque bound.
    pub torque_active: u32,
    /// Joints at an acceleration bound.
    pub accel_active: u32,
}

/// Limit rows and their preallocated buffers.
pub(super) struct LimitRows {
    config: LimitsConfig,
    joints: Vec<ActuatedJoint>,
    accel: Vec<AccelerationBounds>,
    phi_qdd: DMatrix<f64>,
    phi_f: DMatrix<f64>,
    tau0: DVector<f64>,
    /// Joint impedance gains (kp, kd) per actuated joint.
    gains: Vec<(f64, f64)>,
    /// Predicted feedback `f₀` and its slope `c` on q̈, per actuated joint.
    feedback: Vec<(f64, f64)>,
    /// Each torque bound `τ_max - kp |q̇| τ_lat` of the tick (module doc).
    tau_bound: Vec<f64>,
    g_qdd: DMatrix<f64>,
    g_f: DMatrix<f64>,
    h: Vec<f64>,
}

impl LimitRows {
    /// Rows for the actuated joints `joints` (model joint indices, torque-solver order).
    pub(super) fn new(
        model: &Model,
        joints: &[usize],
        config: &LimitsConfig,
        gains: impl Fn(&str) -> (f64, f64),
    ) -> Self {
        let joints = actuated_joints(model, joints, config);
        let gains: Vec<_> = joints
            .iter()
            .map(|j| gains(&model.joint_names[j.joint]))
            .collect();
        let na = joints.len();
        let rows = 2 * na * (config.torque as usize + config.joint as usize);
        let nf = 6 * crate::ihwbc::MAX_CONTACTS;
        LimitRows {
            config: *config,
            accel: vec![
                AccelerationBounds {
                    lower: -config.qdd_max,
                    upper: config.qdd_max
                };
                na
            ],
            joints,
            phi_qdd: DMatrix::zeros(na, model.nv),
            phi_f: DMatrix::zeros(na, nf),
            tau0: DVector::zeros(na),
            feedback: vec![(0.0, 0.0); na],
            tau_bound: vec![0.0; na],
            gains,
            g_qdd: DMatrix::zeros(rows, model.nv),
            g_f: DMatrix::zeros(rows, nf),
            h: vec![0.0; rows],
        }
    }

    /// Number of limit rows.
    pub(super) fn rows(&self) -> usize {
        self.h.len()
    }

    /// The limits of each actuated joint.
    pub(super) fn joints(&self) -> &[ActuatedJoint] {
        &self.joints
    }

    /// Predicted actuator torques of the last tick per actuated joint (module doc).
    pub(super) fn actuator_torques<'a>(
        &'a self,
        tau: &'a [f64],
        qdd: &'a [f64],
    ) -> impl Iterator<Item = f64> + 'a {
        (0..self.joints.len()).map(move |k| self.actuator_torque(k, tau, qdd))
    }

    /// The rows of the last bounded solve, `G_q̈ q̈ + G_F F >= h` (F: 6 columns per active
    /// contact, then unused columns).
    pub(super) fn last_rows(&self) -> QpBounds<'_> {
        QpBounds {
            g_qdd: &self.g_qdd,
            g_f: &self.g_f,
            h: &self.h,
        }
    }

    /// Viability bounds of every joint at `(q, v)` (model joint order).
    fn update_accel(&mut self, q: &[f64], v: &[f64], dt: f64) {
        let c = &self.config;
        for (b, j) in self.accel.iter_mut().zip(&self.joints) {
            *b = viable_acceleration(j, q[j.joint], v[j.joint], dt, c.qdd_max, c.qdd_brake);
        }
    }

    /// The impedance feedback `f₀ + c q̈` each actuator will add, from the integrator's next
    /// set-points at `q̈ = 0` (`integrator.rs`) and the estimate `(q, v)`.
    fn update_feedback(&mut self, it: &JointIntegrator, q: &[f64], v: &[f64], dt: f64) {
        let latency = self.config.latency_s;
        for (k, j) in self.joints.iter().enumerate() {
            let i = j.joint;
            let (kp, kd) = self.gains[k];
            let (pos0, vel0) = it.unforced_step(i, q[i], v[i]);
            self.feedback[k] = (
                kp * (pos0 - q[i]) + kd * (vel0 - v[i]),
                kp * dt * dt + kd * dt,
            );
            // the feedback's error when the actuator's encoder is τ_lat ahead, kept free (never
            // more than half the bound)
            self.tau_bound[k] = (j.tau_max - kp * v[i].abs() * latency).max(0.5 * j.tau_max);
        }
    }

    /// Whether `tau` (model joint order) or `qdd` (joint part) breaks a limit.
    fn violated(&self, tau: &[f64], qdd: &[f64]) -> bool {
        let tol = |b: f64| CERTIFY_TOL * (1.0 + b.abs());
        self.joints
            .iter()
            .zip(&self.accel)
            .enumerate()
            .any(|(k, (j, a))| {
                let t = self.actuator_torque(k, tau, qdd);
                let x = qdd[j.joint];
                let b = self.tau_bound[k];
                (self.config.torque && t.abs() > b + tol(b))
                    || (self.config.joint
                        && (x < a.lower - tol(a.lower) || x > a.upper + tol(a.upper)))
            })
    }

    /// Predicted actuator torque `τ + f₀ + c q̈` of actuated joint `k`.
    fn actuator_torque(&self, k: usize, tau: &[f64], qdd: &[f64]) -> f64 {
        let j = self.joints[k].joint;
        let (f0, slope) = self.feedback[k];
        tau[j] + f0 + slope * qdd[j]
    }

    /// Largest `|actuator torque| / effort limit` (module doc).
    fn tau_ratio_max(&self, tau: &[f64], qdd: &[f64]) -> f64 {
        let fraction = self.config.torque_fraction;
        (0..self.joints.len())
            .map(|k| self.actuator_torque(k, tau, qdd).abs() * fraction / self.joints[k].tau_max)
            .fold(0.0, f64::max)
    }

    /// Turns the acceleration rows into `0 >= -1` (kept in place, never binding).
    fn drop_accel_rows(&mut self) {
        let first = if self.config.torque {
            2 * self.joints.len()
        } else {
            0
        };
        for r in first..self.h.len() {
            self.g_qdd.row_mut(r).fill(0.0);
            self.h[r] = -1.0;
        }
    }

    /// Fills the rows from the affine torque map (`phi_*`, `tau0`) and the acceleration bounds;
    /// torque rows are in units of each actuator's bound.
    fn fill(&mut self, v_offset: usize) {
        if !self.config.torque {
            self.g_qdd.fill(0.0);
            self.g_f.fill(0.0);
        } else if self.config.joint {
            let na = self.joints.len();
            self.g_qdd.rows_mut(2 * na, 2 * na).fill(0.0);
            self.g_f.rows_mut(2 * na, 2 * na).fill(0.0);
        }
        let mut r = 0;
        if self.config.torque {
            // rows 2k and 2k + 1: ±(Φ_k x + c_k q̈_k) / τ_max,k, written column by column
            let na = self.joints.len();
            let rows = |g: &mut DMatrix<f64>, phi: &DMatrix<f64>, joints: &[ActuatedJoint]| {
                for c in 0..g.ncols() {
                    for (k, j) in joints.iter().enumerate() {
                        let x = phi[(k, c)] / j.tau_max;
                        g[(2 * k, c)] = x;
                        g[(2 * k + 1, c)] = -x;
                    }
                }
            };
            rows(&mut self.g_qdd, &self.phi_qdd, &self.joints);
            rows(&mut self.g_f, &self.phi_f, &self.joints);
            for (k, j) in self.joints.iter().enumerate() {
                let (f0, slope) = self.feedback[k];
                self.g_qdd[(2 * k, v_offset + j.joint)] += slope / j.tau_max;
                self.g_qdd[(2 * k + 1, v_offset + j.joint)] -= slope / j.tau_max;
                // ±(Φx + c q̈) >= -b ∓ (τ₀ + f₀), b the tick's bound
                let b = self.tau_bound[k];
                self.h[2 * k] = (-b - (self.tau0[k] + f0)) / j.tau_max;
                self.h[2 * k + 1] = (-b + (self.tau0[k] + f0)) / j.tau_max;
            }
            r = 2 * na;
        }
        if self.config.joint {
            for (j, a) in self.joints.iter().zip(&self.accel) {
                self.g_qdd[(r, v_offset + j.joint)] = 1.0;
                self.h[r] = a.lower;
                self.g_qdd[(r + 1, v_offset + j.joint)] = -1.0;
                self.h[r + 1] = -a.upper;
                r += 2;
            }
        }
    }

    /// How many limits `tau`, `qdd` (model joint order) sit on.
    fn activity(&self, tau: &[f64], qdd: &[f64]) -> (u32, u32) {
        let mut torque = 0;
        let mut accel = 0;
        for (k, (j, a)) in self.joints.iter().zip(&self.accel).enumerate() {
            let t = self.actuator_torque(k, tau, qdd);
            if self.config.torque && t.abs() >= self.tau_bound[k] * (1.0 - ACTIVE_TOL) {
                torque += 1;
            }
            let x = qdd[j.joint];
            let near = |b: f64| (x - b).abs() <= ACTIVE_TOL * (1.0 + b.abs());
            if self.config.joint && (near(a.lower) || near(a.upper)) {
                accel += 1;
            }
        }
        (torque, accel)
    }
}

impl Wbc {
    /// Certifies the tick's solution against the limits and re-solves in the bounded form when
    /// one is broken (module doc).
    pub(super) fn enforce_limits(&mut self) -> Result<(), WbcError> {
        let ov = self.model.v_offset();
        let nj = self.model.njoints();
        self.update_limit_rows();
        let qdd = &self.out.qdd.as_slice()[ov..ov + nj];
        self.out.limit.tau_ratio_max = self.limits.tau_ratio_max(&self.out.tau, qdd);
        if !self.limits.violated(&self.out.tau, qdd) {
            self.limits_bound = false;
            return Ok(());
        }
        if !self.solve_within_limits()? {
            self.keep_unlimited();
        }
        Ok(())
    }

    /// The tick's bounds (viable accelerations, the impedance feedback), with the activity
    /// report cleared.
    pub(super) fn update_limit_rows(&mut self) {
        self.limits
            .update_accel(&self.state_q, &self.state_v, self.config.dt);
        self.limits.update_feedback(
            &self.integrator,
            &self.state_q,
            &self.state_v,
            self.config.dt,
        );
        self.out.limit = Default::default();
    }

    /// The QP in the bounded form with the tick's limit rows (built here), its solution and
    /// torques into the output; without the acceleration rows when both families together have
    /// no solution. Returns whether a solution was found; the QP must have been solved or
    /// prepared at this tick, the torque solver prepared and the bounds updated
    /// ([`Wbc::update_limit_rows`]).
    pub(super) fn solve_within_limits(&mut self) -> Result<bool, WbcError> {
        self.out.limit.bounded = true;
        let (set, n) = super::contact_set(self.in_contact);
        let jcs = [&self.jc[set[0]], &self.jc[set[1]]];
        let ov = self.model.v_offset();
        let nj = self.model.njoints();
        let lim = &mut self.limits;
        self.torque.affine(
            &self.data.m,
            &self.data.nle,
            &jcs[..n],
            &mut lim.phi_qdd,
            &mut lim.phi_f,
            &mut lim.tau0,
        );
        lim.fill(ov);
        let active = active_contacts(&self.contacts, &self.jc, self.config.qp.lambda_rf, set);
        let bounds = QpBounds {
            g_qdd: &lim.g_qdd,
            g_f: &lim.g_f,
            h: &lim.h,
        };
        let mut solved = self.qp.solve_bounded(&active[..n], &bounds).is_ok();
        if !solved && lim.config.torque && lim.config.joint {
            lim.drop_accel_rows();
            self.out.limit.accel_dropped = true;
            let bounds = QpBounds {
                g_qdd: &lim.g_qdd,
                g_f: &lim.g_f,
                h: &lim.h,
            };
            solved = self.qp.solve_bounded(&active[..n], &bounds).is_ok();
        }
        if !solved {
            return Ok(false);
        }
        self.store_solution(set, n);
        let qdd = &self.out.qdd.as_slice()[ov..ov + nj];
        self.out.limit.tau_ratio_max = self.limits.tau_ratio_max(&self.out.tau, qdd);
        let (torque, accel) = self.limits.activity(&self.out.tau, qdd);
        self.out.limit.torque_active = torque;
        self.out.limit.accel_active = accel;
        self.limits_bound = torque + accel > 0;
        Ok(true)
    }

    /// The bounded form had no solution: the unlimited solution in the output stands (the
    /// actuators clamp), reported as `infeasible`.
    pub(super) fn keep_unlimited(&mut self) {
        let ov = self.model.v_offset();
        let nj = self.model.njoints();
        let qdd = &self.out.qdd.as_slice()[ov..ov + nj];
        self.out.limit.tau_ratio_max = self.limits.tau_ratio_max(&self.out.tau, qdd);
        self.out.limit.infeasible = true;
        self.limits_bound = false;
    }
}
