//! Rust emitter: one struct per LCM type, in modules named after the packages, implementing
//! `crate::codec::Message` (encode/decode, fingerprint, size) and `crate::codec::Introspect`
//! (JSON view and deterministic samples) of the `lcmtypes` runtime.

use crate::ast::{Dim, Member, Prim, Schema, Struct, TypeRef};
use crate::hash::{base_hash, fingerprint};
use std::collections::BTreeMap;
use std::fmt::Write;

const RUST_KEYWORDS: &[&str] = &[
    "as", "break", "const", "continue", "crate", "else", "enum", "extern", "false", "fn", "for",
    "if", "impl", "in", "let", "loop", "match", "mod", "move", "mut", "pub", "ref", "return",
    "static", "struct", "trait", "true", "type", "unsafe", "use", "where", "while", "async",
    "await", "dyn", "abstract", "become", "box", "do", "final", "macro", "override", "priv",
    "typeof", "unsized", "virtual", "yield", "try", "gen",
];

/// A Rust identifier for an LCM name (raw identifier for keywords).
pub fn ident(name: &str) -> String {
    if matches!(name, "self" | "Self" | "super" | "crate") {
        format!("{name}_")
    } else if RUST_KEYWORDS.contains(&name) {
        format!("r#{name}")
    } else {
        name.to_string()
    }
}

/// The Rust path of a struct relative to the crate root: `pkg::sub::name_t`.
pub fn rust_path(full: &str) -> String {
    full.split('.').map(ident).collect::<Vec<_>>().join("::")
}

fn elem_type(m: &Member) -> String {
    match &m.ty {
        TypeRef::Prim(p) => p.rust_name().to_string(),
        TypeRef::Struct(t) => format!("crate::{}", rust_path(t)),
    }
}

/// Rust type of the value below `dims[k..]`.
fn type_from(m: &Member, k: usize) -> String {
    let mut t = elem_type(m);
    for d in m.dims[k..].iter().rev() {
        t = match d {
            Dim::Const { size, .. } => format!("[{t}; {size}]"),
            Dim::Var(_) => format!("Vec<{t}>"),
        };
    }
    t
}

fn leaf_default(m: &Member) -> String {
    match &m.ty {
        TypeRef::Prim(Prim::String) => "String::new()".into(),
        TypeRef::Prim(Prim::Boolean) => "false".into(),
        TypeRef::Prim(Prim::Float | Prim::Double) => "0.0".into(),
        TypeRef::Prim(_) => "0".into(),
        TypeRef::Struct(_) => "Default::default()".into(),
    }
}

fn default_from(m: &Member, k: usize) -> String {
    let mut e = leaf_default(m);
    for d in m.dims[k..].iter().rev() {
        e = match d {
            Dim::Const { .. } => format!("core::array::from_fn(|_| {e})"),
            Dim::Var(_) => "Vec::new()".into(),
        };
    }
    e
}

/// Suffix of the codec's `put_*`/`get_*` methods: the Rust type name, `string` for strings.
fn prim_fn(p: Prim) -> &'static str {
    match p {
        Prim::String => "string",
        p => p.rust_name(),
    }
}

struct Ctx<'a> {
    schema: &'a Schema,
    out: String,
    depth: usize,
}

impl Ctx<'_> {
    fn line(&mut self, s: &str) {
        for _ in 0..self.depth {
            self.out.push_str("    ");
        }
        self.out.push_str(s);
        self.out.push('\n');
    }

    /// Expression for the minimum bytes of one element below `dims[k..]`, from the literal
    /// sizes and the (already decoded) size members.
    fn elem_min(&self, m: &Member, k: usize) -> String {
        let leaf = match &m.ty {
            TypeRef::Prim(p) => p.wire_size(),
            TypeRef::Struct(t) => self.schema.min_body_size(t),
        };
        let mut f = vec![format!("{leaf}u64")];
        for d in &m.dims[k..] {
            f.push(match d {
                Dim::Const { size, .. } => format!("{size}u64"),
                Dim::Var(n) => format!("s.{}.max(0) as u64", ident(n)),
            });
        }
        let mut e = f[0].clone();
        for x in &f[1..] {
            e = format!("{e}.saturating_mul({x})");
        }
        e
    }
}

fn doc(ctx: &mut Ctx, comment: &Option<String>) {
    if let Some(c) = comment {
        for l in c.lines() {
            ctx.line(&format!("/// {l}"));
        }
    }
}

fn emit_struct(ctx: &mut Ctx, s: &Struct) {
    let full = s.full_name();
    let name = ident(&s.name);
    let fixed = ctx.schema.is_fixed_size(&full);
    let min = ctx.schema.min_body_size(&full);
    doc(ctx, &s.comment);
    ctx.line(&format!(
        "///\n/// LCM type `{full}` (from `{}`).",
        s.source.rsplit('/').next().unwrap_or(&s.source)
    ));
    ctx.line("#[allow(non_camel_case_types)]");
    ctx.line("#[derive(Clone, Debug, PartialEq)]");
    ctx.line(&format!("pub struct {name} {{"));
    ctx.depth += 1;
    for m in &s.members {
        doc(ctx, &m.comment);
        ctx.line(&format!("pub {}: {},", ident(&m.name), type_from(m, 0)));
    }
    ctx.depth -= 1;
    ctx.line("}");
    ctx.line("");
    if !s.consts.is_empty() {
        ctx.line(&format!("impl {name} {{"));
        ctx.depth += 1;
        for c in &s.consts {
            doc(ctx, &c.comment);
            let v = if matches!(c.ty, Prim::Float | Prim::Double)
                && !c.value.contains(['.', 'e', 'E'])
            {
                format!("{}.0", c.value)
            } else {
                c.value.clone()
            };
            ctx.line(&format!(
                "pub const {}: {} = {v};",
                ident(&c.name),
                c.ty.rust_name()
            ));
        }
        ctx.depth -= 1;
        ctx.line("}");
        ctx.line("");
    }
    ctx.line(&format!("impl Default for {name} {{"));
    ctx.line("    fn default() -> Self {");
    ctx.line(&format!("        {name} {{"));
    for m in &s.members {
        ctx.line(&format!(
            "            {}: {},",
            ident(&m.name),
            default_from(m, 0)
        ));
    }
    ctx.line("        }");
    ctx.line("    }");
    ctx.line("}");
    ctx.line("");

    if s.members.is_empty() {
        ctx.line("#[allow(unused_variables)]");
    }
    ctx.line(&format!("impl crate::codec::Message for {name} {{"));
    ctx.depth += 1;
    ctx.line(&format!("const TYPE_NAME: &'static str = \"{full}\";"));
    ctx.line(&format!(
        "const BASE_HASH: u64 = {:#018x};",
        base_hash(ctx.schema, &full)
    ));
    ctx.line(&format!(
        "const FINGERPRINT: u64 = {:#018x};",
        fingerprint(ctx.schema, &full)
    ));
    ctx.line(&format!("const MIN_BODY_SIZE: usize = {min};"));
    ctx.line(&format!(
        "const FIXED_BODY_SIZE: Option<usize> = {};",
        if fixed {
            format!("Some({min})")
        } else {
            "None".into()
        }
    ));
    // body_size
    ctx.line("#[inline]");
    ctx.line("fn body_size(&self) -> usize {");
    ctx.depth += 1;
    if fixed {
        ctx.line(&format!("{min}"));
    } else {
        ctx.line("let mut n = 0usize;");
        for m in &s.members {
            emit_size(ctx, m);
        }
        ctx.line("n");
    }
    ctx.depth -= 1;
    ctx.line("}");
    // encode
    ctx.line("#[inline]");
    ctx.line("fn encode_body(&self, w: &mut crate::codec::Encoder<'_>) -> Result<(), crate::codec::EncodeError> {");
    ctx.depth += 1;
    for m in &s.members {
        emit_encode(ctx, m, &format!("self.{}", ident(&m.name)), false, 0);
    }
    ctx.line("Ok(())");
    ctx.depth -= 1;
    ctx.line("}");
    // decode
    ctx.line("#[inline]");
    ctx.line("fn decode_body(r: &mut crate::codec::Decoder<'_>) -> Result<Self, crate::codec::DecodeError> {");
    ctx.depth += 1;
    ctx.line(if s.members.is_empty() {
        "let s = Self::default();"
    } else {
        "let mut s = Self::default();"
    });
    for m in &s.members {
        emit_fill(
            ctx,
            m,
            &format!("s.{}", ident(&m.name)),
            false,
            0,
            Fill::Decode,
        );
    }
    ctx.line("Ok(s)");
    ctx.depth -= 1;
    ctx.line("}");
    ctx.depth -= 1;
    ctx.line("}");
    ctx.line("");

    ctx.line(&format!("impl crate::codec::JsonValue for {name} {{"));
    ctx.depth += 1;
    ctx.line("fn write_json(&self, out: &mut String) {");
    ctx.depth += 1;
    ctx.line("out.push('{');");
    for (i, m) in s.members.iter().enumerate() {
        let sep = if i == 0 { "" } else { "," };
        ctx.line(&format!("out.push_str(\"{sep}\\\"{}\\\":\");", m.name));
        ctx.line(&format!(
            "crate::codec::JsonValue::write_json(&self.{}, out);",
            ident(&m.name)
        ));
    }
    ctx.line("out.push('}');");
    ctx.depth -= 1;
    ctx.line("}");
    ctx.depth -= 1;
    ctx.line("}");
    ctx.line("");
    ctx.line(&format!("impl crate::codec::Introspect for {name} {{"));
    ctx.depth += 1;
    ctx.line("fn sample(rng: &mut crate::codec::SampleRng) -> Self {");
    ctx.depth += 1;
    ctx.line(if s.members.is_empty() {
        "let _ = rng; let s = Self::default();"
    } else {
        "let mut s = Self::default();"
    });
    let sizes = s.size_members();
    for m in &s.members {
        if sizes.contains(&m.name.as_str()) {
            ctx.line(&format!(
                "s.{} = rng.small_len() as {};",
                ident(&m.name),
                elem_type(m)
            ));
        } else {
            emit_fill(
                ctx,
                m,
                &format!("s.{}", ident(&m.name)),
                false,
                0,
                Fill::Sample,
            );
        }
    }
    ctx.line("s");
    ctx.depth -= 1;
    ctx.line("}");
    ctx.depth -= 1;
    ctx.line("}");
    ctx.line("");
}

fn var_len(d: &Dim) -> Option<String> {
    match d {
        Dim::Var(n) => Some(format!("self.{}", ident(n))),
        Dim::Const { .. } => None,
    }
}

fn emit_size(ctx: &mut Ctx, m: &Member) {
    let leaf_fixed = match &m.ty {
        TypeRef::Prim(p) => (*p != Prim::String).then(|| p.wire_size()),
        TypeRef::Struct(t) => ctx
            .schema
            .is_fixed_size(t)
            .then(|| ctx.schema.min_body_size(t)),
    };
    if let Some(each) = leaf_fixed {
        let mut factors = vec![each.to_string()];
        for d in &m.dims {
            factors.push(match d {
                Dim::Const { size, .. } => size.to_string(),
                Dim::Var(_) => format!("({}.max(0) as usize)", var_len(d).unwrap_or_default()),
            });
        }
        ctx.line(&format!("n += {};", factors.join(" * ")));
        return;
    }
    // Strings or variable-size structs: visit every element.
    let mut expr = format!("self.{}", ident(&m.name));
    let opened = m.dims.len();
    for k in 0..opened {
        ctx.line(&format!("for v{k} in {expr}.iter() {{"));
        ctx.depth += 1;
        expr = format!("v{k}");
    }
    let leaf = match &m.ty {
        TypeRef::Prim(_) => format!("n += 5 + {expr}.len();"),
        _ if opened > 0 => format!("n += crate::codec::Message::body_size({expr});"),
        _ => format!("n += crate::codec::Message::body_size(&{expr});"),
    };
    ctx.line(&leaf);
    for _ in 0..opened {
        ctx.depth -= 1;
        ctx.line("}");
    }
}

fn emit_encode(ctx: &mut Ctx, m: &Member, expr: &str, is_ref: bool, k: usize) {
    let field = &m.name;
    if k < m.dims.len() {
        if let Some(len) = var_len(&m.dims[k]) {
            ctx.line(&format!(
                "crate::codec::check_len(\"{field}\", {len} as i64, {expr}.len())?;"
            ));
        }
        let numeric_leaf = matches!(m.ty, TypeRef::Prim(p) if p != Prim::String);
        if k + 1 == m.dims.len() && numeric_leaf {
            if let TypeRef::Prim(p) = m.ty {
                ctx.line(&format!("w.put_{}_slice(&{expr}[..])?;", prim_fn(p)));
            }
            return;
        }
        ctx.line(&format!("for v{k} in {expr}.iter() {{"));
        ctx.depth += 1;
        emit_encode(ctx, m, &format!("v{k}"), true, k + 1);
        ctx.depth -= 1;
        ctx.line("}");
        return;
    }
    match &m.ty {
        TypeRef::Prim(Prim::String) => {
            let e = if is_ref {
                expr.to_string()
            } else {
                format!("&{expr}")
            };
            ctx.line(&format!("w.put_string({e})?;"));
        }
        TypeRef::Prim(p) => {
            let e = if is_ref {
                format!("*{expr}")
            } else {
                expr.to_string()
            };
            ctx.line(&format!("w.put_{}({e})?;", prim_fn(*p)));
        }
        TypeRef::Struct(_) => {
            let e = if is_ref {
                expr.to_string()
            } else {
                format!("&{expr}")
            };
            ctx.line(&format!("crate::codec::Message::encode_body({e}, w)?;"));
        }
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Fill {
    Decode,
    Sample,
}

/// Decode (or sample) into the place `expr`, sizing variable dimensions from their size
/// members (already filled, as they are declared earlier).
fn emit_fill(ctx: &mut Ctx, m: &Member, expr: &str, is_ref: bool, k: usize, fill: Fill) {
    if k < m.dims.len() {
        if let Dim::Var(n) = &m.dims[k] {
            let len = match fill {
                Fill::Decode => format!(
                    "r.dim(\"{}\", s.{} as i64, {})?",
                    m.name,
                    ident(n),
                    ctx.elem_min(m, k + 1)
                ),
                Fill::Sample => format!("s.{}.max(0) as usize", ident(n)),
            };
            ctx.line(&format!("let n{k} = {len};"));
            ctx.line(&format!(
                "{expr}.resize_with(n{k}, || {});",
                default_from(m, k + 1)
            ));
        }
        let numeric_leaf = matches!(m.ty, TypeRef::Prim(p) if p != Prim::String);
        if fill == Fill::Decode && k + 1 == m.dims.len() && numeric_leaf {
            if let TypeRef::Prim(p) = m.ty {
                ctx.line(&format!("r.get_{}_into(&mut {expr}[..])?;", prim_fn(p)));
            }
            return;
        }
        ctx.line(&format!("for v{k} in {expr}.iter_mut() {{"));
        ctx.depth += 1;
        emit_fill(ctx, m, &format!("v{k}"), true, k + 1, fill);
        ctx.depth -= 1;
        ctx.line("}");
        return;
    }
    let value = match (fill, &m.ty) {
        (Fill::Decode, TypeRef::Prim(p)) => format!("r.get_{}()?", prim_fn(*p)),
        (Fill::Decode, TypeRef::Struct(t)) => format!("r.nested::<crate::{}>()?", rust_path(t)),
        (Fill::Sample, TypeRef::Struct(t)) => format!("rng.nested::<crate::{}>()", rust_path(t)),
        (Fill::Sample, _) => "crate::codec::Introspect::sample(rng)".to_string(),
    };
    let place = if is_ref {
        format!("*{expr}")
    } else {
        expr.to_string()
    };
    ctx.line(&format!("{place} = {value};"));
}

/// Generate the Rust source for every struct of the schema, nested in `pub mod` blocks per
/// package component.
pub fn emit_rust(schema: &Schema) -> String {
    // package path -> structs
    let mut by_pkg: BTreeMap<Vec<String>, Vec<&Struct>> = BTreeMap::new();
    for s in schema.structs.values() {
        let path: Vec<String> = if s.package.is_empty() {
            vec![]
        } else {
            s.package.split('.').map(String::from).collect()
        };
        by_pkg.entry(path).or_default().push(s);
    }
    let mut ctx = Ctx {
        schema,
        out: String::new(),
        depth: 0,
    };
    ctx.line("// Generated by lcmtypes/gen (the project's lcm-gen for Rust). Do not edit.");
    let mut open: Vec<String> = Vec::new();
    for (path, structs) in &by_pkg {
        let common = open
            .iter()
            .zip(path.iter())
            .take_while(|(a, b)| a == b)
            .count();
        while open.len() > common {
            open.pop();
            ctx.depth -= 1;
            ctx.line("}");
        }
        for p in &path[common..] {
            ctx.line(&format!(
                "/// LCM package `{}`.",
                path[..=open.len()].join(".")
            ));
            ctx.line("#[allow(clippy::all)]");
            ctx.line(&format!("pub mod {} {{", ident(p)));
            ctx.depth += 1;
            open.push(p.clone());
        }
        for s in structs {
            emit_struct(&mut ctx, s);
        }
    }
    while open.pop().is_some() {
        ctx.depth -= 1;
        ctx.line("}");
    }
    ctx.line(
        "/// The schema of every generated type as JSON (name -> members with type and dims), for",
    );
    ctx.line("/// tools in other languages that build instances, such as the interop tests.");
    let _ = writeln!(
        ctx.out,
        "pub const SCHEMA_JSON: &str = {:?};",
        schema_json(schema)
    );
    // Registry of every type.
    ctx.line("/// Every generated type, for tools that work by name or fingerprint.");
    ctx.line("pub static ALL_TYPES: &[crate::codec::TypeInfo] = &[");
    for s in schema.structs.values() {
        let _ = writeln!(
            ctx.out,
            "    crate::codec::TypeInfo::of::<crate::{}>(),",
            rust_path(&s.full_name())
        );
    }
    ctx.line("];");
    ctx.out
}

/// JSON description of the schema: `{"pkg.name": [{"name", "type", "dims": [int | "member"]}]}`.
pub fn schema_json(schema: &Schema) -> String {
    let mut out = String::from("{");
    for (i, (name, s)) in schema.structs.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        let _ = write!(out, "\"{name}\":[");
        for (j, m) in s.members.iter().enumerate() {
            if j > 0 {
                out.push(',');
            }
            let ty = match &m.ty {
                TypeRef::Prim(p) => p.lcm_name().to_string(),
                TypeRef::Struct(t) => t.clone(),
            };
            let dims: Vec<String> = m
                .dims
                .iter()
                .map(|d| match d {
                    Dim::Const { size, .. } => size.to_string(),
                    Dim::Var(n) => format!("\"{n}\""),
                })
                .collect();
            let _ = write!(
                out,
                "{{\"name\":\"{}\",\"type\":\"{ty}\",\"dims\":[{}]}}",
                m.name,
                dims.join(",")
            );
        }
        out.push(']');
    }
    out.push('}');
    out
}
