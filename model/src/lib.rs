//! Rigid-body model of DRACO 3 (or any tree-shaped URDF robot with revolute joints): kinematics,
//! dynamics and centroidal quantities, to Pinocchio's conventions and numbers.
//!
//! * [`Model`] is static (built once from a URDF); [`Data`] is the workspace every algorithm
//!   writes into. After `Data::new` no algorithm allocates.
//! * Floating base: `q = [p (3), quaternion x y z w (4), joints (n)]` (nq = 7 + n) and
//!   `v = [base linear velocity (3), base angular velocity (3), joint rates (n)]` (nv = 6 + n),
//!   the base twist expressed **in the base frame** (Pinocchio's free-flyer convention).
//! * Spatial vectors are `[linear; angular]`; Jacobians have the linear rows first.
//! * Joint order is the URDF's order of revolute joints (parents before children), not
//!   Pinocchio's (which sorts siblings by name): map by name when comparing.

pub mod actuation;
pub mod all_terms;
pub mod centroidal;
pub mod cii;
pub mod data;
pub mod description;
pub mod dynamics;
pub mod ids;
pub mod ik;
pub mod kinematics;
pub mod liegroup;
pub mod model;
pub mod robot_dir;
pub mod spatial;

pub use all_terms::compute_all_terms;
pub use centroidal::{ccrba, center_of_mass, centroidal_momentum_bias, jacobian_center_of_mass};
pub use data::Data;
pub use description::{DescriptionError, Parts, RollingKnee};
pub use dynamics::{crba, generalized_gravity, nonlinear_effects, rnea};
pub use ids::{BodyId, FrameId, JointId};
pub use kinematics::{
    compute_joint_jacobians, forward_kinematics, forward_kinematics_vel,
    frame_classical_acceleration, frame_jacobian, frame_placement, frame_velocity,
    update_frame_placements, ReferenceFrame,
};
pub use liegroup::{difference, integrate, log6, set_free_flyer_pose};
pub use model::{AxisKind, BaseKind, Body, Frame, JointLimits, Model, ModelError};
pub use robot_dir::{RobotDir, RobotDirError, RobotDirSource};
pub use spatial::{Force, Inertia, Motion, Se3};

/// The DRACO 3 model from the URDF of a robot directory (docs/robot-directory.md).
pub fn draco3(dir: &RobotDir, base: BaseKind) -> Result<Model, ModelError> {
    Model::from_urdf_file(dir.urdf(), base)
}
