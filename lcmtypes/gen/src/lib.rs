//! `lcmgen` — the project's own `lcm-gen` for Rust.
//!
//! It parses the LCM type language as accepted by lcm-gen 1.3.1 (`lcmgen/lcmgen.c`: packages,
//! structs, `const` declarations, the nine primitives, fixed and variable multi-dimensional
//! arrays, nested and cross-package struct types, `//` and `/* */` comments), computes the
//! fingerprints exactly as lcm-gen does (LCM type reference, "Fingerprint Computation"), and
//! emits Rust structs with an allocation-free encoder and a panic-free decoder.
//!
//! Used by `lcmtypes/build.rs`; the runtime it targets lives in `lcmtypes::codec`.

pub mod ast;
pub mod emit;
pub mod hash;
pub mod parse;

pub use ast::{Const, Dim, Member, Prim, Schema, Struct, TypeRef};
pub use parse::{parse_file, ParseError};

/// Parse every `.lcm` source (path, text), resolve cross-file type references and return the
/// checked schema.
pub fn load(sources: &[(String, String)]) -> Result<Schema, ParseError> {
    let mut structs = Vec::new();
    for (path, text) in sources {
        structs.extend(parse_file(path, text)?);
    }
    Schema::new(structs)
}
