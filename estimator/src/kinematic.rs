//! The paper's kinematic estimator (Bang et al. 2023 §3.2; PnC `DracoStateEstimator`):
//!
//! 1. base orientation and angular velocity from the IMU ([`crate::legs`]);
//! 2. base position `p_b = o - R_wb r_f(q)` from the stance sole's kinematics, with the offset
//!    `o` moved on a stance switch so the position stays continuous (world origin = the first
//!    stance sole);
//! 3. base velocity from the stance sole being still: `ṗ_b = -(ω x R r_f + R J_f q̇)`;
//! 4. CoM and DCM with the lab's filters ([`crate::com`]).
//!
//! The stance switches to the other sole when the anchoring one leaves contact
//! ([`crate::contact`]) and the other is in contact, or when [`KinematicEstimator::set_stance`]
//! asks.

use crate::com::ComDcm;
use crate::config::EstimatorConfig;
use crate::contact::ContactDetector;
use crate::legs::LegKinematics;
use crate::orientation::Complementary;
use crate::{Estimate, SensorSample, Stance};
use model::Model;
use nalgebra::Vector3;

/// The estimator and its workspace.
pub struct KinematicEstimator {
    /// Leg kinematics relative to the base.
    pub legs: LegKinematics,
    cfg: EstimatorConfig,
    /// Contact detection.
    pub detector: ContactDetector,
    com: ComDcm,
    attitude: Complementary,
    offset: Vector3<f64>,
    started: bool,
    pending_stance: Option<Stance>,
    /// Latest estimate.
    pub est: Estimate,
}

/// The base orientation a sample gives with the configured source.
pub(crate) fn base_orientation(
    legs: &LegKinematics,
    attitude: &mut Complementary,
    cfg: &EstimatorConfig,
    s: &SensorSample,
) -> nalgebra::UnitQuaternion<f64> {
    let imu = LegKinematics::imu_attitude(s);
    let r_w_imu = match cfg.orientation {
        crate::config::OrientationSource::Imu => imu,
        crate::config::OrientationSource::Complementary => attitude.update(
            Vector3::from(s.imu_gyro),
            Vector3::from(s.imu_accel),
            cfg.dt,
            &imu,
        ),
    };
    legs.base_from_imu(&r_w_imu)
}

impl KinematicEstimator {
    /// For the floating-base `model`.
    pub fn new(model: Model, cfg: EstimatorConfig) -> Result<Self, String> {
        let est = Estimate::new(&model);
        let com = ComDcm::new(
            &model,
            cfg.dt,
            cfg.com_vel_time_constant,
            cfg.dcm_vel_alpha,
            cfg.gravity,
        );
        Ok(KinematicEstimator {
            legs: LegKinematics::new(model)?,
            detector: ContactDetector::new(cfg.contact),
            com,
            attitude: Complementary::new(cfg.complementary, cfg.gravity),
            cfg,
            offset: Vector3::zeros(),
            started: false,
            pending_stance: None,
            est,
        })
    }

    /// Chooses the anchoring foot (the controller or the contact logic calls this).
    pub fn set_stance(&mut self, stance: Stance) {
        self.pending_stance = Some(stance);
    }

    /// One update with a sensor sample.
    pub fn update(&mut self, s: &SensorSample) -> &Estimate {
        let r_wb = base_orientation(&self.legs, &mut self.attitude, &self.cfg, s);
        self.legs.update(s, r_wb);
        let cur = self.est.stance as usize;
        let soles = [self.legs.sole_placement(0), self.legs.sole_placement(1)];
        let heights = self.detector.corner_heights(&soles);
        self.est.touching = self.detector.update(s.foot_force_z, heights);
        self.est.contact = self.detector.loaded;
        self.est.kinematic_touch = self.detector.kinematic_touch;
        let other = 1 - cur;
        let want = match self.pending_stance.take() {
            Some(st) => st as usize,
            None if !self.detector.anchorable(cur) && self.detector.anchorable(other) => other,
            None => cur,
        };
        if !self.started {
            self.offset = Vector3::zeros();
            self.started = true;
        } else if want != cur {
            self.offset += soles[want].translation - soles[cur].translation;
        }
        self.est.stance = if want == 0 {
            Stance::Left
        } else {
            Stance::Right
        };
        let p_b = self.offset - soles[want].translation;
        let v_b = -self.legs.sole_velocity(want);
        self.est.set_base(&self.legs, p_b, v_b, s.qd);
        let e = &mut self.est;
        let [c, cv, x, xd] = self.com.update(&self.legs.model, &e.q, &e.v, e.dcm_vel);
        (e.com, e.com_vel, e.dcm, e.dcm_vel) = (c, cv, x, xd);
        &self.est
    }
}
