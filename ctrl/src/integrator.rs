//! Joint command integration (PnC `JointIntegrator`, "IHMC's integration scheme"): the WBC's
//! joint accelerations become position and velocity set-points for the joints' impedance
//! controllers, with leaky integrators so the set-points never drift from the measured state.
//!
//! `v ← (1 - α_v) v + q̈ dt` (clamped to velocity limits);
//! `p ← (1 - α_p) p + α_p q + v dt` (clamped to `q ± max_pos_err` and the position limits);
//! `α = ω dt / (1 + ω dt)`, `ω = 2π f_cutoff`.

/// Joint integrator for `n` joints.
#[derive(Clone, Debug)]
pub struct JointIntegrator {
    /// Velocity set-points.
    pub vel: Vec<f64>,
    /// Position set-points.
    pub pos: Vec<f64>,
    alpha_v: f64,
    alpha_p: f64,
    /// Largest allowed distance of a set-point from the measured position (rad).
    pub max_pos_err: f64,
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
    /// Integrator with the cutoff frequencies (Hz) of the velocity and position leaks.
    pub fn new(
        dt: f64,
        vel_cutoff_hz: f64,
        pos_cutoff_hz: f64,
        max_pos_err: f64,
        pos_limits: Vec<(f64, f64)>,
        vel_limits: Vec<f64>,
    ) -> Self {
        let n = pos_limits.len();
        JointIntegrator {
            vel: vec![0.0; n],
            pos: vec![0.0; n],
            alpha_v: alpha(vel_cutoff_hz, dt),
            alpha_p: alpha(pos_cutoff_hz, dt),
            max_pos_err,
            pos_limits,
            vel_limits,
            dt,
        }
    }

    /// The leak factors `(1 - α_p, 1 - α_v)` of one step.
    pub fn leaks(&self) -> (f64, f64) {
        (1.0 - self.alpha_p, 1.0 - self.alpha_v)
    }

    /// Starts from the measured state.
    pub fn reset(&mut self, q: &[f64], qd: &[f64]) {
        self.pos.copy_from_slice(q);
        self.vel.copy_from_slice(qd);
    }

    /// One step with commanded accelerations `qdd` and measured positions `q`.
    pub fn step(&mut self, qdd: &[f64], q: &[f64]) {
        for i in 0..self.pos.len() {
            let vmax = self.vel_limits[i];
            self.vel[i] =
                ((1.0 - self.alpha_v) * self.vel[i] + qdd[i] * self.dt).clamp(-vmax, vmax);
            let p =
                (1.0 - self.alpha_p) * self.pos[i] + self.alpha_p * q[i] + self.vel[i] * self.dt;
            let (lo, hi) = self.pos_limits[i];
            self.pos[i] = p
                .clamp(q[i] - self.max_pos_err, q[i] + self.max_pos_err)
                .clamp(lo, hi);
        }
    }
}
