//! The paper's kinematic estimator (Bang et al. 2023 §3.2; PnC `DracoStateEstimator`):
//!
//! 1. base orientation `R_wb = R_w,imu R_b,imuᵀ` and angular velocity `ω = R_w,imu ω_imu`;
//! 2. base position `p_b = o - R_wb r_f(q)` from the stance sole's kinematics, with the offset
//!    `o` moved on a stance switch so the position stays continuous (world origin = the first
//!    stance sole);
//! 3. base velocity from the stance sole being still: `ṗ_b = -(ω x R r_f + R J_f q̇)`;
//! 4. CoM velocity through the exponential filter, DCM `ξ = c + ċ/ω₀` and its rate
//!    `ξ̇ ← 0.1 Δξ/dt + 0.9 ξ̇`.

use crate::filters::ExpFilter;
use crate::{Estimate, SensorSample, Stance};
use model::{
    center_of_mass, frame_jacobian, frame_placement, BaseKind, Data, Model, ReferenceFrame, Se3,
};
use nalgebra::{Matrix6xX, Quaternion, UnitQuaternion, Vector3};

/// Settings of the kinematic estimator.
#[derive(Clone, Debug)]
pub struct KinematicConfig {
    /// Period (s).
    pub dt: f64,
    /// CoM velocity filter time constant (s) (`base_com_vel_time_constant`).
    pub com_vel_time_constant: f64,
    /// DCM rate filter weight of the new finite difference (`dcm_vel_filter_alpha`).
    pub dcm_vel_alpha: f64,
    /// Sole force above which a foot is in contact (N).
    pub contact_threshold: f64,
    /// Gravity (m/s²).
    pub gravity: f64,
}

impl Default for KinematicConfig {
    fn default() -> Self {
        KinematicConfig {
            dt: 0.001,
            com_vel_time_constant: 0.2,
            dcm_vel_alpha: 0.1,
            contact_threshold: 30.0,
            gravity: 9.81,
        }
    }
}

/// The estimator and its workspace.
pub struct KinematicEstimator {
    model: Model,
    data: Data,
    cfg: KinematicConfig,
    b_m_imu: Se3,
    feet: [usize; 2],
    offset: Vector3<f64>,
    started: bool,
    com_vel: [ExpFilter; 3],
    prev_dcm: Option<Vector3<f64>>,
    pending_stance: Option<Stance>,
    jac: Matrix6xX<f64>,
    vq: Vec<f64>,
    /// Latest estimate.
    pub est: Estimate,
}

impl KinematicEstimator {
    /// For the floating-base `model`.
    pub fn new(model: Model, cfg: KinematicConfig) -> Result<Self, String> {
        if model.base != BaseKind::Floating {
            return Err("the estimator needs the floating-base model".into());
        }
        let f = |n: &str| model.frame_id(n).ok_or(format!("model lacks frame {n}"));
        let imu = f("torso_imu")?;
        let feet = [f("l_foot_contact")?, f("r_foot_contact")?];
        let fr = &model.frames[imu];
        if fr.body != 0 {
            return Err("torso_imu must be fixed to the base link".into());
        }
        let b_m_imu = fr.placement;
        let nv = model.nv;
        let com_vel = [0, 1, 2].map(|_| ExpFilter::new(cfg.dt, cfg.com_vel_time_constant, 1.0));
        Ok(KinematicEstimator {
            data: Data::new(&model),
            jac: Matrix6xX::zeros(nv),
            vq: vec![0.0; nv],
            est: Estimate {
                q: model.neutral(),
                v: vec![0.0; nv],
                base_lin_vel_world: [0.0; 3],
                base_ang_vel_world: [0.0; 3],
                com: [0.0; 3],
                com_vel: [0.0; 3],
                dcm: [0.0; 3],
                dcm_vel: [0.0; 3],
                stance: Stance::Left,
                contact: [false; 2],
            },
            model,
            cfg,
            b_m_imu,
            feet,
            offset: Vector3::zeros(),
            started: false,
            com_vel,
            prev_dcm: None,
            pending_stance: None,
        })
    }

    /// Chooses the anchoring foot (the controller or the contact logic calls this).
    pub fn set_stance(&mut self, stance: Stance) {
        self.pending_stance = Some(stance);
    }

    /// One update with a sensor sample.
    pub fn update(&mut self, s: &SensorSample) -> &Estimate {
        let nj = self.model.njoints();
        // 1. orientation
        let [w, x, y, z] = s.imu_quat;
        let r_w_imu = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z));
        let r_b_imu = UnitQuaternion::from_rotation_matrix(
            &nalgebra::Rotation3::from_matrix_unchecked(self.b_m_imu.rotation),
        );
        let r_wb = r_w_imu * r_b_imu.inverse();
        let omega_w = r_w_imu * Vector3::from(s.imu_gyro);
        let q = &mut self.est.q;
        q[..3].fill(0.0);
        let c = r_wb.quaternion().coords;
        q[3..7].copy_from_slice(c.as_slice());
        q[7..7 + nj].copy_from_slice(s.q);
        // 2. kinematics with the base at the origin
        let omega_b = r_wb.inverse() * omega_w;
        self.vq[..3].fill(0.0);
        self.vq[3..6].copy_from_slice(omega_b.as_slice());
        self.vq[6..6 + nj].copy_from_slice(s.qd);
        model::compute_joint_jacobians(&self.model, &mut self.data, q);
        // contacts and stance
        let th = self.cfg.contact_threshold;
        self.est.contact = [s.foot_force_z[0] > th, s.foot_force_z[1] > th];
        let cur = self.est.stance as usize;
        let other = 1 - cur;
        let want = match self.pending_stance.take() {
            Some(st) => st as usize,
            None if !self.est.contact[cur] && self.est.contact[other] => other,
            None => cur,
        };
        let p_old = frame_placement(&self.model, &self.data, self.feet[cur]).translation;
        if !self.started {
            // world origin at the first stance sole
            self.offset = Vector3::zeros();
            self.started = true;
        } else if want != cur {
            let p_new = frame_placement(&self.model, &self.data, self.feet[want]).translation;
            self.offset += p_new - p_old;
        }
        self.est.stance = if want == 0 {
            Stance::Left
        } else {
            Stance::Right
        };
        let st = self.feet[want];
        let r_f = frame_placement(&self.model, &self.data, st).translation;
        let p_b = self.offset - r_f;
        // 3. base velocity: the stance sole is still
        frame_jacobian(
            &self.model,
            &self.data,
            st,
            ReferenceFrame::LocalWorldAligned,
            &mut self.jac,
        );
        let mut vf = Vector3::zeros();
        for c in 3..self.model.nv {
            let x = self.vq[c];
            if x != 0.0 {
                vf += Vector3::new(self.jac[(0, c)], self.jac[(1, c)], self.jac[(2, c)]) * x;
            }
        }
        let v_b_world = -vf;
        q[..3].copy_from_slice(p_b.as_slice());
        let v_b_local = r_wb.inverse() * v_b_world;
        let v = &mut self.est.v;
        v[..3].copy_from_slice(v_b_local.as_slice());
        v[3..6].copy_from_slice(omega_b.as_slice());
        v[6..6 + nj].copy_from_slice(s.qd);
        self.est.base_lin_vel_world = v_b_world.into();
        self.est.base_ang_vel_world = omega_w.into();
        // 4. CoM, DCM
        let com = center_of_mass(&self.model, &mut self.data, q, v);
        let vcom = self.data.vcom;
        let cv = [
            self.com_vel[0].update(vcom.x),
            self.com_vel[1].update(vcom.y),
            self.com_vel[2].update(vcom.z),
        ];
        self.est.com = com.into();
        self.est.com_vel = cv;
        let w0 = (self.cfg.gravity / com.z.max(0.05)).sqrt();
        let dcm = com + Vector3::from(cv) / w0;
        let rate = match self.prev_dcm {
            Some(p) => {
                let a = self.cfg.dcm_vel_alpha;
                (dcm - p) / self.cfg.dt * a + Vector3::from(self.est.dcm_vel) * (1.0 - a)
            }
            None => Vector3::zeros(),
        };
        self.prev_dcm = Some(dcm);
        self.est.dcm = dcm.into();
        self.est.dcm_vel = rate.into();
        &self.est
    }
}
