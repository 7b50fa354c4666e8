//! Generates the Rust codecs of `lcm/*.lcm` (and of the test-only `tests/lcm/*.lcm`) with the
//! in-repo generator in `codegen/`.

#[allow(dead_code)]
#[path = "codegen/mod.rs"]
mod codegen;

use std::path::{Path, PathBuf};

fn sources(dir: &Path) -> Vec<codegen::Source> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("reading {}: {e}", dir.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "lcm"))
        .collect();
    paths.sort();
    paths
        .into_iter()
        .map(|p| {
            println!("cargo:rerun-if-changed={}", p.display());
            codegen::Source {
                name: p
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default(),
                text: std::fs::read_to_string(&p)
                    .unwrap_or_else(|e| panic!("reading {}: {e}", p.display())),
            }
        })
        .collect()
}

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("CARGO_MANIFEST_DIR"));
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("OUT_DIR"));
    println!("cargo:rerun-if-changed=codegen");
    println!("cargo:rerun-if-changed=lcm");
    println!("cargo:rerun-if-changed=tests/lcm");
    let opts = codegen::EmitOptions {
        runtime: "::agrinav_lcm_types::lcm::codec".into(),
        extern_root: "::agrinav_lcm_types::lcm".into(),
    };
    let product = sources(&root.join("lcm"));
    let code = codegen::generate(&product, &[], &opts).unwrap_or_else(|e| panic!("{e}"));
    std::fs::write(out.join("lcm_types.rs"), code).expect("writing lcm_types.rs");
    // Test-only types (every language feature, cross-package references into `lcm/`).
    let test = sources(&root.join("tests/lcm"));
    let code = codegen::generate(&test, &product, &opts).unwrap_or_else(|e| panic!("{e}"));
    std::fs::write(out.join("lcm_test_types.rs"), code).expect("writing lcm_test_types.rs");
}
