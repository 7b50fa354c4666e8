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
