//! LCM fingerprints, bit-exact with lcm-gen 1.3.1 (`lcmgen.c` `lcm_struct_hash`, and the
//! `__T_hash_recursive` functions `emit_c.c` generates).

use crate::ast::{Schema, TypeRef};

/// `hash_update`: `v = ((v << 8) ^ (v >> 55)) + c` on a signed 64-bit `v`, with `c` a C `char`
/// (signed on x86-64).
pub fn hash_update(v: i64, c: u8) -> i64 {
    ((v << 8) ^ (v >> 55)).wrapping_add(c as i8 as i64)
}

/// `hash_string_update`: the length (cut to a `char`), then each byte.
pub fn hash_string_update(mut v: i64, s: &str) -> i64 {
    v = hash_update(v, s.len() as u8);
    for b in s.bytes() {
        v = hash_update(v, b);
    }
    v
}

/// The base hash of one struct: member names, primitive type names, dimension modes and
/// size tokens. The struct name is deliberately not hashed.
pub fn base_hash(schema: &Schema, t: &str) -> u64 {
    let s = &schema.structs[t];
    let mut v: i64 = 0x12345678;
    for m in &s.members {
        v = hash_string_update(v, &m.name);
        if let TypeRef::Prim(p) = m.ty {
            v = hash_string_update(v, p.lcm_name());
        }
        v = hash_update(v, m.dims.len() as u8);
        for d in &m.dims {
            v = hash_update(v, d.mode() as u8);
            v = hash_string_update(v, d.text());
        }
    }
    v as u64
}

/// The fingerprint written on the wire: the base hash plus the recursive hash of every
/// struct-typed member (0 for a type already among the parents), rotated left by one.
pub fn fingerprint(schema: &Schema, t: &str) -> u64 {
    recursive(schema, t, &mut Vec::new())
}

fn recursive(schema: &Schema, t: &str, parents: &mut Vec<String>) -> u64 {
    if parents.iter().any(|p| p == t) {
        return 0;
    }
    parents.push(t.to_string());
    let mut h = base_hash(schema, t);
    for m in &schema.structs[t].members {
        if let TypeRef::Struct(c) = &m.ty {
            h = h.wrapping_add(recursive(schema, c, parents));
        }
    }
    parents.pop();
    h.rotate_left(1)
}
