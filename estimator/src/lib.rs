//! Floating-base state estimation: kinematic estimator and Kalman filter.
//!
//! Filled by its own issue; see DESIGN.md "Layout".
