//! A synthetic but physically consistent step input sequence, shared by the step tests and the
//! step benchmark: a LiDAR looking at two rows of trunks and one obstacle that approaches along
//! the track and then drops out of view, a camera seeing a red guide track on green ground whose
//! lateral position drifts, and odometry. It also contains the awkward inputs a real robot
//! produces: steps without a scan, a frame only every other step, one malformed scan, one
//! frame whose stride is shorter than its rows, one step whose time runs backwards and a long sensor dropout.
//! Noise comes from an integer hash, so the sequence is the same on every machine.

#![allow(dead_code)]

pub mod abi;

use agrinav_controller::lidar::Scan;
use agrinav_controller::step::recording::{RecordedFrame, RecordedStep};
use agrinav_controller::step::{Odometry, SensorPose};
use agrinav_controller::vision::PixelFormat;

/// Deterministic noise in [-1, 1) from two integers.
fn noise(a: u64, b: u64) -> f64 {
    let mut x = a.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ b.wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    x ^= x >> 29;
    x = x.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x ^= x >> 32;
    (x >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

/// Distance along a unit ray from `o` to a circle, if it hits.
fn ray_circle(ox: f64, oy: f64, dx: f64, dy: f64, cx: f64, cy: f64, r: f64) -> Option<f64> {
    let (fx, fy) = (ox - cx, oy - cy);
    let b = fx * dx + fy * dy;
    let c = fx * fx + fy * fy - r * r;
    let disc = b * b - c;
    if disc < 0.0 {
        return None;
    }
    let t = -b - disc.sqrt();
    (t > 0.0).then_some(t)
}

/// The LiDAR's pose on the robot used throughout.
pub const LIDAR_POSE: SensorPose = SensorPose {
    x_m: 0.10,
    y_m: 0.0,
    yaw_rad: 0.0,
};

/// One scan of `beams` beams over [-π, π) at step `k`.
pub fn scan(k: usize, beams: usize, stamp_us: i64) -> Scan {
    let inc = std::f64::consts::TAU / beams as f64;
    let angle_min = -std::f64::consts::PI;
    // obstacle: approaches from 3 m at 0.02 m/step, slightly left of the centre line, gone after step 150
    let obstacle = (k < 150).then_some((3.0 - 0.02 * k as f64, 0.05, 0.10));
    let travelled = 0.02 * k as f64;
    let mut ranges = Vec::with_capacity(beams);
    for i in 0..beams {
        let a = angle_min + inc * i as f64;
        let (dx, dy) = (a.cos(), a.sin());
        let mut best = f64::INFINITY;
        // two rows of trunks at y = ±1.2 m every 1.5 m, radius 0.08 m, moving past the robot
        for row in [-1.2, 1.2] {
            for t in -2..=20 {
                let cx = t as f64 * 1.5 - travelled.rem_euclid(1.5);
                if let Some(d) = ray_circle(0.0, 0.0, dx, dy, cx - LIDAR_POSE.x_m, row, 0.08) {
                    best = best.min(d);
                }
            }
        }
        if let Some((cx, cy, r)) = obstacle
            && let Some(d) = ray_circle(0.0, 0.0, dx, dy, cx - LIDAR_POSE.x_m, cy, r)
        {
            best = best.min(d);
        }
        let r = if best.is_finite() && best <= 30.0 {
            (best + 0.005 * noise(k as u64, i as u64)) as f32
        } else {
            f32::INFINITY
        };
        ranges.push(r);
    }
    Scan {
        stamp_us,
        angle_min_rad: angle_min,
        angle_increment_rad: inc,
        range_min_m: 0.15,
        range_max_m: 30.0,
        ranges_m: ranges,
        intensities: Vec::new(),
    }
}

/// One RGB frame: green ground, a red guide track whose centre drifts with `k`.
pub fn frame(k: usize, width: u32, height: u32, stamp_us: i64) -> RecordedFrame {
    let (w, h) = (width as usize, height as usize);
    let stride = w * 3;
    let mut data = vec![0u8; stride * h];
    let centre = w as f64 / 2.0 + 0.08 * w as f64 * (k as f64 * 0.05).sin();
    for y in 0..h {
        // perspective: the track narrows towards the top of the image
        let depth = 0.4 + 0.6 * y as f64 / h as f64;
        let half = 0.12 * w as f64 * depth;
        let cx = centre + 0.05 * w as f64 * (1.0 - depth);
        for x in 0..w {
            let n = noise((k * 1_000_003 + y) as u64, x as u64);
            let on_track = (x as f64 - cx).abs() <= half;
            let (r, g, b) = if on_track {
                (190.0, 50.0, 40.0)
            } else {
                (70.0, 130.0, 55.0)
            };
            let px = &mut data[y * stride + 3 * x..y * stride + 3 * x + 3];
            px[0] = (r + 12.0 * n).clamp(0.0, 255.0) as u8;
            px[1] = (g + 12.0 * n).clamp(0.0, 255.0) as u8;
            px[2] = (b + 12.0 * n).clamp(0.0, 255.0) as u8;
        }
    }
    RecordedFrame {
        stamp_us,
        width,
        height,
        stride_bytes: stride as u32,
        format: PixelFormat::Rgb8,
        data,
    }
}

/// The step sequence: `steps` steps at 10 Hz.
pub fn sequence(steps: usize, beams: usize, width: u32, height: u32) -> Vec<RecordedStep> {
    let mut out = Vec::with_capacity(steps);
    for k in 0..steps {
        let mut time_us = k as i64 * 100_000;
        // a dropout of both sensors for 8 steps
        let dropout = (200..208).contains(&k);
        let mut st = RecordedStep {
            time_us,
            ..RecordedStep::default()
        };
        if !dropout && k % 7 != 3 {
            let mut s = scan(k, beams, time_us - 20_000);
            if k == 50 {
                s.angle_increment_rad = f64::NAN; // malformed
            }
            // the pose rides along on most scans; every tenth scan relies on the config's
            st.scan = Some((s, (k % 10 != 1).then_some(LIDAR_POSE)));
        }
        if !dropout && k % 2 == 0 {
            let mut f = frame(k, width, height, time_us - 30_000);
            if k == 80 {
                f.stride_bytes -= 1; // stride shorter than a row: malformed header
            }
            st.frame = Some(f);
        }
        st.odometry = Some(Odometry {
            v_mps: 0.2 + 0.01 * noise(k as u64, 7),
            yaw_rate_radps: 0.02 * noise(k as u64, 11),
        });
        if k == 120 {
            time_us -= 150_000; // time runs backwards once
            st.time_us = time_us;
        }
        out.push(st);
    }
    out
}

/// Canonical output lines of the Rust path for `steps`, replayed `repeat` times with every
/// time shifted by the sequence's span per pass (as the C example does); only the last pass is
/// returned when `repeat` > 1.
pub fn rust_lines(
    cfg: agrinav_controller::Config,
    steps: &[RecordedStep],
    repeat: usize,
) -> String {
    let mut ctrl = agrinav_controller::step::Controller::new(cfg).expect("valid config");
    let mut out = agrinav_controller::step::Outputs::default();
    let span = match (steps.first(), steps.last()) {
        (Some(a), Some(b)) => b.time_us - a.time_us + 100_000,
        _ => 0,
    };
    let mut text = String::new();
    for pass in 0..repeat {
        let shift = pass as i64 * span;
        for st in steps {
            let mut inputs = st.inputs();
            inputs.time_us += shift;
            if let Some(s) = inputs.scan.as_mut() {
                s.scan.stamp_us += shift;
            }
            if let Some(f) = inputs.frame.as_mut() {
                f.stamp_us += shift;
            }
            ctrl.step_into(&inputs, &mut out);
            if pass + 1 == repeat {
                out.write_canonical_line(&mut text);
            }
        }
    }
    text
}

/// Directory holding the cargo build outputs of this test run (target/debug).
pub fn target_dir() -> std::path::PathBuf {
    let mut dir = std::env::current_exe().expect("test executable path");
    dir.pop();
    if dir.ends_with("deps") {
        dir.pop();
    }
    dir
}

/// The controller's shared library as cargo built it for this test run. `cargo test` refreshes
/// the copy in `deps/` (next to the test executable); the one in `target/debug/` is updated only
/// by `cargo build`, so it may be stale here.
pub fn cdylib_path() -> std::path::PathBuf {
    let name = format!(
        "{}agrinav_controller{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    );
    let exe_dir = std::env::current_exe()
        .expect("test executable path")
        .parent()
        .expect("exe dir")
        .to_path_buf();
    let p = exe_dir.join(&name);
    assert!(
        p.exists(),
        "{} missing: cargo builds it with the lib",
        p.display()
    );
    p
}
