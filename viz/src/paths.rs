//! Entity paths written by the [`crate::Logger`] (the names tests and blueprints refer to).

/// The 3-D scene: robots, points, arrows, plan.
pub const WORLD: &str = "world";
/// Per-frame joint and base transforms of the estimated robot (named URDF frames).
pub const TF_ESTIMATED: &str = "transforms/estimated";
/// Per-frame joint and base transforms of the simulator-truth robot (frames prefixed `truth/`).
pub const TF_TRUTH: &str = "transforms/truth";
/// Frame prefix of the truth robot's URDF frames.
pub const TRUTH_PREFIX: &str = "truth/";
/// Static URDF joint origins of the truth robot.
pub const TF_STATIC_TRUTH: &str = "tf_static_truth";
/// Entity prefix of the truth robot's geometry.
pub const TRUTH_ROBOT: &str = "world/truth";
/// Joint series: `q`, `qd`, `tau` (measured) and `tau_cmd` (WBC), 27 named lines each.
pub const JOINTS: &str = "joints";
/// Scalar time series (`com/act`, `com/des`, `com/truth`, `icp/*`, `foot_force/*`, `qp/*` …).
pub const SERIES: &str = "series";
/// Text log entries (state machine, user commands, plans, bridge faults).
pub const LOG: &str = "log";
