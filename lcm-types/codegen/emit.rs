//! Rust emitter: one module per LCM package, one struct per LCM struct, with encode, decode,
//! size and fingerprint through the runtime trait `LcmType` (in `agrinav_lcm_types::lcm::codec`).
//!
//! Mapping: `int8_t`..`int64_t` -> `i8`..`i64`, `byte` -> `u8`, `float` -> `f32`, `double` ->
//! `f64`, `string` -> `String`, `boolean` -> `bool`; a constant dimension `[N]` -> `[T; N]`, a
//! variable one -> `Vec<T>` (outermost dimension first); struct and field names are kept as
//! written in the `.lcm` file (so `bot_core::planar_lidar_t` reads like every other lcm-gen
//! language), with `r#` or a trailing `_` for Rust keywords.

use super::ast::{ConstValue, Dimension, Member, MemberType, Primitive, Struct, TypeName};
use super::hash;
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// Where the generated code finds things outside the generated file.
#[derive(Debug, Clone)]
pub struct EmitOptions {
    /// Path of the runtime module (holding `LcmType`, `Reader`, `Writer`, the errors).
    pub runtime: String,
    /// Path under which packages that are parsed but not emitted live (their generated code
    /// is elsewhere), e.g. `::agrinav_lcm_types::lcm`.
    pub extern_root: String,
}

const RUST_KEYWORDS: &[&str] = &[
    "as", "break", "const", "continue", "else", "enum", "extern", "false", "fn", "for", "if",
    "impl", "in", "let", "loop", "match", "mod", "move", "mut", "pub", "ref", "return", "static",
    "struct", "trait", "true", "type", "unsafe", "use", "where", "while", "async", "await", "dyn",
    "abstract", "become", "box", "do", "final", "macro", "override", "priv", "typeof", "unsized",
    "virtual", "yield", "try", "gen",
];

/// A Rust identifier for an LCM name: keywords become raw identifiers, and the four that cannot
/// be raw get a trailing underscore.
pub fn rust_ident(name: &str) -> String {
    match name {
        "self" | "Self" | "super" | "crate" | "_" => format!("{name}_"),
        n if RUST_KEYWORDS.contains(&n) => format!("r#{n}"),
        n => n.to_string(),
    }
}

fn prim_rust(p: Primitive) -> &'static str {
    match p {
        Primitive::Int8 => "i8",
        Primitive::Int16 => "i16",
        Primitive::Int32 => "i32",
        Primitive::Int64 => "i64",
        Primitive::Byte => "u8",
        Primitive::Float => "f32",
        Primitive::Double => "f64",
        Primitive::String => "::std::string::String",
        Primitive::Boolean => "bool",
    }
}

fn prim_read(p: Primitive) -> &'static str {
    match p {
        Primitive::Int8 => "i8",
        Primitive::Int16 => "i16",
        Primitive::Int32 => "i32",
        Primitive::Int64 => "i64",
        Primitive::Byte => "u8",
        Primitive::Float => "f32",
        Primitive::Double => "f64",
        Primitive::String => "string",
        Primitive::Boolean => "boolean",
    }
}

struct Ctx<'a> {
    all: &'a [Struct],
    emitted: &'a [TypeName],
    opts: &'a EmitOptions,
    min_sizes: BTreeMap<TypeName, usize>,
}

impl Ctx<'_> {
    fn type_path(&self, from_pkg: &[String], t: &TypeName) -> String {
        let name = rust_ident(&t.name);
        let pkg: Vec<String> = t.package.iter().map(|p| rust_ident(p)).collect();
        if self.emitted.contains(t) {
            let mut s = String::new();
            for _ in from_pkg {
                s.push_str("super::");
            }
            if s.is_empty() {
                s.push_str("self::");
            }
            for p in &pkg {
                s.push_str(p);
                s.push_str("::");
            }
            s + &name
        } else {
            let mut s = self.opts.extern_root.clone();
            for p in &pkg {
                s.push_str("::");
                s.push_str(p);
            }
            format!("{s}::{name}")
        }
    }

    fn base_type(&self, from_pkg: &[String], ty: &MemberType) -> String {
        match ty {
            MemberType::Primitive(p) => prim_rust(*p).to_string(),
            MemberType::Struct(t) => self.type_path(from_pkg, t),
        }
    }

    fn member_type(&self, from_pkg: &[String], m: &Member, from_dim: usize) -> String {
        let mut t = self.base_type(from_pkg, &m.ty);
        for d in m.dims[from_dim..].iter().rev() {
            t = match d {
                Dimension::Const { size, .. } => format!("[{t}; {size}]"),
                Dimension::Var(_) => format!("::std::vec::Vec<{t}>"),
            };
        }
        t
    }

    fn base_min_size(&self, from_pkg: &[String], ty: &MemberType) -> String {
        match ty {
            MemberType::Primitive(p) => format!("{}usize", p.min_encoded_size()),
            MemberType::Struct(t) => format!(
                "<{} as {}::LcmType>::MIN_ENCODED_SIZE",
                self.type_path(from_pkg, t),
                self.opts.runtime
            ),
        }
    }
}

fn min_size_of(all: &[Struct], t: &TypeName, stack: &mut Vec<TypeName>) -> usize {
    if stack.contains(t) {
        return 0;
    }
    let Some(s) = all.iter().find(|s| &s.name == t) else {
        return 0;
    };
    stack.push(t.clone());
    let mut total = 0usize;
    for m in &s.members {
        let base = match &m.ty {
            MemberType::Primitive(p) => p.min_encoded_size(),
            MemberType::Struct(u) => min_size_of(all, u, stack),
        };
        let mut count = 1usize;
        for d in &m.dims {
            match d {
                Dimension::Const { size, .. } => count = count.saturating_mul(*size),
                Dimension::Var(_) => count = 0,
            }
        }
        total = total.saturating_add(count.saturating_mul(base));
    }
    stack.pop();
    total
}

fn doc_attr(out: &mut String, indent: &str, doc: &str) {
    for line in doc.lines() {
        let line = line.trim();
        let _ = writeln!(out, "{indent}#[doc = {:?}]", format!(" {line}"));
    }
}

/// Emits the Rust source for the structs named in `emit`, resolving references against `all`.
pub fn emit(all: &[Struct], emit: &[TypeName], opts: &EmitOptions) -> String {
    let mut ctx = Ctx {
        all,
        emitted: emit,
        opts,
        min_sizes: BTreeMap::new(),
    };
    for s in all {
        let size = min_size_of(all, &s.name, &mut Vec::new());
        ctx.min_sizes.insert(s.name.clone(), size);
    }
    // Group emitted structs by package, then write a module tree.
    let mut by_pkg: BTreeMap<Vec<String>, Vec<&Struct>> = BTreeMap::new();
    for t in emit {
        if let Some(s) = all.iter().find(|s| &s.name == t) {
            by_pkg.entry(s.name.package.clone()).or_default().push(s);
        }
    }
    let mut out = String::new();
    out.push_str(
        "// @generated by agrinav-lcm-types' LCM generator (lcm-types/codegen). Do not edit.\n\n",
    );
    emit_module(&ctx, &by_pkg, &[], &mut out, 0);
    out
}

fn emit_module(
    ctx: &Ctx<'_>,
    by_pkg: &BTreeMap<Vec<String>, Vec<&Struct>>,
    pkg: &[String],
    out: &mut String,
    depth: usize,
) {
    let indent = "    ".repeat(depth);
    if let Some(structs) = by_pkg.get(pkg) {
        for s in structs {
            emit_struct(ctx, s, out, &indent);
        }
    }
    // Child packages: the next component of every package that extends `pkg`.
    let mut children: Vec<&String> = by_pkg
        .keys()
        .filter(|k| k.len() > pkg.len() && k.starts_with(pkg))
        .map(|k| &k[pkg.len()])
        .collect();
    children.dedup();
    for child in children {
        let mut sub = pkg.to_vec();
        sub.push(child.clone());
        let _ = writeln!(
            out,
            "{indent}#[doc = {:?}]",
            format!(" LCM package `{}`.", sub.join("."))
        );
        let _ = writeln!(out, "{indent}pub mod {} {{", rust_ident(child));
        emit_module(ctx, by_pkg, &sub, out, depth + 1);
        let _ = writeln!(out, "{indent}}}");
    }
}

fn emit_struct(ctx: &Ctx<'_>, s: &Struct, out: &mut String, ind: &str) {
    let rt = &ctx.opts.runtime;
    let pkg = &s.name.package;
    let name = rust_ident(&s.name.name);
    let dotted = s.name.dotted();
    let fp = hash::fingerprint(ctx.all, &s.name);
    let base = hash::base_hash(s);
    let min = ctx.min_sizes.get(&s.name).copied().unwrap_or(0);

    if s.doc.is_empty() {
        let _ = writeln!(out, "{ind}#[doc = {:?}]", format!(" LCM type `{dotted}`."));
    } else {
        doc_attr(out, ind, &s.doc);
        let _ = writeln!(out, "{ind}#[doc = \"\"]");
        let _ = writeln!(
            out,
            "{ind}#[doc = {:?}]",
            format!(" LCM type `{dotted}` (from `{}`).", s.source)
        );
    }
    let _ = writeln!(out, "{ind}#[allow(non_camel_case_types, non_snake_case)]");
    let fixed = s
        .members
        .iter()
        .any(|m| m.dims.iter().any(|d| matches!(d, Dimension::Const { .. })));
    if fixed {
        let _ = writeln!(out, "{ind}#[derive(Debug, Clone, PartialEq)]");
    } else {
        let _ = writeln!(out, "{ind}#[derive(Debug, Clone, PartialEq, Default)]");
    }
    let _ = writeln!(out, "{ind}pub struct {name} {{");
    for m in &s.members {
        if m.doc.is_empty() {
            let _ = writeln!(
                out,
                "{ind}    #[doc = {:?}]",
                format!(" LCM member `{}`.", m.name)
            );
        } else {
            doc_attr(out, &format!("{ind}    "), &m.doc);
        }
        let _ = writeln!(
            out,
            "{ind}    pub {}: {},",
            rust_ident(&m.name),
            ctx.member_type(pkg, m, 0)
        );
    }
    let _ = writeln!(out, "{ind}}}\n");

    // Constants.
    if !s.constants.is_empty() {
        let _ = writeln!(out, "{ind}#[allow(non_camel_case_types, non_snake_case)]");
        let _ = writeln!(out, "{ind}impl {name} {{");
        for c in &s.constants {
            if c.doc.is_empty() {
                let _ = writeln!(
                    out,
                    "{ind}    #[doc = {:?}]",
                    format!(" `{} = {}`", c.name, c.text)
                );
            } else {
                doc_attr(out, &format!("{ind}    "), &c.doc);
            }
            let value = match (&c.value, c.ty) {
                (ConstValue::Int(v), _) => v.to_string(),
                (ConstValue::Float(v), Primitive::Float) => format!("{:?}", *v as f32),
                (ConstValue::Float(v), _) => format!("{v:?}"),
            };
            let _ = writeln!(
                out,
                "{ind}    pub const {}: {} = {value};",
                rust_ident(&c.name),
                prim_rust(c.ty)
            );
        }
        let _ = writeln!(out, "{ind}}}\n");
    }

    // Default (by hand when fixed arrays are present: `[T; N]` is Default only up to N = 32).
    if fixed {
        let _ = writeln!(out, "{ind}impl ::core::default::Default for {name} {{");
        let _ = writeln!(out, "{ind}    fn default() -> Self {{");
        let _ = writeln!(out, "{ind}        Self {{");
        for m in &s.members {
            let _ = writeln!(
                out,
                "{ind}            {}: {},",
                rust_ident(&m.name),
                default_expr(m, 0)
            );
        }
        let _ = writeln!(out, "{ind}        }}");
        let _ = writeln!(out, "{ind}    }}");
        let _ = writeln!(out, "{ind}}}\n");
    }

    // LcmType.
    let _ = writeln!(out, "{ind}impl {rt}::LcmType for {name} {{");
    let _ = writeln!(out, "{ind}    const LCM_NAME: &'static str = {dotted:?};");
    let _ = writeln!(out, "{ind}    const FINGERPRINT: u64 = {fp:#018x};");
    let _ = writeln!(out, "{ind}    const BASE_HASH: u64 = {base:#018x};");
    let _ = writeln!(out, "{ind}    const MIN_ENCODED_SIZE: usize = {min};");
    // encode_body
    let _ = writeln!(
        out,
        "{ind}    fn encode_body(&self, w: &mut {rt}::Writer<'_>) -> ::core::result::Result<(), {rt}::EncodeError> {{"
    );
    for m in &s.members {
        let field = format!("{dotted}.{}", m.name);
        let access = format!("self.{}", rust_ident(&m.name));
        let mut body = String::new();
        encode_stmt(
            ctx,
            m,
            0,
            &access,
            false,
            &field,
            &mut body,
            &format!("{ind}        "),
        );
        out.push_str(&body);
    }
    let _ = writeln!(out, "{ind}        Ok(())");
    let _ = writeln!(out, "{ind}    }}");
    // decode_body
    let _ = writeln!(
        out,
        "{ind}    fn decode_body(r: &mut {rt}::Reader<'_>) -> ::core::result::Result<Self, {rt}::DecodeError> {{"
    );
    let _ = writeln!(out, "{ind}        r.enter({dotted:?})?;");
    for m in &s.members {
        let field = format!("{dotted}.{}", m.name);
        let expr = decode_expr(ctx, s, m, 0, &field);
        let _ = writeln!(
            out,
            "{ind}        let f_{}: {} = {expr};",
            m.name,
            ctx.member_type(pkg, m, 0)
        );
    }
    let _ = writeln!(out, "{ind}        r.leave();");
    let _ = writeln!(out, "{ind}        Ok(Self {{");
    for m in &s.members {
        let _ = writeln!(
            out,
            "{ind}            {}: f_{},",
            rust_ident(&m.name),
            m.name
        );
    }
    let _ = writeln!(out, "{ind}        }})");
    let _ = writeln!(out, "{ind}    }}");
    // body_size
    let _ = writeln!(out, "{ind}    fn body_size(&self) -> usize {{");
    if s.members.is_empty() {
        let _ = writeln!(out, "{ind}        0");
    }
    for (i, m) in s.members.iter().enumerate() {
        let access = format!("self.{}", rust_ident(&m.name));
        let op = if i == 0 { "        " } else { "            + " };
        let _ = writeln!(out, "{ind}{op}{}", size_expr(rt, m, 0, &access, false));
    }
    let _ = writeln!(out, "{ind}    }}");
    let _ = writeln!(out, "{ind}}}\n");
}

fn default_expr(m: &Member, idx: usize) -> String {
    if idx == m.dims.len() {
        return "::core::default::Default::default()".into();
    }
    match &m.dims[idx] {
        Dimension::Const { .. } => {
            format!("::core::array::from_fn(|_| {})", default_expr(m, idx + 1))
        }
        Dimension::Var(_) => "::std::vec::Vec::new()".into(),
    }
}

/// Writes the statements encoding `access` (a place, or a reference when `is_ref`), which holds
/// the member's value from dimension `idx` inwards.
#[allow(clippy::too_many_arguments)]
fn encode_stmt(
    ctx: &Ctx<'_>,
    m: &Member,
    idx: usize,
    access: &str,
    is_ref: bool,
    field: &str,
    out: &mut String,
    ind: &str,
) {
    if idx == m.dims.len() {
        let line = match &m.ty {
            MemberType::Primitive(Primitive::String) => {
                let v = if is_ref {
                    access.to_string()
                } else {
                    format!("&{access}")
                };
                format!("w.string({field:?}, {v})?;")
            }
            MemberType::Primitive(p) => {
                let v = if is_ref {
                    format!("*{access}")
                } else {
                    access.to_string()
                };
                format!("w.{}({v});", prim_read(*p))
            }
            MemberType::Struct(_) => {
                format!(
                    "{}::LcmType::encode_body({}{access}, w)?;",
                    ctx.opts.runtime,
                    if is_ref { "" } else { "&" }
                )
            }
        };
        let _ = writeln!(out, "{ind}{line}");
        return;
    }
    if let Dimension::Var(var) = &m.dims[idx] {
        let _ = writeln!(
            out,
            "{ind}w.check_len({field:?}, i64::from(self.{}), {access}.len())?;",
            rust_ident(var)
        );
    }
    if idx + 1 == m.dims.len() && m.ty == MemberType::Primitive(Primitive::Byte) {
        let _ = writeln!(out, "{ind}w.bytes(&{access}[..]);");
        return;
    }
    let var = format!("e{idx}");
    let iter = if is_ref {
        access.to_string()
    } else {
        format!("&{access}")
    };
    let _ = writeln!(out, "{ind}for {var} in {iter} {{");
    encode_stmt(
        ctx,
        m,
        idx + 1,
        &var,
        true,
        field,
        out,
        &format!("{ind}    "),
    );
    let _ = writeln!(out, "{ind}}}");
}

fn decode_expr(ctx: &Ctx<'_>, s: &Struct, m: &Member, idx: usize, field: &str) -> String {
    let pkg = &s.name.package;
    let rt = &ctx.opts.runtime;
    if idx == m.dims.len() {
        return match &m.ty {
            MemberType::Primitive(Primitive::String) => format!("r.string({field:?})?"),
            MemberType::Primitive(p) => format!("r.{}({field:?})?", prim_read(*p)),
            MemberType::Struct(t) => format!(
                "<{} as {rt}::LcmType>::decode_body(r)?",
                ctx.type_path(pkg, t)
            ),
        };
    }
    let innermost_bytes = idx + 1 == m.dims.len() && m.ty == MemberType::Primitive(Primitive::Byte);
    match &m.dims[idx] {
        Dimension::Const { size, .. } => {
            if innermost_bytes {
                format!(
                    "{{ let mut a = [0u8; {size}]; a.copy_from_slice(r.bytes({field:?}, {size})?); a }}"
                )
            } else {
                format!(
                    "{{ let mut a: {} = ::core::array::from_fn(|_| ::core::default::Default::default()); \
                     for slot in a.iter_mut() {{ *slot = {}; }} a }}",
                    ctx.member_type(pkg, m, idx),
                    decode_expr(ctx, s, m, idx + 1, field)
                )
            }
        }
        Dimension::Var(var) => {
            // Smallest number of bytes one element of this dimension can take: inner dimensions
            // (constant, or variable with their already-decoded length) times the base size.
            let mut elem_min = ctx.base_min_size(pkg, &m.ty);
            for d in &m.dims[idx + 1..] {
                match d {
                    Dimension::Const { size, .. } => {
                        elem_min = format!("({elem_min}).saturating_mul({size})")
                    }
                    Dimension::Var(v) => {
                        elem_min = format!(
                            "({elem_min}).saturating_mul(usize::try_from(f_{v}).unwrap_or(0))"
                        )
                    }
                }
            }
            let len = format!("r.array_len({field:?}, i64::from(f_{var}), {elem_min})?");
            if innermost_bytes {
                format!("{{ let n = {len}; r.bytes({field:?}, n)?.to_vec() }}")
            } else {
                format!(
                    "{{ let n = {len}; let mut v = ::std::vec::Vec::with_capacity(n); \
                     for _ in 0..n {{ v.push({}); }} v }}",
                    decode_expr(ctx, s, m, idx + 1, field)
                )
            }
        }
    }
}

fn size_expr(rt: &str, m: &Member, idx: usize, access: &str, is_ref: bool) -> String {
    if idx == m.dims.len() {
        return match &m.ty {
            MemberType::Primitive(Primitive::String) => format!("5 + {access}.len()"),
            MemberType::Primitive(p) => p.min_encoded_size().to_string(),
            MemberType::Struct(_) => format!(
                "{rt}::LcmType::body_size({}{access})",
                if is_ref { "" } else { "&" }
            ),
        };
    }
    if let MemberType::Primitive(p) = m.ty
        && p != Primitive::String
        && idx + 1 == m.dims.len()
    {
        return match p.min_encoded_size() {
            1 => format!("{access}.len()"),
            n => format!("{access}.len() * {n}"),
        };
    }
    if idx + 1 == m.dims.len() && matches!(m.ty, MemberType::Struct(_)) {
        return format!("{access}.iter().map({rt}::LcmType::body_size).sum::<usize>()");
    }
    let var = format!("e{idx}");
    format!(
        "{access}.iter().map(|{var}| {}).sum::<usize>()",
        size_expr(rt, m, idx + 1, &var, true)
    )
}
