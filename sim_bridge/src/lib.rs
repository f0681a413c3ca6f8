//! Bullet simulation bridge: plant, sensors, lockstep, pushes.
//!
//! Filled by its own issue; see DESIGN.md "Layout".
