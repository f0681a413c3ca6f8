//! CoM, DCM and their filters as the lab computes them (PnC `DracoStateEstimator`, docs/draco3.md, Estimator):
//! the CoM velocity through the exponential filter, `ξ = c + ċ/ω₀` with `ω₀ = √(g/c_z)`, and
//! the DCM rate `ξ̇ ← α Δξ/dt + (1 − α) ξ̇`.

use crate::filters::ExpFilter;
use model::{center_of_mass, Data, Model};
use nalgebra::Vector3;

/// The CoM/DCM stage shared by the estimators (with its own model data, so the leg
/// kinematics' placements stay relative to the base).
pub struct ComDcm {
    data: Data,
    com_vel: [ExpFilter; 3],
    prev_dcm: Option<Vector3<f64>>,
    dt: f64,
    alpha: f64,
    gravity: f64,
}

impl ComDcm {
    /// For `model`, with the CoM-velocity time constant (s), the DCM-rate weight α, period and
    /// gravity.
    pub fn new(
        model: &Model,
        dt: f64,
        com_vel_time_constant: f64,
        dcm_vel_alpha: f64,
        gravity: f64,
    ) -> Self {
        ComDcm {
            data: Data::new(model),
            com_vel: [0, 1, 2].map(|_| ExpFilter::new(dt, com_vel_time_constant, 1.0)),
            prev_dcm: None,
            dt,
            alpha: dcm_vel_alpha,
            gravity,
        }
    }

    /// CoM, filtered CoM velocity, DCM and DCM rate at the estimated full state `(q, v)`.
    pub fn update(
        &mut self,
        model: &Model,
        q: &[f64],
        v: &[f64],
        prev_rate: [f64; 3],
    ) -> [[f64; 3]; 4] {
        let com = center_of_mass(model, &mut self.data, q, v);
        let vcom = self.data.vcom;
        let cv = Vector3::new(
            self.com_vel[0].update(vcom.x),
            self.com_vel[1].update(vcom.y),
            self.com_vel[2].update(vcom.z),
        );
        let w0 = (self.gravity / com.z.max(0.05)).sqrt();
        let dcm = com + cv / w0;
        let rate = match self.prev_dcm {
            Some(p) => {
                (dcm - p) / self.dt * self.alpha + Vector3::from(prev_rate) * (1.0 - self.alpha)
            }
            None => Vector3::zeros(),
        };
        self.prev_dcm = Some(dcm);
        [com.into(), cv.into(), dcm.into(), rate.into()]
    }
}
