//! Proof from the outside: `examples/c/agrinav_example.c` compiled with the system C compiler
//! against the committed header and the cdylib, replaying a recorded input sequence; its output
//! must equal the Rust path's bit for bit. The same program runs 10 000 steps under valgrind
//! memcheck, which must report no leak and no invalid access.

mod common;

use agrinav_controller::step::recording;
use std::path::{Path, PathBuf};
use std::process::Command;

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

fn scratch(name: &str) -> PathBuf {
    let dir = common::target_dir().join("agrinav-ffi-c").join(name);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Compiles the example into `dir`, returning the executable.
fn compile_example(dir: &Path) -> PathBuf {
    let exe = dir.join("agrinav_example");
    let lib = common::cdylib_path();
    let out = Command::new("cc")
        .args([
            "-std=c11",
            "-O1",
            "-g",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
            "-I",
        ])
        .arg(workspace().join("controller/include"))
        .arg(workspace().join("examples/c/agrinav_example.c"))
        .arg("-L")
        .arg(lib.parent().unwrap())
        .arg("-lagrinav_controller")
        .arg("-o")
        .arg(&exe)
        .output()
        .expect("system C compiler `cc` runs");
    assert!(
        out.status.success(),
        "cc failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    exe
}

fn run(cmd: &mut Command) -> (String, String) {
    let lib_dir = common::cdylib_path().parent().unwrap().to_path_buf();
    let out = cmd
        .env("LD_LIBRARY_PATH", lib_dir)
        .output()
        .expect("program runs");
    let stdout = String::from_utf8(out.stdout).unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "exit {:?}\n{stderr}", out.status);
    (stdout, stderr)
}

/// The example's lines without its `#` banner.
fn body(stdout: &str) -> String {
    stdout
        .lines()
        .filter(|l| !l.starts_with('#'))
        .flat_map(|l| [l, "\n"])
        .collect()
}

#[test]
fn c_example_matches_the_rust_path_bit_for_bit() {
    let dir = scratch("compare");
    let exe = compile_example(&dir);
    let steps = common::sequence(260, 720, 160, 120);
    let rec = dir.join("steps.bin");
    std::fs::write(&rec, recording::encode(&steps)).unwrap();
    let cfg_text = "[control]\nmax_speed_mps = 0.4\n";
    let cfg_path = dir.join("agrinav.toml");
    std::fs::write(&cfg_path, cfg_text).unwrap();
    let (stdout, _) = run(Command::new(&exe).arg(&rec).arg(&cfg_path));
    assert!(
        stdout.starts_with(&format!("# agrinav {}, ABI 1\n", env!("CARGO_PKG_VERSION"))),
        "{stdout}"
    );
    let cfg = agrinav_controller::Config::from_toml_str(cfg_text).unwrap();
    let expected = common::rust_lines(cfg, &steps, 1);
    let got = body(&stdout);
    assert_eq!(got.lines().count(), steps.len());
    assert!(
        got == expected,
        "C and Rust outputs differ:\n{}",
        first_difference(&got, &expected)
    );
}

#[test]
fn c_example_reports_config_errors_with_the_field_name() {
    let dir = scratch("config-error");
    let exe = compile_example(&dir);
    let rec = dir.join("steps.bin");
    std::fs::write(&rec, recording::encode(&common::sequence(2, 36, 8, 6))).unwrap();
    let cfg_path = dir.join("bad.toml");
    std::fs::write(&cfg_path, "[step]\nperiod_s = 0\n").unwrap();
    let out = Command::new(&exe)
        .arg(&rec)
        .arg(&cfg_path)
        .env("LD_LIBRARY_PATH", common::cdylib_path().parent().unwrap())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(
        String::from_utf8_lossy(&out.stderr),
        "agrinav_create: the configuration was rejected: config: `step.period_s` must be finite \
         and > 0, got 0\n"
    );
}

#[test]
fn valgrind_memcheck_10000_steps_of_the_c_example_is_clean() {
    let dir = scratch("valgrind");
    let exe = compile_example(&dir);
    // 250 steps replayed 40 times = 10 000 steps; small sensors keep valgrind's run short.
    let steps = common::sequence(250, 72, 16, 12);
    let rec = dir.join("steps.bin");
    std::fs::write(&rec, recording::encode(&steps)).unwrap();
    let (stdout, stderr) = run(Command::new("valgrind")
        .args([
            "--tool=memcheck",
            "--error-exitcode=99",
            "--leak-check=full",
            "--errors-for-leak-kinds=definite,indirect,possible",
            "--track-origins=no",
        ])
        .arg(&exe)
        .arg(&rec)
        .arg("")
        .arg("40"));
    assert!(stderr.contains("ERROR SUMMARY: 0 errors"), "{stderr}");
    assert!(
        stderr.contains("definitely lost: 0 bytes") || stderr.contains("no leaks are possible"),
        "{stderr}"
    );
    let expected = common::rust_lines(agrinav_controller::Config::default(), &steps, 40);
    assert!(
        body(&stdout) == expected,
        "{}",
        first_difference(&body(&stdout), &expected)
    );
}

fn first_difference(a: &str, b: &str) -> String {
    for (i, (x, y)) in a.lines().zip(b.lines()).enumerate() {
        if x != y {
            return format!("line {i}:\n  got      {x}\n  expected {y}");
        }
    }
    format!("line counts {} vs {}", a.lines().count(), b.lines().count())
}
