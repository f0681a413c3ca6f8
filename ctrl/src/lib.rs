//! IHWBC whole-body controller with rolling-knee internal constraints, state machine, managers.
//!
//! Filled by its own issue; see DESIGN.md "Layout".
