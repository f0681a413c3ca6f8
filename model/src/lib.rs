//! Rigid-body model of DRACO 3: URDF to floating-base tree; kinematics, dynamics, centroidal quantities.
//!
//! Filled by its own issue; see DESIGN.md "Layout".
