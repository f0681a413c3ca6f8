//! The simulated DRACO 3: our URDF in Bullet (through rubullet) with each rolling knee's gear
//! constraint, torque control of the actuated joints only, the robot's joint-impedance
//! firmware emulated, and the sensors the hardware has (encoders, IMU at `torso_imu`, sole
//! forces) plus ground truth. No LCM here: the sim node adapts it.

// Index loops mirror the joint and axis subscripts.
#![allow(clippy::needless_range_loop)]

pub mod delay;
pub mod firmware;
pub mod noise;
pub mod perturb;
pub mod plant;
pub mod sensors;
pub mod sim_core;
pub mod stepper;

pub use firmware::{Firmware, JointMode};
pub use plant::{Plant, PlantConfig, PlantState, Push};
pub use sensors::SensorSample;
pub use sim_core::{JointCommands, SimCore, Start};
