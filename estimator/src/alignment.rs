//! IMU alignment (docs/draco3.md "IMU alignment"): the tilt of the IMU's mounting against the
//! URDF's, measured once while the robot stands still on both soles.
//!
//! With both soles flat on level ground, "up" in the base frame is the soles' normal
//! `u_kin = R_bs e_z`, from the joint encoders alone. The IMU gives it as
//! `u_imu = R̂_wbᵀ e_z`, with `R̂_wb = R_w,imu R_b,imuᵀ` the orientation the nominal mounting
//! implies. A mounting turned by `D` in the base frame (`R̂_wb = R_wb D`) makes
//! `u_imu = Dᵀ u_kin`, so `D` is the rotation taking `u_imu` onto `u_kin` — its tilt part;
//! yaw is not observable from gravity and is left alone. The corrected mounting is
//! `D R_b,imu`. The same measurement underlies the leveling step of strapdown initial
//! alignment (Titterton & Weston, "Strapdown Inertial Navigation Technology", 2nd ed.,
//! §10.3), with the legs as the level reference.

use nalgebra::{UnitQuaternion, Vector3};
use serde::Deserialize;

/// When and how far the alignment corrects (`[imu_alignment]` of `estimator.toml`).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AlignmentConfig {
    /// Whether the estimator aligns the IMU at all.
    pub enabled: bool,
    /// Standing time the measurement averages (s).
    pub duration: f64,
    /// Largest gyro rate a sample may show to count as standing still (rad/s).
    pub max_rate: f64,
    /// Largest tilt the alignment applies (rad): a larger one is a robot that does not stand
    /// on level ground, or an IMU that came loose, and is reported, not applied.
    pub max_tilt: f64,
    /// Largest angle between the two soles' normals (rad): soles that disagree by more stand
    /// on uneven ground or read a mis-zeroed joint, and are no level to align on.
    pub max_sole_disagreement: f64,
}

impl Default for AlignmentConfig {
    fn default() -> Self {
        AlignmentConfig {
            enabled: true,
            duration: 1.0,
            max_rate: 0.05,
            max_tilt: 0.05,
            max_sole_disagreement: 0.005,
        }
    }
}

/// What the alignment concluded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Alignment {
    /// Still measuring (or disabled).
    Pending,
    /// The mounting's tilt `D` (base frame), applied.
    Applied(UnitQuaternion<f64>),
    /// Not applied: a tilt larger than `max_tilt` (rad).
    TooTilted(f64),
    /// Not applied: the soles' normals differ by more than `max_sole_disagreement` (rad).
    SolesDisagree(f64),
}

/// The measurement in progress and its outcome.
#[derive(Clone, Debug)]
pub struct ImuAlignment {
    cfg: AlignmentConfig,
    needed: usize,
    count: usize,
    sum_soles: [Vector3<f64>; 2],
    sum_imu: Vector3<f64>,
    /// The outcome so far.
    pub result: Alignment,
}

impl ImuAlignment {
    /// A measurement of `cfg.duration` at the estimator's period `dt` (s).
    pub fn new(cfg: AlignmentConfig, dt: f64) -> Self {
        ImuAlignment {
            cfg,
            needed: (cfg.duration / dt).ceil().max(1.0) as usize,
            count: 0,
            sum_soles: [Vector3::zeros(); 2],
            sum_imu: Vector3::zeros(),
            result: Alignment::Pending,
        }
    }

    /// One sample: the soles' normals (left, right) and `u_imu`, "up" in the base frame from
    /// the legs and from the IMU; whether both soles are loaded, and the gyro rate (rad/s).
    /// Returns the mounting tilt `D` once, on the sample that completes the measurement.
    pub fn update(
        &mut self,
        soles: &[Vector3<f64>; 2],
        u_imu: &Vector3<f64>,
        both_loaded: bool,
        gyro: &Vector3<f64>,
    ) -> Option<UnitQuaternion<f64>> {
        if !self.cfg.enabled || self.result != Alignment::Pending {
            return None;
        }
        if !both_loaded || gyro.norm() > self.cfg.max_rate {
            return None;
        }
        self.sum_soles[0] += soles[0];
        self.sum_soles[1] += soles[1];
        self.sum_imu += u_imu;
        self.count += 1;
        if self.count < self.needed {
            return None;
        }
        let [l, r] = self.sum_soles;
        let apart = l.angle(&r);
        if apart > self.cfg.max_sole_disagreement {
            self.result = Alignment::SolesDisagree(apart);
            return None;
        }
        let d = UnitQuaternion::rotation_between(&self.sum_imu, &(l + r))
            .unwrap_or_else(UnitQuaternion::identity);
        if d.angle() > self.cfg.max_tilt {
            self.result = Alignment::TooTilted(d.angle());
            return None;
        }
        self.result = Alignment::Applied(d);
        Some(d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tilted_mounting_is_measured_after_the_standing_time_and_only_then() {
        let dt = 0.001;
        let mut a = ImuAlignment::new(AlignmentConfig::default(), dt);
        // the IMU mounted 1° off in roll and 0.5° in pitch: it sees "up" turned by Dᵀ
        let d = UnitQuaternion::from_euler_angles(0.01745, -0.0087, 0.0);
        let u_kin = Vector3::new(0.02, -0.01, 1.0).normalize();
        let soles = [u_kin; 2];
        let u_imu = d.inverse() * u_kin;
        let still = Vector3::zeros();
        // moving or on one sole: nothing counts
        for _ in 0..2000 {
            assert!(a.update(&soles, &u_imu, false, &still).is_none());
            assert!(a
                .update(&soles, &u_imu, true, &Vector3::new(0.0, 0.2, 0.0))
                .is_none());
        }
        for _ in 0..999 {
            assert!(a.update(&soles, &u_imu, true, &still).is_none());
        }
        let got = a.update(&soles, &u_imu, true, &still).expect("measured");
        assert!((got * u_imu - u_kin).norm() < 1e-12);
        assert!(matches!(a.result, Alignment::Applied(_)));
        assert!(a.update(&soles, &u_imu, true, &still).is_none(), "once");
    }

    #[test]
    fn a_tilt_past_the_limit_or_soles_that_disagree_are_refused_and_disabled_measures_nothing() {
        let dt = 0.01;
        let u_kin = Vector3::z();
        let soles = [u_kin; 2];
        let u_imu = UnitQuaternion::from_euler_angles(0.1, 0.0, 0.0) * u_kin;
        let mut a = ImuAlignment::new(AlignmentConfig::default(), dt);
        for _ in 0..200 {
            assert!(a.update(&soles, &u_imu, true, &Vector3::zeros()).is_none());
        }
        assert!(matches!(a.result, Alignment::TooTilted(t) if (t - 0.1).abs() < 1e-9));
        // a knee encoder 0.02 rad off tilts one sole's normal in pitch
        let bent = UnitQuaternion::from_euler_angles(0.0, 0.02, 0.0) * u_kin;
        let mut c = ImuAlignment::new(AlignmentConfig::default(), dt);
        for _ in 0..200 {
            assert!(c
                .update(&[u_kin, bent], &u_kin, true, &Vector3::zeros())
                .is_none());
        }
        assert!(matches!(c.result, Alignment::SolesDisagree(t) if (t - 0.02).abs() < 1e-9));
        let off = AlignmentConfig {
            enabled: false,
            ..AlignmentConfig::default()
        };
        let mut b = ImuAlignment::new(off, dt);
        for _ in 0..200 {
            assert!(b.update(&soles, &u_imu, true, &Vector3::zeros()).is_none());
        }
        assert_eq!(b.result, Alignment::Pending);
    }
}
