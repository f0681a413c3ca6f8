//! Floating-base state estimation for DRACO 3. No LCM here: the estimator node adapts it.
//!
//! * [`kinematic::KinematicEstimator`] — the paper's estimator (Bang et al. 2023 §3.2; PnC
//!   `DracoStateEstimator`, facts §5): orientation and angular velocity from the IMU, base
//!   position and velocity from stance-leg kinematics with the offset update on stance switch,
//!   CoM and DCM with the lab's filters.

pub mod filters;
pub mod kinematic;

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
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stance {
    /// Left sole.
    Left = 0,
    /// Right sole.
    Right = 1,
}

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
    pub stance: Stance,
    /// Contact states from the sole forces (left, right).
    pub contact: [bool; 2],
}
