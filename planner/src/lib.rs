//! DCM footstep planner, footstep generator, swing and interpolation curves.
//!
//! Filled by its own issue; see DESIGN.md "Layout".
