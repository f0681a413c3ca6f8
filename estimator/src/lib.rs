//! Floating-base state estimation for DRACO 3. No LCM here: the estimator node adapts it.
//!
//! * [`kinematic::KinematicEstimator`] — the paper's estimator (Bang et al. 2023 §3.2; PnC
//!   `DracoStateEstimator`, docs/draco3.md, Estimator): orientation and angular velocity from the IMU, base
//!   position and velocity from stance-leg kinematics with the offset update on stance switch,
//!   CoM and DCM with the lab's filters.
//! * [`kf::KalmanEstimator`] — a linear Kalman filter of base position, velocity and the soles
//!   with the IMU acceleration as input (the paper's future work, §5).
//! * [`contact::ContactDetector`] — sole-force hysteresis and the kinematic heel/toe check.
//! * [`orientation::Complementary`] — a gyro/accelerometer complementary filter, the option to
//!   the IMU's own attitude.

pub mod alignment;
pub mod com;
pub mod config;
pub mod contact;
mod error;
pub mod eval;
pub mod filters;
pub mod front;
pub mod kf;
pub mod kinematic;
pub mod legs;
pub mod orientation;

pub use config::{EstimatorConfig, Kind};
pub use error::EstimatorError;

/// One sensor sample, in the model's joint order.
#[derive(Clone, Debug)]
pub struct SensorSample<'a> {
    /// Time (s).
    pub t: f64,
    /// Joint positions (27).
    pub q: &'a [f64],
    /// Joint velocities (27).
    pub qd: &'a [f64],
    /// Orientation of `torso_imu` in the world, (w, x, y, z).
    pub imu_quat: [f64; 4],
    /// Angular velocity in the `torso_imu` frame (rad/s).
    pub imu_gyro: [f64; 3],
    /// Specific force in the `torso_imu` frame (m/s²).
    pub imu_accel: [f64; 3],
    /// Sole normal forces (left, right) (N).
    pub foot_force_z: [f64; 2],
}

/// Which foot anchors the kinematics.
pub use model::description::Side;

/// The estimate, in Pinocchio's free-flyer convention plus the world-frame quantities the
/// controller and planner read.
#[derive(Clone, Debug)]
pub struct Estimate {
    /// Configuration (34): base position, quaternion x y z w, joints.
    pub q: Vec<f64>,
    /// Velocity (33): base linear and angular velocity in the base frame, joint rates.
    pub v: Vec<f64>,
    /// Base linear velocity, world (m/s).
    pub base_lin_vel_world: [f64; 3],
    /// Base angular velocity, world (rad/s).
    pub base_ang_vel_world: [f64; 3],
    /// CoM (m).
    pub com: [f64; 3],
    /// Filtered CoM velocity (m/s).
    pub com_vel: [f64; 3],
    /// DCM / ICP (m).
    pub dcm: [f64; 3],
    /// Filtered DCM rate (m/s).
    pub dcm_vel: [f64; 3],
    /// Anchoring stance foot.
    pub stance: Side,
    /// Load-bearing soles: the force with hysteresis (left, right).
    pub contact: [bool; 2],
    /// Soles touching the ground: loaded, or a heel/toe on the ground by kinematics.
    pub touching: [bool; 2],
    /// Whether a sole corner touches the ground by kinematics (left, right).
    pub kinematic_touch: [bool; 2],
}

impl Estimate {
    /// A zero estimate for `model`.
    pub fn new(model: &model::Model) -> Self {
        Estimate {
            q: model.neutral(),
            v: vec![0.0; model.nv],
            base_lin_vel_world: [0.0; 3],
            base_ang_vel_world: [0.0; 3],
            com: [0.0; 3],
            com_vel: [0.0; 3],
            dcm: [0.0; 3],
            dcm_vel: [0.0; 3],
            stance: Side::Left,
            contact: [false; 2],
            touching: [false; 2],
            kinematic_touch: [false; 2],
        }
    }

    /// Fills the configuration and velocity from the base position `p_b` and world velocity
    /// `v_b`, the orientation and rates in `legs`, and the joint rates `qd`.
    pub fn set_base(
        &mut self,
        legs: &legs::LegKinematics,
        p_b: nalgebra::Vector3<f64>,
        v_b: nalgebra::Vector3<f64>,
        qd: &[f64],
    ) {
        let nj = qd.len();
        self.q.copy_from_slice(&legs.q);
        self.q[..3].copy_from_slice(p_b.as_slice());
        let vl = legs.r_wb.inverse() * v_b;
        let wl = legs.r_wb.inverse() * legs.omega_w;
        self.v[..3].copy_from_slice(vl.as_slice());
        self.v[3..6].copy_from_slice(wl.as_slice());
        self.v[6..6 + nj].copy_from_slice(qd);
        self.base_lin_vel_world = v_b.into();
        self.base_ang_vel_world = legs.omega_w.into();
    }
}

/// Either estimator, chosen by [`EstimatorConfig::kind`].
pub enum Estimator {
    /// The paper's kinematic estimator.
    Kinematic(Box<kinematic::KinematicEstimator>),
    /// The Kalman filter.
    Kf(Box<kf::KalmanEstimator>),
}

impl Estimator {
    /// The estimator `cfg.kind` names, for `model`.
    pub fn new(model: model::Model, cfg: EstimatorConfig) -> Result<Self, crate::EstimatorError> {
        Ok(match cfg.kind {
            Kind::Kinematic => {
                Estimator::Kinematic(Box::new(kinematic::KinematicEstimator::new(model, cfg)?))
            }
            Kind::Kf => Estimator::Kf(Box::new(kf::KalmanEstimator::new(model, cfg)?)),
        })
    }

    /// One update.
    pub fn update(&mut self, s: &SensorSample) -> &Estimate {
        match self {
            Estimator::Kinematic(e) => e.update(s),
            Estimator::Kf(e) => e.update(s),
        }
    }

    /// Anchors on `stance` from the next update (the controller's request at each unloading,
    /// PnC `ContactTransitionStart::getNextState`). The Kalman filter anchors on every loaded
    /// sole and only reports it.
    pub fn set_stance(&mut self, stance: Side) {
        match self {
            Estimator::Kinematic(e) => e.set_stance(stance),
            Estimator::Kf(e) => e.est.stance = stance,
        }
    }

    /// The IMU alignment's outcome so far ([`alignment`]).
    pub fn alignment(&self) -> alignment::Alignment {
        match self {
            Estimator::Kinematic(e) => e.front.alignment(),
            Estimator::Kf(e) => e.front.alignment(),
        }
    }

    /// The latest estimate.
    pub fn estimate(&self) -> &Estimate {
        match self {
            Estimator::Kinematic(e) => &e.est,
            Estimator::Kf(e) => &e.est,
        }
    }
}
