//! `agrinav rplidar info|scan` against the pty device emulator: the built binary, its output
//! and its exit status.

use agrinav_tests::agrinav_bin;
use agrinav_tests::rplidar_emulator::{Emulator, EmulatorConfig, Fault, scene_mm};
use std::f64::consts::PI;
use std::io::Read;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Runs the CLI; kills it and fails after 60 s instead of hanging the suite. The pipes are
/// drained on threads so a large output cannot block the child.
fn run(args: &[&str]) -> Output {
    let mut child = Command::new(agrinav_bin())
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn agrinav");
    let drain = |mut r: Box<dyn Read + Send>| {
        std::thread::spawn(move || {
            let mut v = Vec::new();
            let _ = r.read_to_end(&mut v);
            v
        })
    };
    let out = drain(Box::new(child.stdout.take().expect("stdout")));
    let err = drain(Box::new(child.stderr.take().expect("stderr")));
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        if t0.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            panic!("agrinav {args:?} hung");
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    Output {
        status,
        stdout: out.join().expect("stdout"),
        stderr: err.join().expect("stderr"),
    }
}

#[test]
fn info_prints_model_health_and_modes() {
    let emu = Emulator::spawn(EmulatorConfig::default());
    let out = run(&["rplidar", "info", "--port", &emu.path]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("model: S2M1 (0x71)"), "{text}");
    assert!(text.contains("health: OK"), "{text}");
    assert!(
        text.contains(
            "mode 1: DenseBoost (typical): 31.250 us/sample (32.0 kHz), max 30 m, answer 0x85"
        ),
        "{text}"
    );

    let out = run(&["rplidar", "info", "--port", &emu.path, "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["model_name"], "S2M1");
    assert_eq!(v["typical_mode"], 1);
    assert_eq!(v["modes"][2]["answer_type"], 0x86);
}

#[test]
fn scan_json_lines_follow_rplidar_ros() {
    let emu = Emulator::spawn(EmulatorConfig::default());
    let out = run(&[
        "rplidar", "scan", "--port", &emu.path, "--count", "3", "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).expect("json line"))
        .collect();
    assert_eq!(lines.len(), 3);
    for v in &lines {
        let ranges = v["ranges_m"].as_array().unwrap();
        assert_eq!(ranges.len(), 3560);
        let amin = v["angle_min_rad"].as_f64().unwrap();
        let inc = v["angle_increment_rad"].as_f64().unwrap();
        assert!((amin + PI).abs() < 1e-6);
        // Beam at ROS 0° looks along raw 180°: the wall 4 m away.
        let i0 = ((0.0 - amin) / inc).round() as usize;
        let r0 = ranges[i0].as_f64().unwrap();
        assert!(
            (r0 * 1000.0 - f64::from(scene_mm(180.0))).abs() < 5.0,
            "{r0}"
        );
        // No return is null.
        assert!(ranges.iter().any(|r| r.is_null()));
        assert_eq!(v["range_min_m"].as_f64().unwrap(), f64::from(0.15f32));
    }
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("mode 1 (DenseBoost)"), "{err}");
    assert!(err.contains("3560 beams per scan"), "{err}");
}

#[test]
fn scan_reports_an_unplug_and_exits_non_zero() {
    let emu = Emulator::spawn(EmulatorConfig {
        faults: vec![(200, Fault::Unplug)],
        ..EmulatorConfig::default()
    });
    let out = run(&["rplidar", "scan", "--port", &emu.path, "--count", "50"]);
    assert!(!out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    // 200 capsules = 2.5 turns: two complete rotations before the unplug.
    assert_eq!(text.lines().count(), 2, "{text}");
    assert!(text.starts_with("scan 1: 3560 beams"), "{text}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("device unplugged or port closed"), "{err}");
}

#[test]
fn scan_of_a_missing_port_fails_cleanly() {
    let out = run(&[
        "rplidar",
        "scan",
        "--port",
        "/dev/agrinav-no-such-port",
        "--count",
        "1",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("cannot open serial port /dev/agrinav-no-such-port"),
        "{err}"
    );
}
