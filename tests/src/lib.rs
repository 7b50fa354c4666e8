//! End-to-end tests of the whole agrinav product live in `tests/tests/`: they run the built
//! `agrinav` binary and real peers (Python OpenCV/SciPy, lcm, ROS 1, FMPy) and compare results.
//! This library holds only helpers shared by those tests.

use std::path::PathBuf;

/// Path of the `agrinav` binary built by cargo for this workspace (the tests' subject).
pub fn agrinav_bin() -> PathBuf {
    let mut dir = std::env::current_exe().expect("test executable path");
    dir.pop(); // deps/
    if dir.ends_with("deps") {
        dir.pop();
    }
    let bin = dir.join("agrinav");
    assert!(
        bin.exists(),
        "{} does not exist: build the CLI first (`cargo build --bins`, as the README's test command does)",
        bin.display()
    );
    bin
}

/// The workspace root (for fixtures and scripts).
pub fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace root")
        .to_path_buf()
}

/// Runs the `agrinav` binary with `args` to its end (callers pass commands that end by
/// themselves) and returns its output.
pub fn run_agrinav(args: &[&str]) -> std::process::Output {
    std::process::Command::new(agrinav_bin())
        .args(args)
        .output()
        .expect("run agrinav")
}

/// stdout then stderr of an output, as text (for assertion messages and matching).
pub fn output_text(o: &std::process::Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

pub mod rplidar_emulator;
