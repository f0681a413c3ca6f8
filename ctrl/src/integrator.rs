//! Joint command integration (PnC `JointIntegrator`, "IHMC's integration scheme"): the WBC's
//! joint accelerations become position and velocity set-points for the joints' impedance
//! controllers, with leaky integrators so the set-points never drift from the measured state.
//!
//! `v ← (1 - α_v) v + α_v v̄ + q̈ dt` (clamped to velocity limits);
//! `p ← (1 - α_p) p + α_p q + v dt` (clamped to `q ± max_pos_err` and the position limits);
//! `α = ω dt / (1 + ω dt)`, `ω = 2π f_cutoff`.
//!
//! The velocity leaks toward `v̄`: zero in IHMC's and PnC's scheme ([`VelocityLeak::Zero`]), or
//! the measured velocity ([`VelocityLeak::Measured`], our default; docs/ihwbc.md, "Joint
//! set-points"). Leaking to zero turns the joint's `kd` into damping of all motion and leaves the
//! position set-point behind a fast joint, so the impedance pulls a swinging leg back.

/// What the velocity set-point leaks toward (module doc).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VelocityLeak {
    /// Toward zero (IHMC, PnC).
    Zero,
    /// Toward the measured joint velocity.
    Measured,
}

/// Joint integrator for `n` joints.
#[derive(Clone, Debug)]
pub struct JointIntegrator {
    /// Velocity set-points.
    pub vel: Vec<f64>,
    /// Position set-points.
    pub pos: Vec<f64>,
    alpha_v: f64,
    alpha_p: f64,
    leak: VelocityLeak,
    /// Per joint, the largest allowed distance of its set-point from the measured position
    /// (rad).
    pub max_pos_err: Vec<f64>,
    /// Position limits.
    pub pos_limits: Vec<(f64, f64)>,
    /// Velocity limits.
    pub vel_limits: Vec<f64>,
    dt: f64,
}

fn alpha(cutoff_hz: f64, dt: f64) -> f64 {
    let w = 2.0 * std::f64::consts::PI * cutoff_hz;
    w * dt / (1.0 + w * dt)
}

impl JointIntegrator {
    /// Integrator with the cutoff frequencies (Hz) of the velocity and position leaks, what
    /// the velocity leaks toward, and per joint the set-point's largest distance from the
    /// measured position and the position and velocity limits.
    pub fn new(
        dt: f64,
        vel_cutoff_hz: f64,
        pos_cutoff_hz: f64,
        leak: VelocityLeak,
        max_pos_err: Vec<f64>,
        pos_limits: Vec<(f64, f64)>,
        vel_limits: Vec<f64>,
    ) -> Self {
        let n = pos_limits.len();
        assert_eq!(max_pos_err.len(), n, "one max_pos_err per joint");
        JointIntegrator {
            vel: vec![0.0; n],
            pos: vec![0.0; n],
            alpha_v: alpha(vel_cutoff_hz, dt),
            alpha_p: alpha(pos_cutoff_hz, dt),
            leak,
            max_pos_err,
            pos_limits,
            vel_limits,
            dt,
        }
    }

    /// Starts from the measured state.
    pub fn reset(&mut self, q: &[f64], qd: &[f64]) {
        self.pos.copy_from_slice(q);
        self.vel.copy_from_slice(qd);
    }

    /// The set-points `(p, v)` of joint `i` after one step at `q̈ = 0` from the measured
    /// `(q, qd)`, before the clamps; a step with `q̈` adds `q̈ dt` to `v` and `q̈ dt²` to `p`.
    pub fn unforced_step(&self, i: usize, q: f64, qd: f64) -> (f64, f64) {
        let v = self.leaked_velocity(i, qd);
        (self.leaked_position(i, q, v), v)
    }

    /// `(1 - α_v) v + α_v v̄` for joint `i` at measured velocity `qd` (module doc).
    fn leaked_velocity(&self, i: usize, qd: f64) -> f64 {
        match self.leak {
            VelocityLeak::Zero => (1.0 - self.alpha_v) * self.vel[i],
            VelocityLeak::Measured => (1.0 - self.alpha_v) * self.vel[i] + self.alpha_v * qd,
        }
    }

    /// `(1 - α_p) p + α_p q + v dt` for joint `i` at measured position `q` (module doc).
    fn leaked_position(&self, i: usize, q: f64, v: f64) -> f64 {
        (1.0 - self.alpha_p) * self.pos[i] + self.alpha_p * q + v * self.dt
    }

    /// One step with commanded accelerations `qdd` and measured positions `q` and velocities
    /// `qd`.
    pub fn step(&mut self, qdd: &[f64], q: &[f64], qd: &[f64]) {
        for i in 0..self.pos.len() {
            let vmax = self.vel_limits[i];
            let v = (self.leaked_velocity(i, qd[i]) + qdd[i] * self.dt).clamp(-vmax, vmax);
            let p = self.leaked_position(i, q[i], v);
            let (lo, hi) = self.pos_limits[i];
            self.vel[i] = v;
            self.pos[i] = p
                .clamp(q[i] - self.max_pos_err[i], q[i] + self.max_pos_err[i])
                .clamp(lo, hi);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 1e-3;

    fn one_joint(leak: VelocityLeak) -> JointIntegrator {
        JointIntegrator::new(DT, 2.0, 0.5, leak, vec![0.2], vec![(-3.0, 3.0)], vec![20.0])
    }

    /// A joint moving at a constant 1 rad/s with no commanded acceleration, for 2 s (four time
    /// constants of the 2 Hz leak): the velocity set-point and the position set-point's lag.
    fn coast(leak: VelocityLeak) -> (f64, f64) {
        let mut it = one_joint(leak);
        let qd = 1.0;
        it.reset(&[0.0], &[qd]);
        let mut q = 0.0;
        for _ in 0..2000 {
            q += qd * DT;
            it.step(&[0.0], &[q], &[qd]);
        }
        (it.vel[0], q - it.pos[0])
    }

    #[test]
    fn each_joint_keeps_its_own_set_point_distance() {
        let mut it = JointIntegrator::new(
            DT,
            2.0,
            0.5,
            VelocityLeak::Measured,
            vec![0.2, 0.03],
            vec![(-3.0, 3.0); 2],
            vec![20.0; 2],
        );
        it.reset(&[0.0, 0.0], &[0.0, 0.0]);
        // both joints asked to accelerate while they stay where they are
        for _ in 0..1000 {
            it.step(&[50.0, 50.0], &[0.0, 0.0], &[0.0, 0.0]);
        }
        assert!((it.pos[0] - 0.2).abs() < 1e-12, "{}", it.pos[0]);
        assert!((it.pos[1] - 0.03).abs() < 1e-12, "{}", it.pos[1]);
    }

    #[test]
    fn a_measured_leak_keeps_the_set_point_with_a_coasting_joint() {
        let (v, lag) = coast(VelocityLeak::Measured);
        assert!((v - 1.0).abs() < 1e-12, "v_des {v}");
        // The position set-point is the next tick's: it leads the measurement by q̇ dt, once the
        // 0.5 Hz position leak has settled (to e^{-2π·0.5·2} ≈ 0.2 % of its start).
        assert!((lag + DT).abs() < 1e-5, "position lag {lag}");
    }

    #[test]
    fn a_zero_leak_lets_the_set_point_fall_behind_a_coasting_joint() {
        let (v, lag) = coast(VelocityLeak::Zero);
        // v decays as (1 - α_v)^k from 1 rad/s: e^{-2π·2·2} ≈ 1e-11 after 2 s.
        assert!(v.abs() < 1e-6, "v_des {v}");
        // The position set-point then trails by v̇ / ω_p at steady state: 1 / (2π·0.5) rad,
        // held inside max_pos_err (0.2 rad).
        assert!((lag - 0.2).abs() < 1e-9, "position lag {lag}");
    }

    #[test]
    fn a_step_adds_the_acceleration_to_the_unforced_step() {
        for leak in [VelocityLeak::Zero, VelocityLeak::Measured] {
            let mut it = one_joint(leak);
            it.reset(&[0.3], &[0.7]);
            let (p0, v0) = it.unforced_step(0, 0.31, 0.9);
            let qdd = 5.0;
            it.step(&[qdd], &[0.31], &[0.9]);
            assert!((it.vel[0] - (v0 + qdd * DT)).abs() < 1e-15);
            assert!((it.pos[0] - (p0 + qdd * DT * DT)).abs() < 1e-15);
        }
    }
}
