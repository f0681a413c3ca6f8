//! Base orientation: the IMU's attitude output, or a complementary filter of the gyro and the
//! accelerometer (Mahony et al. 2008, the explicit complementary filter without magnetometer:
//! `Ṙ = R [ω_gyro + k_p e]×`, `e = â × v̂`, `â` the measured specific-force direction and `v̂` the
//! predicted gravity direction, both in the IMU frame; yaw follows the gyro alone).

use crate::config::{ComplementaryConfig, EstimatorConfig, OrientationSource};
use crate::legs::LegKinematics;
use crate::SensorSample;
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

/// The base orientation a sample gives with the configured source.
pub fn base_orientation(
    legs: &LegKinematics,
    attitude: &mut Complementary,
    cfg: &EstimatorConfig,
    s: &SensorSample,
) -> nalgebra::UnitQuaternion<f64> {
    let imu = LegKinematics::imu_attitude(s);
    let r_w_imu = match cfg.orientation {
        OrientationSource::Imu => imu,
        OrientationSource::Complementary => attitude.update(
            Vector3::from(s.imu_gyro),
            Vector3::from(s.imu_accel),
            cfg.dt,
            &imu,
        ),
    };
    legs.base_from_imu(&r_w_imu)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tilt_error_decays_and_yaw_follows_the_gyro() {
        let mut f = Complementary::new(ComplementaryConfig::default(), 9.81);
        // start 0.1 rad off in roll; the robot is still and level, turning at 0.2 rad/s
        let wrong = UnitQuaternion::from_euler_angles(0.1, 0.0, 0.0);
        let mut r = wrong;
        for _ in 0..20_000 {
            // specific force of a level, still IMU: +g along z of the IMU frame
            r = f.update(
                Vector3::new(0.0, 0.0, 0.2),
                Vector3::new(0.0, 0.0, 9.81),
                0.001,
                &wrong,
            );
        }
        let (roll, pitch, yaw) = r.euler_angles();
        assert!(
            roll.abs() < 1e-3 && pitch.abs() < 1e-3,
            "tilt {roll} {pitch}"
        );
        let want = (0.2f64 * 20.0 + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        assert!((yaw - want).abs() < 0.02, "yaw {yaw} vs {want}");
    }
}
