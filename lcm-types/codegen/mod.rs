//! agrinav's LCM code generator: parses LCM's type language and emits Rust with fingerprints
//! equal to lcm-gen's (lcm-gen has no Rust backend).
//!
//! It has no dependencies so that `build.rs` can include it directly (`#[path]`); the library
//! re-exports it as `agrinav_lcm_types::codegen` for tests and tools. Supported: the nine
//! primitives, strings, constant and variable array dimensions in any combination and number,
//! structs from the same package, other packages and nested packages (`a.b.c_t`), recursive
//! types through variable arrays, constants (integer and floating point, decimal or hex),
//! several members per declaration, and `//` / `/* */` comments (kept as doc comments). Not
//! supported: the deprecated `enum` (rejected with an error).

pub mod ast;
pub mod emit;
pub mod hash;
mod parse;

pub use ast::{Struct, TypeName};
pub use emit::EmitOptions;
pub use parse::ParseError;

/// One `.lcm` source: a name for messages and its text.
#[derive(Debug, Clone)]
pub struct Source {
    /// File name (as shown in errors and docs).
    pub name: String,
    /// File contents.
    pub text: String,
}

/// Parses and resolves all `sources` together (types may refer across files).
pub fn parse_all(sources: &[Source]) -> Result<Vec<Struct>, ParseError> {
    let mut raw = Vec::new();
    for s in sources {
        raw.extend(parse::parse_file(&s.name, &s.text)?);
    }
    parse::resolve(raw)
}

/// Parses `sources` plus `deps` and emits Rust for the types of `sources` only; types of `deps`
/// are referred to under `opts.extern_root`.
pub fn generate(
    sources: &[Source],
    deps: &[Source],
    opts: &EmitOptions,
) -> Result<String, ParseError> {
    let all_sources: Vec<Source> = sources.iter().chain(deps).cloned().collect();
    let all = parse_all(&all_sources)?;
    let own: Vec<TypeName> = all
        .iter()
        .filter(|s| sources.iter().any(|src| src.name == s.source))
        .map(|s| s.name.clone())
        .collect();
    Ok(emit::emit(&all, &own, opts))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn src(name: &str, text: &str) -> Source {
        Source {
            name: name.into(),
            text: text.into(),
        }
    }

    fn fp(files: &[(&str, &str)], ty: &str) -> u64 {
        let sources: Vec<Source> = files.iter().map(|(n, t)| src(n, t)).collect();
        let all = parse_all(&sources).unwrap();
        let t = all.iter().find(|s| s.name.dotted() == ty).unwrap();
        hash::fingerprint(&all, &t.name)
    }

    const IMAGE: &str =
        "package bot_core; struct image_metadata_t { string key; int32_t n; byte value[n]; }
        struct image_t { int64_t utime; int32_t width, height, row_stride, pixelformat, size;
        byte data[size]; int32_t nmetadata; image_metadata_t metadata[nmetadata]; }";

    #[test]
    fn reference_fingerprints() {
        // lcm.md §9: example.fixed_t { double m[3][3]; bot_core.image_t img; } -> 0xaf2168586905e548.
        let fixed = "package example; struct fixed_t { double m[3][3]; bot_core.image_t img; }";
        assert_eq!(
            fp(&[("a", IMAGE), ("b", fixed)], "example.fixed_t"),
            0xaf21_6858_6905_e548
        );
        assert_eq!(
            fp(&[("a", IMAGE)], "bot_core.image_t"),
            0x1473_9ffe_13d5_f5f0
        );
        // The package and struct names do not enter the hash.
        let renamed = "package other; struct renamed_t { double m[3][3]; bot_core.image_t img; }";
        assert_eq!(
            fp(&[("a", IMAGE), ("b", renamed)], "other.renamed_t"),
            0xaf21_6858_6905_e548
        );
    }

    fn err(text: &str) -> String {
        parse_all(&[src("t.lcm", text)]).unwrap_err().to_string()
    }

    #[test]
    fn errors_name_file_line_and_cause() {
        assert_eq!(
            err("package p;\nstruct a { int32_t x[n]; int32_t n; }"),
            "t.lcm:2: unknown variable array index 'n': index variables must be declared before the array"
        );
        assert!(
            err("struct a { float n; int32_t x[n]; }").contains("must be a scalar integer member")
        );
        assert!(err("struct a { int32_t x[0]; }").contains("constant array size must be > 0"));
        assert!(err("struct a { int32_t x; int8_t x; }").contains("duplicate member name 'x'"));
        assert!(err("struct a { const byte Q = 1; }").contains("invalid type for const"));
        assert!(err("struct a { const int8_t Q = 300; }").contains("invalid int8_t literal '300'"));
        assert!(err("struct a { nope_t x; }").contains("unknown type 'nope_t'"));
        assert!(err("struct a { a x; }").contains("contains itself by value"));
        assert!(err("struct a { int32_t x }").contains("expected ',' or ';', found '}'"));
        assert!(err("struct a { /* open").contains("unterminated /* comment"));
        assert!(err("enum e { A = 1 };").contains("enums are not supported"));
        assert!(err("struct a {} struct a {}").contains("defined twice"));
    }

    #[test]
    fn comments_become_docs_and_constants_parse() {
        let all = parse_all(&[src(
            "t.lcm",
            "package p;\n// the type\nstruct a {\n  // above\n  int32_t x; // after\n  \
             const int32_t H = 0x10, N = -2;\n  const double D = 1.5e-3;\n}",
        )])
        .unwrap();
        let s = &all[0];
        assert_eq!(s.doc, "the type");
        assert_eq!(s.members[0].doc, "above\nafter");
        assert_eq!(s.constants[0].value, ast::ConstValue::Int(16));
        assert_eq!(s.constants[1].value, ast::ConstValue::Int(-2));
        assert_eq!(s.constants[2].value, ast::ConstValue::Float(1.5e-3));
    }

    #[test]
    fn keywords_become_raw_identifiers() {
        assert_eq!(emit::rust_ident("type"), "r#type");
        assert_eq!(emit::rust_ident("self"), "self_");
        assert_eq!(emit::rust_ident("utime"), "utime");
    }
}
