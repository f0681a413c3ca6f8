//! DRACO 3 LCM message types.
//!
//! The `.lcm` files under `lcmtypes/lcm/` are compiled at build time by our own lcm-gen for
//! Rust (crate `lcmgen`). Package `draco` holds the project's messages (see [`channels`]);
//! `exlcm` and `lcmtest` are grammar-conformance types used by the tests against lcm-gen 1.3.1.

pub mod channels;
pub mod codec;
pub mod introspect;

pub use codec::{DecodeError, EncodeError, Introspect, JsonValue, Message, TypeInfo};

include!(concat!(env!("OUT_DIR"), "/types.rs"));

/// Look a generated type up by its full name (`draco.sensors_t`).
pub fn type_by_name(name: &str) -> Option<&'static TypeInfo> {
    ALL_TYPES.iter().find(|t| t.name == name)
}

/// Look a generated type up by its fingerprint.
pub fn type_by_fingerprint(fp: u64) -> Option<&'static TypeInfo> {
    ALL_TYPES.iter().find(|t| t.fingerprint == fp)
}
