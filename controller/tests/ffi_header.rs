//! CI check that `include/agrinav.h` is what cbindgen makes of `src/ffi.rs` today.
//! `AGRINAV_BLESS=1 cargo test -p agrinav-controller --test ffi_header` rewrites it.

use std::path::PathBuf;

#[test]
fn committed_header_matches_cbindgen_output() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(dir.join("cbindgen.toml")).expect("cbindgen.toml");
    let mut generated = Vec::new();
    cbindgen::Builder::new()
        .with_config(config)
        .with_src(dir.join("src/ffi.rs"))
        .generate()
        .expect("cbindgen parses src/ffi.rs")
        .write(&mut generated);
    let generated = String::from_utf8(generated).expect("header is UTF-8");
    let path = dir.join("include/agrinav.h");
    if std::env::var_os("AGRINAV_BLESS").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, &generated).unwrap();
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == generated,
        "{} is out of date with src/ffi.rs; regenerate with \
         `AGRINAV_BLESS=1 cargo test -p agrinav-controller --test ffi_header`",
        path.display()
    );
}
