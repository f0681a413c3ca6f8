//! Linear Kalman filter of the floating base and the soles (the lab's successor estimator and
//! MIT Cheetah 3's, docs/draco3.md "Estimator"; Bloesch et al., "State estimation for
//! legged robots", RSS 2012, in its linear form with the orientation taken from the IMU):
//!
//! - state `x = [p_b, v_b, p_l, p_r]` (world, 12);
//! - prediction with the IMU's specific force as input, `a = R_w,imu f + g`:
//!   `p_b ← p_b + v_b dt + ½ a dt²`, `v_b ← v_b + a dt`, soles constant;
//! - measurements per sole in contact: `p_f − p_b = R r_f(q)` (leg kinematics) and
//!   `v_b = −(ω × R r_f + R J_f q̇)` (the sole is still);
//! - covariance switching: a sole in swing gets a large process noise and no measurement, so
//!   it is found again from kinematics at touchdown; in stance only a small slip noise.
//!
//! Fixed-size matrices: an update allocates nothing.

use crate::config::{EstimatorConfig, KfConfig};
use crate::front::Front;
use crate::{Estimate, SensorSample, Side};
use model::Model;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

type M12 = SMatrix<f64, 12, 12>;
type V12 = SVector<f64, 12>;

/// The filter.
pub struct KalmanEstimator {
    /// The shared stages (orientation, legs, contacts, CoM/DCM).
    pub front: Front,
    cfg: EstimatorConfig,
    /// State `[p_b, v_b, p_l, p_r]`.
    pub x: V12,
    /// Covariance.
    pub p: M12,
    started: bool,
    /// Latest estimate.
    pub est: Estimate,
}

impl KalmanEstimator {
    /// For the floating-base `model`.
    pub fn new(model: Model, cfg: EstimatorConfig) -> Result<Self, crate::EstimatorError> {
        Ok(KalmanEstimator {
            est: Estimate::new(&model),
            front: Front::new(model, &cfg)?,
            cfg,
            x: V12::zeros(),
            p: M12::identity() * 1e-4,
            started: false,
        })
    }

    fn predict(&mut self, a: &Vector3<f64>, contact: [bool; 2]) {
        let (dt, k) = (self.cfg.dt, self.cfg.kf);
        let mut f = M12::identity();
        f.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(Matrix3::identity() * dt));
        let v = self.x.fixed_rows::<3>(3).into_owned();
        let mut pb = self.x.fixed_rows_mut::<3>(0);
        pb += v * dt + a * (0.5 * dt * dt);
        let mut vb = self.x.fixed_rows_mut::<3>(3);
        vb += a * dt;
        self.p = f * self.p * f.transpose();
        let mut q = V12::zeros();
        let any = contact[0] || contact[1];
        for i in 0..3 {
            q[i] = k.base_pos_noise.powi(2) * dt;
            q[3 + i] = k.accel_noise.powi(2) * dt;
            for s in 0..2 {
                let n = if contact[s] || !any {
                    k.stance_foot_noise
                } else {
                    k.swing_foot_noise
                };
                q[6 + 3 * s + i] = n * n * dt;
            }
        }
        for i in 0..12 {
            self.p[(i, i)] += q[i];
        }
    }

    /// Sequential update with a 3-D measurement `z = H x + n`, `H` given by the rows
    /// `(col_a, sign_a)`, `(col_b, sign_b)` of identity blocks, noise variance `r`.
    fn correct(&mut self, z: &Vector3<f64>, blocks: &[(usize, f64)], r: f64) {
        let mut h = SMatrix::<f64, 3, 12>::zeros();
        for &(c, sgn) in blocks {
            h.fixed_view_mut::<3, 3>(0, c)
                .copy_from(&(Matrix3::identity() * sgn));
        }
        let s = h * self.p * h.transpose() + Matrix3::identity() * r;
        let Some(s_inv) = s.try_inverse() else {
            return;
        };
        let k = self.p * h.transpose() * s_inv;
        let y = z - h * self.x;
        self.x += k * y;
        // Joseph form keeps P symmetric and positive
        let ikh = M12::identity() - k * h;
        self.p = ikh * self.p * ikh.transpose() + k * (Matrix3::identity() * r) * k.transpose();
    }

    /// One update with a sensor sample.
    pub fn update(&mut self, s: &SensorSample) -> &Estimate {
        let kc: KfConfig = self.cfg.kf;
        let soles = self.front.sense(&self.cfg, s, &mut self.est);
        let r = [soles[0].translation, soles[1].translation];
        if !self.started {
            // world origin at the left sole, as the kinematic estimator
            let pb = -r[0];
            self.x.fixed_rows_mut::<3>(0).copy_from(&pb);
            self.x.fixed_rows_mut::<3>(6).copy_from(&(pb + r[0]));
            self.x.fixed_rows_mut::<3>(9).copy_from(&(pb + r[1]));
            self.started = true;
        }
        let contact = [0, 1].map(|k| self.front.detector.anchorable(k));
        // prediction with the IMU acceleration
        let legs = &self.front.legs;
        let r_w_imu = legs.r_wb * legs.imu_in_base();
        let a = r_w_imu * Vector3::from(s.imu_accel) - Vector3::new(0.0, 0.0, self.cfg.gravity);
        self.predict(&a, contact);
        // leg measurements: the soles in contact (both, weakly, when none is: on the gantry)
        let any = contact[0] || contact[1];
        let factor = if any { 1.0 } else { kc.no_contact_factor };
        for k in 0..2 {
            if any && !contact[k] {
                continue;
            }
            let rp = (kc.kin_pos_noise * factor).powi(2);
            self.correct(&r[k], &[(0, -1.0), (6 + 3 * k, 1.0)], rp);
            let v = -self.front.legs.sole_velocity(k);
            let rv = (kc.kin_vel_noise * factor).powi(2);
            self.correct(&v, &[(3, 1.0)], rv);
        }
        let cur = self.est.stance as usize;
        if !contact[cur] && contact[1 - cur] {
            self.est.stance = if cur == 0 { Side::Right } else { Side::Left };
        }
        let p_b = self.x.fixed_rows::<3>(0).into_owned();
        let v_b = self.x.fixed_rows::<3>(3).into_owned();
        self.front.finish(&mut self.est, p_b, v_b, s.qd);
        &self.est
    }
}
