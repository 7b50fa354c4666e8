//! Generates the liblcm bindings with bindgen against Debian's liblcm-dev 1.3.1 headers and
//! links `-llcm` directly (`lcm.pc` requires glib's .pc files, which liblcm-dev does not pull in).

use std::path::PathBuf;

fn main() {
    println!("cargo:rerun-if-changed=src/lcm/wrapper.h");
    let bindings = bindgen::Builder::default()
        .header("src/lcm/wrapper.h")
        .allowlist_function("lcm_.*")
        .allowlist_type("lcm_.*")
        .allowlist_var("LCM_.*")
        .generate()
        .unwrap_or_else(|e| {
            panic!("bindgen over <lcm/lcm.h> failed ({e}); install liblcm-dev and libclang-dev")
        });
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("OUT_DIR"));
    bindings
        .write_to_file(out.join("lcm_bindings.rs"))
        .expect("writing lcm_bindings.rs");
    println!("cargo:rustc-link-lib=dylib=lcm");
}
