//! DCM footstep planner of DRACO 3 (Bang et al. 2023 §4.1.3, §4.2.4): footstep generation
//! with kinematic limits, the 3-D DCM plan of Englsberger et al. 2015 with the CoM in closed
//! form, swing-foot curves and the interpolation curves the controller shares. No LCM here:
//! the `planner` node adapts it.

pub mod capture;
pub mod curves;
pub mod dcm;
pub mod footstep;
pub mod hermite;
pub mod swing;
pub mod terrain;

pub use capture::{capture_step, retarget, CaptureConfig, CaptureStep, Footprint, SupportPolygon};
pub use dcm::{plan, DcmConfig, Plan, PlanStart, PlannedStep, Segment, SegmentKind};
pub use footstep::{generate, Footstep, FootstepError, Side, SolePose, StepLimits, WalkRequest};
pub use swing::{SwingSample, SwingTrajectory};
pub use terrain::{Block, FootholdConfig, Level, Stairs, Terrain, TerrainError};
