//! EtherCAT hardware bridge: master, PDO maps, actuation mapping, safety.
//!
//! Filled by its own issue; see DESIGN.md "Layout".
