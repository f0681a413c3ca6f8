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

use crate::config::EstimatorConfig;
use crate::front::Front;
use crate::{Estimate, SensorSample, Side};
use model::Model;
use nalgebra::Vector3;

/// The estimator and its workspace.
pub struct KinematicEstimator {
    /// The shared stages (orientation, legs, contacts, CoM/DCM).
    pub front: Front,
    cfg: EstimatorConfig,
    offset: Vector3<f64>,
    started: bool,
    pending_stance: Option<Side>,
    /// Latest estimate.
    pub est: Estimate,
}

impl KinematicEstimator {
    /// For the floating-base `model`.
    pub fn new(model: Model, cfg: EstimatorConfig) -> Result<Self, crate::EstimatorError> {
        Ok(KinematicEstimator {
            est: Estimate::new(&model),
            front: Front::new(model, &cfg)?,
            cfg,
            offset: Vector3::zeros(),
            started: false,
            pending_stance: None,
        })
    }

    /// Chooses the anchoring foot (the controller or the contact logic calls this).
    pub fn set_stance(&mut self, stance: Side) {
        self.pending_stance = Some(stance);
    }

    /// One update with a sensor sample.
    pub fn update(&mut self, s: &SensorSample) -> &Estimate {
        let soles = self.front.sense(&self.cfg, s, &mut self.est);
        let cur = self.est.stance as usize;
        let other = 1 - cur;
        let d = &self.front.detector;
        let want = match self.pending_stance.take() {
            Some(st) => st as usize,
            None if !d.anchorable(cur) && d.anchorable(other) => other,
            None => cur,
        };
        if !self.started {
            self.offset = Vector3::zeros();
            self.started = true;
        } else if want != cur {
            self.offset += soles[want].translation - soles[cur].translation;
        }
        self.est.stance = if want == 0 { Side::Left } else { Side::Right };
        let p_b = self.offset - soles[want].translation;
        let v_b = -self.front.legs.sole_velocity(want);
        self.front.finish(&mut self.est, p_b, v_b, s.qd);
        &self.est
    }
}
