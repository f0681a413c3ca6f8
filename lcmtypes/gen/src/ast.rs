//! The parsed and resolved form of a set of LCM type definitions.

use crate::parse::ParseError;
use std::collections::BTreeMap;

/// The nine LCM primitive types (lcmgen.c `primitive_types[]`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Prim {
    Int8,
    Int16,
    Int32,
    Int64,
    Byte,
    Float,
    Double,
    String,
    Boolean,
}

impl Prim {
    /// Parse an LCM primitive type name (`int8_t` … `boolean`).
    pub fn from_lcm(name: &str) -> Option<Prim> {
        Some(match name {
            "int8_t" => Prim::Int8,
            "int16_t" => Prim::Int16,
            "int32_t" => Prim::Int32,
            "int64_t" => Prim::Int64,
            "byte" => Prim::Byte,
            "float" => Prim::Float,
            "double" => Prim::Double,
            "string" => Prim::String,
            "boolean" => Prim::Boolean,
            _ => return None,
        })
    }

    /// The LCM spelling, which enters the fingerprint.
    pub fn lcm_name(self) -> &'static str {
        match self {
            Prim::Int8 => "int8_t",
            Prim::Int16 => "int16_t",
            Prim::Int32 => "int32_t",
            Prim::Int64 => "int64_t",
            Prim::Byte => "byte",
            Prim::Float => "float",
            Prim::Double => "double",
            Prim::String => "string",
            Prim::Boolean => "boolean",
        }
    }

    /// The Rust type the emitter maps it to.
    pub fn rust_name(self) -> &'static str {
        match self {
            Prim::Int8 => "i8",
            Prim::Int16 => "i16",
            Prim::Int32 => "i32",
            Prim::Int64 => "i64",
            Prim::Byte => "u8",
            Prim::Float => "f32",
            Prim::Double => "f64",
            Prim::String => "String",
            Prim::Boolean => "bool",
        }
    }

    /// Encoded size in bytes (strings: the minimum, an empty string).
    pub fn wire_size(self) -> usize {
        match self {
            Prim::Int8 | Prim::Byte | Prim::Boolean => 1,
            Prim::Int16 => 2,
            Prim::Int32 | Prim::Float => 4,
            Prim::Int64 | Prim::Double => 8,
            Prim::String => 5,
        }
    }

    /// Integer types may size arrays (lcmgen.c `array_dimension_types[]`).
    pub fn is_integer(self) -> bool {
        matches!(self, Prim::Int8 | Prim::Int16 | Prim::Int32 | Prim::Int64)
    }
}

/// A member's type: a primitive or a struct named by its full `package.name`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TypeRef {
    Prim(Prim),
    Struct(String),
}

/// One array dimension: a literal size (its token text enters the hash) or a size member.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Dim {
    Const { text: String, size: usize },
    Var(String),
}

impl Dim {
    /// `LCM_CONST = 0`, `LCM_VAR = 1` (lcmgen.h).
    pub fn mode(&self) -> i64 {
        match self {
            Dim::Const { .. } => 0,
            Dim::Var(_) => 1,
        }
    }

    /// The size token as written in the source.
    pub fn text(&self) -> &str {
        match self {
            Dim::Const { text, .. } => text,
            Dim::Var(name) => name,
        }
    }
}

/// A data member.
#[derive(Clone, Debug)]
pub struct Member {
    pub name: String,
    pub ty: TypeRef,
    pub dims: Vec<Dim>,
    pub comment: Option<String>,
}

/// A `const` declaration; not encoded and not hashed.
#[derive(Clone, Debug)]
pub struct Const {
    pub name: String,
    pub ty: Prim,
    pub value: String,
    pub comment: Option<String>,
}

/// A struct definition.
#[derive(Clone, Debug)]
pub struct Struct {
    pub package: String,
    pub name: String,
    pub members: Vec<Member>,
    pub consts: Vec<Const>,
    pub comment: Option<String>,
    pub source: String,
}

impl Struct {
    /// `package.name`, or `name` when there is no package.
    pub fn full_name(&self) -> String {
        if self.package.is_empty() {
            self.name.clone()
        } else {
            format!("{}.{}", self.package, self.name)
        }
    }

    /// Names of members used as a variable array dimension somewhere in this struct.
    pub fn size_members(&self) -> Vec<&str> {
        let mut v: Vec<&str> = Vec::new();
        for m in &self.members {
            for d in &m.dims {
                if let Dim::Var(n) = d {
                    if !v.contains(&n.as_str()) {
                        v.push(n);
                    }
                }
            }
        }
        v
    }
}

/// All structs of a build, keyed by full name, with references checked.
#[derive(Clone, Debug)]
pub struct Schema {
    pub structs: BTreeMap<String, Struct>,
}

impl Schema {
    /// Index the structs and check that every struct-typed member names a known struct and
    /// that no struct contains itself by value (which no language could represent).
    pub fn new(list: Vec<Struct>) -> Result<Schema, ParseError> {
        let mut structs = BTreeMap::new();
        for s in list {
            let name = s.full_name();
            if let Some(prev) = structs.insert(name.clone(), s) {
                return Err(ParseError::new(
                    &prev.source,
                    0,
                    format!("duplicate type {name}"),
                ));
            }
        }
        let schema = Schema { structs };
        for s in schema.structs.values() {
            for m in &s.members {
                if let TypeRef::Struct(t) = &m.ty {
                    if !schema.structs.contains_key(t) {
                        return Err(ParseError::new(
                            &s.source,
                            0,
                            format!("{}.{}: unknown type {t}", s.full_name(), m.name),
                        ));
                    }
                }
            }
            if schema.contains_by_value(&s.full_name(), &s.full_name(), &mut Vec::new()) {
                return Err(ParseError::new(
                    &s.source,
                    0,
                    format!(
                        "{} contains itself without a variable-length array",
                        s.full_name()
                    ),
                ));
            }
        }
        Ok(schema)
    }

    fn contains_by_value(&self, root: &str, t: &str, seen: &mut Vec<String>) -> bool {
        if seen.iter().any(|x| x == t) {
            return false;
        }
        seen.push(t.to_string());
        let s = &self.structs[t];
        s.members.iter().any(|m| match &m.ty {
            TypeRef::Struct(c) if m.dims.iter().all(|d| matches!(d, Dim::Const { .. })) => {
                c == root || self.contains_by_value(root, c, seen)
            }
            _ => false,
        })
    }

    /// Minimum encoded body size of a struct (variable arrays empty, strings empty); used by
    /// decoders to reject dimensions larger than the remaining bytes could hold.
    pub fn min_body_size(&self, t: &str) -> usize {
        self.min_size_rec(t, &mut Vec::new())
    }

    fn min_size_rec(&self, t: &str, stack: &mut Vec<String>) -> usize {
        if stack.iter().any(|x| x == t) {
            return 0;
        }
        stack.push(t.to_string());
        let mut total = 0usize;
        for m in &self.structs[t].members {
            if m.dims.iter().any(|d| matches!(d, Dim::Var(_))) {
                continue;
            }
            let n: usize = m
                .dims
                .iter()
                .map(|d| match d {
                    Dim::Const { size, .. } => *size,
                    Dim::Var(_) => 0,
                })
                .product();
            let each = match &m.ty {
                TypeRef::Prim(p) => p.wire_size(),
                TypeRef::Struct(c) => self.min_size_rec(c, stack),
            };
            total += n * each;
        }
        stack.pop();
        total
    }

    /// Whether every instance of `t` has the same encoded size (no strings, no variable
    /// arrays, transitively); then the size is [`Schema::min_body_size`].
    pub fn is_fixed_size(&self, t: &str) -> bool {
        self.structs[t].members.iter().all(|m| {
            m.dims.iter().all(|d| matches!(d, Dim::Const { .. }))
                && match &m.ty {
                    TypeRef::Prim(p) => *p != Prim::String,
                    TypeRef::Struct(c) => c != t && self.is_fixed_size(c),
                }
        })
    }
}
