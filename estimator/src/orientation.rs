//! Base orientation: the IMU's attitude output, or a complementary filter of the gyro and the
//! accelerometer (Mahony et al. 2008, the explicit complementary filter without magnetometer:
//! `Ṙ = R [ω_gyro + k_p e]×`, `e = â × v̂`, `â` the measured specific-force direction and `v̂` the
//! predicted gravity direction, both in the IMU frame; yaw follows the gyro alone).

use crate::config::ComplementaryConfig;
use nalgebra::{UnitQuaternion, Vector3};

/// The complementary filter's state.
#[derive(Clone, Debug)]
pub struct Complementary {
    cfg: ComplementaryConfig,
    gravity: f64,
    /// Estimated IMU attitude (world).
    pub r: Option<UnitQuaternion<f64>>,
}

impl Complementary {
    /// Starts from the first attitude it is given.
    pub fn new(cfg: ComplementaryConfig, gravity: f64) -> Self {
        Complementary {
            cfg,
            gravity,
            r: None,
        }
    }

    /// One step: gyro (rad/s) and specific force (m/s²) in the IMU frame over `dt`;
    /// `init` seeds the attitude on the first call.
    pub fn update(
        &mut self,
        gyro: Vector3<f64>,
        accel: Vector3<f64>,
        dt: f64,
        init: &UnitQuaternion<f64>,
    ) -> UnitQuaternion<f64> {
        let r = *self.r.get_or_insert(*init);
        let mut w = gyro;
        let n = accel.norm();
        if (n - self.gravity).abs() < self.cfg.accel_gate && n > 1e-6 {
            // predicted "up" in the IMU frame vs the measured specific force direction
            let v = r.inverse() * Vector3::z();
            w += self.cfg.kp * (accel / n).cross(&v);
        }
        let r = r * UnitQuaternion::from_scaled_axis(w * dt);
        self.r = Some(r);
        r
    }
}
