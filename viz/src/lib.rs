//! rerun (0.36) visualisation of the DRACO 3 stack.
//!
//! [`Logger`] turns LCM messages (channel + bytes, as they arrive on the bus or come out of an
//! `.lcmlog`) into rerun entities, so the live `draco node viz` and the offline
//! `draco log to-rrd` converter write the same content for the same messages:
//!
//! * the robot from our URDF (`log_file_from_path`, once) posed every frame on the estimated
//!   base and encoders, and (in sim) a second copy on the simulator's truth;
//! * CoM, ICP/DCM and CMP as points with trails, contact forces as arrows at each foot's CoP,
//!   the support polygon, the footstep plan as boxes;
//! * time series (desired vs actual) and per-joint q, qd, τ with joint names;
//! * state-machine transitions, user commands and bridge faults as text log entries.
//!
//! Timelines: `sim_time` (the robot's clock, from each message's `utime`) and `tick` (the
//! sensor sample number). The default [`blueprint`] puts the 3-D view beside the plots.

pub mod blueprint;
pub mod geometry;
pub mod logger;
pub mod paths;
pub mod robot;
pub mod series;
pub mod sink;

pub use logger::{Logger, LoggerOptions, Stats};
pub use rerun::RecordingStream;
pub use sink::Sink;
