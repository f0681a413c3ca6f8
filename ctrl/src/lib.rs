//! Whole-body controller of DRACO 3: the IHWBC of Bang et al. 2023 §3.3 (eq. 1–10) with each
//! rolling-contact knee as two joints tied by an internal constraint; tasks, contacts, the QP
//! in full and condensed form, torques through the dynamically consistent inverse (eq. 9), the
//! joint integrator, managers and the state machine. No LCM here: the `ctrl` node adapts it.

// Index loops mirror the equations' subscripts in the numerical kernels.
#![allow(clippy::needless_range_loop)]

pub mod bench;
pub mod config;
pub mod contact;
pub mod controller;
pub use planner::curves;
pub mod dense;
pub mod dense_qp;
pub mod fixed_base;
pub mod goldfarb_idnani;
pub mod ihwbc;
pub mod integrator;
pub mod internal;
pub mod limits;
pub mod managers;
pub mod task;
pub mod torque;
pub mod wbc;
