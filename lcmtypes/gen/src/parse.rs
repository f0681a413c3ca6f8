//! Tokenizer and parser for the LCM type language of lcm-gen 1.3.1.
//!
//! Grammar (lcmgen.c `parse_lcm`, `parse_struct`, `parse_member`, `parse_const`):
//! ```text
//! file    := [ "package" NAME ";" ] { struct }
//! struct  := "struct" NAME "{" { const | member } "}"
//! const   := "const" PRIM NAME "=" VALUE { "," NAME "=" VALUE } ";"
//! member  := TYPE NAME { "[" DIM "]" } { "," NAME { "[" DIM "]" } } ";"
//! DIM     := integer literal | name of an earlier integer member
//! ```

use crate::ast::{Const, Dim, Member, Prim, Struct, TypeRef};
use std::fmt;

/// A parse or validation error with its source file and line.
#[derive(Debug, Clone)]
pub struct ParseError {
    pub file: String,
    pub line: usize,
    pub message: String,
}

impl ParseError {
    pub(crate) fn new(file: &str, line: usize, message: String) -> Self {
        ParseError {
            file: file.to_string(),
            line,
            message,
        }
    }
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: {}", self.file, self.line, self.message)
    }
}

impl std::error::Error for ParseError {}

#[derive(Debug, Clone)]
struct Tok {
    text: String,
    line: usize,
    /// The comment block that ended just before this token, if any.
    comment: Option<String>,
}

fn tokenize(file: &str, src: &str) -> Result<Vec<Tok>, ParseError> {
    let b = src.as_bytes();
    let mut i = 0;
    let mut line = 1;
    let mut toks = Vec::new();
    let mut comment: Option<String> = None;
    while i < b.len() {
        let c = b[i];
        if c == b'\n' {
            line += 1;
            i += 1;
        } else if c.is_ascii_whitespace() {
            i += 1;
        } else if b[i..].starts_with(b"//") {
            let end = src[i..].find('\n').map(|e| i + e).unwrap_or(b.len());
            let text = src[i + 2..end].trim_start_matches('/').trim();
            push_comment(&mut comment, text);
            i = end;
        } else if b[i..].starts_with(b"/*") {
            let end = src[i + 2..]
                .find("*/")
                .map(|e| i + 2 + e)
                .ok_or_else(|| ParseError::new(file, line, "unterminated /* comment".into()))?;
            for l in src[i + 2..end].lines() {
                push_comment(&mut comment, l.trim().trim_start_matches('*').trim());
            }
            line += src[i..end].matches('\n').count();
            i = end + 2;
        } else if c.is_ascii_alphanumeric() || c == b'_' || c == b'.' || c == b'-' {
            // As lcm-gen 1.3.1's tokenizer: '-' may start a literal or follow an exponent
            // 'e'; '+' is not a token character (`6.02e+23` is rejected there too).
            let start = i;
            while i < b.len() {
                let d = b[i];
                let exp_sign = d == b'-'
                    && i > start
                    && matches!(b[i - 1], b'e' | b'E')
                    && b[start].is_ascii_digit();
                if d.is_ascii_alphanumeric() || d == b'_' || d == b'.' || exp_sign || i == start {
                    i += 1;
                } else {
                    break;
                }
            }
            toks.push(Tok {
                text: src[start..i].to_string(),
                line,
                comment: comment.take(),
            });
        } else if b"{}[];,=".contains(&c) {
            toks.push(Tok {
                text: (c as char).to_string(),
                line,
                comment: comment.take(),
            });
            i += 1;
        } else {
            let ch = src[i..].chars().next().unwrap_or('?');
            return Err(ParseError::new(
                file,
                line,
                format!("unexpected character {ch:?}"),
            ));
        }
    }
    Ok(toks)
}

fn push_comment(comment: &mut Option<String>, text: &str) {
    match comment {
        Some(c) => {
            c.push('\n');
            c.push_str(text);
        }
        None => *comment = Some(text.to_string()),
    }
}

struct Parser<'a> {
    file: &'a str,
    toks: Vec<Tok>,
    pos: usize,
}

impl<'a> Parser<'a> {
    fn err<T>(&self, msg: impl Into<String>) -> Result<T, ParseError> {
        let line = self
            .toks
            .get(self.pos)
            .or(self.toks.last())
            .map(|t| t.line)
            .unwrap_or(0);
        Err(ParseError::new(self.file, line, msg.into()))
    }

    fn peek(&self) -> Option<&str> {
        self.toks.get(self.pos).map(|t| t.text.as_str())
    }

    fn next(&mut self) -> Result<Tok, ParseError> {
        match self.toks.get(self.pos) {
            Some(t) => {
                self.pos += 1;
                Ok(t.clone())
            }
            None => self.err("unexpected end of file"),
        }
    }

    fn expect(&mut self, s: &str) -> Result<(), ParseError> {
        let t = self.next()?;
        if t.text != s {
            self.pos -= 1;
            return self.err(format!("expected '{s}', found '{}'", t.text));
        }
        Ok(())
    }

    fn ident(&mut self, what: &str) -> Result<Tok, ParseError> {
        let t = self.next()?;
        if !is_ident(&t.text) {
            self.pos -= 1;
            return self.err(format!("expected {what}, found '{}'", t.text));
        }
        Ok(t)
    }
}

fn is_ident(s: &str) -> bool {
    let mut c = s.chars();
    matches!(c.next(), Some(ch) if ch.is_ascii_alphabetic() || ch == '_')
        && c.all(|ch| ch.is_ascii_alphanumeric() || ch == '_')
}

fn is_type_name(s: &str) -> bool {
    !s.is_empty() && s.split('.').all(is_ident)
}

/// Parse one `.lcm` file into its structs (type references not yet checked across files).
pub fn parse_file(file: &str, src: &str) -> Result<Vec<Struct>, ParseError> {
    let mut p = Parser {
        file,
        toks: tokenize(file, src)?,
        pos: 0,
    };
    let mut package = String::new();
    let mut out = Vec::new();
    while let Some(t) = p.peek() {
        match t {
            "package" => {
                p.pos += 1;
                let name = p.next()?;
                if !is_type_name(&name.text) {
                    return p.err(format!("bad package name '{}'", name.text));
                }
                package = name.text;
                p.expect(";")?;
            }
            "struct" => {
                let comment = p.toks[p.pos].comment.clone();
                p.pos += 1;
                out.push(parse_struct(&mut p, &package, comment)?);
            }
            "enum" => return p.err("enums are deprecated in LCM and not supported; use const"),
            other => return p.err(format!("expected 'package' or 'struct', found '{other}'")),
        }
    }
    Ok(out)
}

fn parse_struct(
    p: &mut Parser,
    package: &str,
    comment: Option<String>,
) -> Result<Struct, ParseError> {
    let name = p.ident("struct name")?.text;
    p.expect("{")?;
    let mut s = Struct {
        package: package.to_string(),
        name,
        members: Vec::new(),
        consts: Vec::new(),
        comment,
        source: p.file.to_string(),
    };
    loop {
        match p.peek() {
            Some("}") => {
                p.pos += 1;
                break;
            }
            Some("const") => parse_const(p, &mut s)?,
            Some(_) => parse_member(p, &mut s)?,
            None => return p.err("unexpected end of file in struct"),
        }
    }
    Ok(s)
}

fn check_new_name(p: &Parser, s: &Struct, name: &str) -> Result<(), ParseError> {
    if s.members.iter().any(|m| m.name == name) || s.consts.iter().any(|c| c.name == name) {
        return p.err(format!("duplicate member name '{name}' in {}", s.name));
    }
    Ok(())
}

fn parse_const(p: &mut Parser, s: &mut Struct) -> Result<(), ParseError> {
    let comment = p.toks[p.pos].comment.clone();
    p.pos += 1;
    let ty_tok = p.next()?;
    let ty = match Prim::from_lcm(&ty_tok.text) {
        Some(t) if t.is_integer() || matches!(t, Prim::Float | Prim::Double) => t,
        _ => return p.err(format!("const of type '{}' is not allowed", ty_tok.text)),
    };
    loop {
        let name = p.ident("const name")?.text;
        check_new_name(p, s, &name)?;
        p.expect("=")?;
        let value = p.next()?.text;
        let ok = if ty.is_integer() {
            parse_int(&value).is_some_and(|v| int_fits(ty, v))
        } else {
            value.parse::<f64>().is_ok()
        };
        if !ok {
            return p.err(format!(
                "bad value '{value}' for const {name} of type {}",
                ty.lcm_name()
            ));
        }
        s.consts.push(Const {
            name,
            ty,
            value,
            comment: comment.clone(),
        });
        match p.next()?.text.as_str() {
            "," => continue,
            ";" => return Ok(()),
            t => return p.err(format!("expected ',' or ';', found '{t}'")),
        }
    }
}

/// An integer literal as `strtoll(s, NULL, 0)` reads it: decimal, `0x` hex or leading-0 octal.
pub fn parse_int(s: &str) -> Option<i128> {
    let (neg, body) = match s.strip_prefix('-') {
        Some(r) => (true, r),
        None => (false, s.strip_prefix('+').unwrap_or(s)),
    };
    let v = if let Some(h) = body.strip_prefix("0x").or_else(|| body.strip_prefix("0X")) {
        i128::from_str_radix(h, 16).ok()?
    } else if body.len() > 1 && body.starts_with('0') {
        i128::from_str_radix(&body[1..], 8).ok()?
    } else {
        body.parse::<i128>().ok()?
    };
    Some(if neg { -v } else { v })
}

fn int_fits(ty: Prim, v: i128) -> bool {
    let bits = match ty {
        Prim::Int8 => 8,
        Prim::Int16 => 16,
        Prim::Int32 => 32,
        _ => 64,
    };
    v >= -(1i128 << (bits - 1)) && v < (1i128 << (bits - 1))
}

fn parse_member(p: &mut Parser, s: &mut Struct) -> Result<(), ParseError> {
    let ty_tok = p.next()?;
    let comment = ty_tok.comment.clone();
    let ty = match Prim::from_lcm(&ty_tok.text) {
        Some(pr) => TypeRef::Prim(pr),
        None if is_type_name(&ty_tok.text) => {
            if ty_tok.text.contains('.') || s.package.is_empty() {
                TypeRef::Struct(ty_tok.text.clone())
            } else {
                TypeRef::Struct(format!("{}.{}", s.package, ty_tok.text))
            }
        }
        None => return p.err(format!("expected a type, found '{}'", ty_tok.text)),
    };
    loop {
        let name = p.ident("member name")?.text;
        check_new_name(p, s, &name)?;
        let mut dims = Vec::new();
        while p.peek() == Some("[") {
            p.pos += 1;
            let d = p.next()?.text;
            if d.as_bytes()[0].is_ascii_digit() {
                match parse_int(&d) {
                    Some(n) if n > 0 && n <= i32::MAX as i128 => dims.push(Dim::Const {
                        text: d,
                        size: n as usize,
                    }),
                    _ => return p.err(format!("constant array size must be > 0, found {d}")),
                }
            } else {
                let size_member = s.members.iter().find(|m| m.name == d);
                match size_member {
                    Some(m)
                        if m.dims.is_empty()
                            && matches!(m.ty, TypeRef::Prim(pr) if pr.is_integer()) =>
                    {
                        dims.push(Dim::Var(d))
                    }
                    Some(_) => {
                        return p.err(format!(
                            "array dimension '{d}' must be a scalar integer member"
                        ))
                    }
                    None => {
                        return p.err(format!(
                            "array dimension '{d}' must be a member declared before '{name}'"
                        ))
                    }
                }
            }
            p.expect("]")?;
        }
        s.members.push(Member {
            name,
            ty: ty.clone(),
            dims,
            comment: comment.clone(),
        });
        match p.next()?.text.as_str() {
            "," => continue,
            ";" => return Ok(()),
            t => return p.err(format!("expected ',' or ';', found '{t}'")),
        }
    }
}
