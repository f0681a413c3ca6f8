//! Estimator configuration (`robots/draco3/estimator.toml`).

use crate::alignment::AlignmentConfig;
use crate::contact::ContactConfig;
use crate::EstimatorError;
use serde::Deserialize;

/// Which estimator runs.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    /// The paper's kinematic estimator.
    Kinematic,
    /// The linear Kalman filter of base and feet.
    Kf,
}

/// Where the base orientation comes from.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum OrientationSource {
    /// The IMU's own attitude output (the VN-100's AHRS).
    Imu,
    /// Our complementary filter of the gyro and accelerometer.
    Complementary,
}

/// The Kalman filter's noise levels (continuous-time densities unless noted).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct KfConfig {
    /// Base position process noise (m/√s).
    pub base_pos_noise: f64,
    /// Acceleration input noise (m/s²·√s): IMU noise, bias, lever arm.
    pub accel_noise: f64,
    /// Stance-sole drift (slip) (m/√s).
    pub stance_foot_noise: f64,
    /// Swing-sole process noise (m/√s): large, so a sole is re-found at touchdown.
    pub swing_foot_noise: f64,
    /// Leg-kinematics position measurement noise (m).
    pub kin_pos_noise: f64,
    /// Stance-leg velocity measurement noise (m/s).
    pub kin_vel_noise: f64,
    /// Measurement noise factor while no sole is in contact (on the gantry).
    pub no_contact_factor: f64,
}

impl Default for KfConfig {
    fn default() -> Self {
        KfConfig {
            base_pos_noise: 0.001,
            accel_noise: 0.5,
            stance_foot_noise: 0.0005,
            swing_foot_noise: 1.0,
            kin_pos_noise: 0.002,
            kin_vel_noise: 0.1,
            no_contact_factor: 5.0,
        }
    }
}

/// Complementary filter (Mahony et al., "Nonlinear complementary filters on the special
/// orthogonal group", IEEE TAC 53(5), 2008) gains.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ComplementaryConfig {
    /// Proportional gain on the gravity-direction error (1/s).
    pub kp: f64,
    /// Largest accelerometer-norm deviation from g that still corrects (m/s²).
    pub accel_gate: f64,
}

impl Default for ComplementaryConfig {
    fn default() -> Self {
        ComplementaryConfig {
            kp: 0.5,
            accel_gate: 1.5,
        }
    }
}

/// Everything the estimators read.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct EstimatorConfig {
    /// Which estimator the node runs.
    pub kind: Kind,
    /// Orientation source.
    pub orientation: OrientationSource,
    /// Period (s).
    pub dt: f64,
    /// Gravity (m/s²).
    pub gravity: f64,
    /// CoM velocity filter time constant (s) (PnC `base_com_vel_time_constant`).
    pub com_vel_time_constant: f64,
    /// DCM rate filter weight of the new finite difference (PnC `dcm_vel_filter_alpha`).
    pub dcm_vel_alpha: f64,
    /// Re-anchor on the controller's stance choice (DRACO_WBC `stance_request`, the lab's
    /// switch at each unloading) instead of only on the sole loads.
    pub controller_stance: bool,
    /// Contact detection.
    pub contact: ContactConfig,
    /// Kalman filter.
    pub kf: KfConfig,
    /// Complementary filter.
    pub complementary: ComplementaryConfig,
    /// IMU alignment on the legs while standing ([`crate::alignment`]).
    #[serde(default)]
    pub imu_alignment: AlignmentConfig,
}

impl Default for EstimatorConfig {
    fn default() -> Self {
        EstimatorConfig {
            kind: Kind::Kinematic,
            orientation: OrientationSource::Imu,
            dt: 0.001,
            gravity: 9.81,
            com_vel_time_constant: 0.2,
            dcm_vel_alpha: 0.1,
            controller_stance: false,
            contact: ContactConfig::default(),
            kf: KfConfig::default(),
            complementary: ComplementaryConfig::default(),
            imu_alignment: AlignmentConfig::default(),
        }
    }
}

impl EstimatorConfig {
    /// Loads a TOML file.
    pub fn load(path: impl AsRef<std::path::Path>) -> Result<Self, EstimatorError> {
        let p = path.as_ref();
        let path = p.display().to_string();
        let text = std::fs::read_to_string(p).map_err(|source| EstimatorError::Io {
            path: path.clone(),
            source,
        })?;
        toml::from_str(&text).map_err(|source| EstimatorError::Parse { path, source })
    }

    /// DRACO 3's configuration: `draco3/estimator.toml` of the robot directory.
    pub fn draco3(dir: &model::RobotDir) -> Result<Self, EstimatorError> {
        Self::load(dir.estimator_toml())
    }
}
