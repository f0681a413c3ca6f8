//! The stages both estimators share around their own base-position logic: base orientation
//! ([`crate::orientation`]), leg kinematics relative to the base ([`crate::legs`]), contact
//! detection ([`crate::contact`]) before it, and the CoM/DCM stage ([`crate::com`]) after it.

use crate::alignment::{Alignment, ImuAlignment};
use crate::com::ComDcm;
use crate::config::EstimatorConfig;
use crate::contact::ContactDetector;
use crate::legs::LegKinematics;
use crate::orientation::{base_orientation, Complementary};
use crate::{Estimate, SensorSample};
use model::{Model, Se3};
use nalgebra::Vector3;

/// Shared stages and their state.
pub struct Front {
    /// Leg kinematics relative to the base.
    pub legs: LegKinematics,
    /// Contact detection.
    pub detector: ContactDetector,
    com: ComDcm,
    attitude: Complementary,
    alignment: ImuAlignment,
    /// The robot's weight (N), against which the soles' load says it stands.
    weight: f64,
}

impl Front {
    /// For the floating-base `model` with `cfg`.
    pub fn new(model: Model, cfg: &EstimatorConfig) -> Result<Self, crate::EstimatorError> {
        let weight = cfg.gravity * model.bodies.iter().map(|b| b.inertia.mass).sum::<f64>();
        Ok(Front {
            com: ComDcm::new(
                &model,
                cfg.dt,
                cfg.com_vel_time_constant,
                cfg.dcm_vel_alpha,
                cfg.gravity,
            ),
            legs: LegKinematics::new(model)?,
            detector: ContactDetector::new(cfg.contact, cfg.dt),
            attitude: Complementary::new(cfg.complementary, cfg.gravity),
            alignment: ImuAlignment::new(cfg.imu_alignment, cfg.dt),
            weight,
        })
    }

    /// Orientation, leg kinematics and contacts of one sample (into `est`'s contact fields);
    /// returns the soles relative to the base, world-aligned.
    pub fn sense(
        &mut self,
        cfg: &EstimatorConfig,
        s: &SensorSample,
        est: &mut Estimate,
    ) -> [Se3; 2] {
        let r_wb = base_orientation(&self.legs, &mut self.attitude, cfg, s);
        self.legs.update(s, r_wb);
        let soles = [self.legs.sole_placement(0), self.legs.sole_placement(1)];
        let heights = self.detector.corner_heights(&soles);
        est.touching = self.detector.update(s.foot_force_z, heights);
        est.contact = self.detector.loaded;
        est.kinematic_touch = self.detector.kinematic_touch;
        self.align(s, &soles);
        soles
    }

    /// The IMU alignment's outcome so far.
    pub fn alignment(&self) -> Alignment {
        self.alignment.result
    }

    /// Feeds the IMU alignment the sample and its soles (relative to the base, world-aligned),
    /// while it is active; once it has measured, the next samples' orientation comes from the
    /// corrected mounting.
    fn align(&mut self, s: &SensorSample, soles: &[Se3; 2]) {
        if !self.alignment.active() {
            return;
        }
        let (soles, u_imu) = self.legs.up_in_base(soles);
        let [f_l, f_r] = s.foot_force_z;
        let both = self.detector.loaded[0] && self.detector.loaded[1];
        let share = (f_l + f_r) / self.weight;
        let gyro = Vector3::from(s.imu_gyro);
        if let Some(c) = self.alignment.update(&soles, &u_imu, both, share, &gyro) {
            self.legs.correct_imu_mounting(&c);
        }
    }

    /// Completes `est` from the base position `p_b` and world velocity `v_b`: the full state,
    /// then CoM and DCM.
    pub fn finish(&mut self, est: &mut Estimate, p_b: Vector3<f64>, v_b: Vector3<f64>, qd: &[f64]) {
        est.set_base(&self.legs, p_b, v_b, qd);
        let [c, cv, x, xd] = self
            .com
            .update(&self.legs.model, &est.q, &est.v, est.dcm_vel);
        (est.com, est.com_vel, est.dcm, est.dcm_vel) = (c, cv, x, xd);
    }
}
