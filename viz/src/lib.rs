//! rerun visualisation: logger node, .lcmlog to .rrd converter, blueprint.
//!
//! Filled by its own issue; see DESIGN.md "Layout".
