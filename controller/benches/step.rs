//! One full controller step (3200-beam scan, as the RPLIDAR S2 gives at 10 Hz, plus a 640×480
//! RGB frame) through the Rust API and through the C ABI, and the C ABI's own overhead measured
//! on a step with no sensor data (the conversion, `catch_unwind` and output copy are all that
//! differ). Criterion reports the means; a second pass times single steps to give the median and
//! p99 that BENCHMARKS.md records.
//!
//!   cargo bench -p agrinav-controller --bench step

#[path = "../tests/common/mod.rs"]
mod common;

use agrinav_controller::Config;
use agrinav_controller::ffi::{
    self, AgrinavController, AgrinavInputs, AgrinavOutputs, AgrinavStatus,
};
use agrinav_controller::step::recording::RecordedStep;
use agrinav_controller::step::{Controller, Inputs, Outputs};
use criterion::{Criterion, criterion_group};
use std::hint::black_box;
use std::time::Instant;

const PERIOD_US: i64 = 100_000;
const DISTINCT: usize = 40;

fn full_steps() -> Vec<RecordedStep> {
    (0..DISTINCT)
        .map(|k| {
            let t = k as i64 * PERIOD_US;
            RecordedStep {
                time_us: t,
                scan: Some((common::scan(k, 3200, t - 10_000), Some(common::LIDAR_POSE))),
                frame: Some(common::frame(k, 640, 480, t - 20_000)),
                odometry: Some(agrinav_controller::step::Odometry {
                    v_mps: 0.2,
                    yaw_rate_radps: 0.0,
                }),
            }
        })
        .collect()
}

/// Rust-path step `i` of an endless replay of `steps` (times shifted per pass).
fn rust_step(ctrl: &mut Controller, steps: &[RecordedStep], i: usize, out: &mut Outputs) {
    let st = &steps[i % steps.len()];
    let shift = (i / steps.len()) as i64 * steps.len() as i64 * PERIOD_US;
    let mut inputs = st.inputs();
    inputs.time_us += shift;
    if let Some(s) = inputs.scan.as_mut() {
        s.scan.stamp_us += shift;
    }
    if let Some(f) = inputs.frame.as_mut() {
        f.stamp_us += shift;
    }
    ctrl.step_into(&inputs, out);
}

fn c_step(h: *mut AgrinavController, steps: &[RecordedStep], i: usize, out: &mut AgrinavOutputs) {
    let st = &steps[i % steps.len()];
    let shift = (i / steps.len()) as i64 * steps.len() as i64 * PERIOD_US;
    let c = common::abi::CStep::new(st, shift);
    let inputs = c.inputs();
    // SAFETY: live handle; inputs point into `c` and `steps`, alive for the call.
    let s = unsafe { ffi::agrinav_step(h, &inputs, out) };
    assert_eq!(s, AgrinavStatus::Ok);
}

fn new_c() -> *mut AgrinavController {
    let mut h = std::ptr::null_mut();
    // SAFETY: valid empty config string, out pointer; no error buffer.
    let s = unsafe { ffi::agrinav_create(c"".as_ptr(), &mut h, std::ptr::null_mut(), 0) };
    assert_eq!(s, AgrinavStatus::Ok);
    h
}

fn benches(c: &mut Criterion) {
    let steps = full_steps();
    let mut g = c.benchmark_group("step");
    g.sample_size(20);
    {
        let mut ctrl = Controller::new(Config::default()).unwrap();
        let mut out = Outputs::default();
        let mut i = 0;
        g.bench_function("rust_full_3200_beams_640x480_rgb", |b| {
            b.iter(|| {
                rust_step(&mut ctrl, &steps, i, &mut out);
                i += 1;
                black_box(&out);
            })
        });
    }
    {
        let h = new_c();
        let mut out = AgrinavOutputs::default();
        let mut i = 0;
        g.bench_function("c_abi_full_3200_beams_640x480_rgb", |b| {
            b.iter(|| {
                c_step(h, &steps, i, &mut out);
                i += 1;
                black_box(&out);
            })
        });
        // SAFETY: destroyed once.
        unsafe { ffi::agrinav_destroy(h) };
    }
    g.finish();

    // ABI overhead: steps without sensor data, so the controller's own work is tiny and equal
    let mut g = c.benchmark_group("abi_overhead");
    {
        let mut ctrl = Controller::new(Config::default()).unwrap();
        let mut out = Outputs::default();
        let mut t = 0i64;
        g.bench_function("rust_empty_step", |b| {
            b.iter(|| {
                t += PERIOD_US;
                ctrl.step_into(
                    black_box(&Inputs {
                        time_us: t,
                        ..Inputs::default()
                    }),
                    &mut out,
                );
                black_box(&out);
            })
        });
    }
    {
        let h = new_c();
        let mut out = AgrinavOutputs::default();
        let mut t = 0i64;
        g.bench_function("c_abi_empty_step", |b| {
            b.iter(|| {
                t += PERIOD_US;
                let inputs = AgrinavInputs {
                    time_us: t,
                    scan: std::ptr::null(),
                    frame: std::ptr::null(),
                    odometry: std::ptr::null(),
                };
                // SAFETY: live handle, valid inputs and outputs.
                let s = unsafe { ffi::agrinav_step(h, black_box(&inputs), &mut out) };
                black_box((s, &out));
            })
        });
        // SAFETY: destroyed once.
        unsafe { ffi::agrinav_destroy(h) };
    }
    g.finish();
}

/// Times `n` runs of `f` and prints median and p99 (µs) of one run divided by `per`.
fn percentiles(label: &str, n: usize, per: f64, mut f: impl FnMut(usize)) {
    for i in 0..n.min(10) {
        f(i); // warm-up
    }
    let mut t: Vec<f64> = (0..n)
        .map(|i| {
            let t0 = Instant::now();
            f(i + 10);
            t0.elapsed().as_secs_f64() * 1e6 / per
        })
        .collect();
    t.sort_by(f64::total_cmp);
    let q = |p: f64| t[((t.len() - 1) as f64 * p).round() as usize];
    println!(
        "{label}: n={n} median {:.3} µs, p99 {:.3} µs, min {:.3} µs, max {:.3} µs",
        q(0.5),
        q(0.99),
        t[0],
        t[t.len() - 1]
    );
}

fn percentile_pass() {
    let steps = full_steps();
    let mut ctrl = Controller::new(Config::default()).unwrap();
    let mut out = Outputs::default();
    percentiles("rust full step", 300, 1.0, |i| {
        rust_step(&mut ctrl, &steps, i, &mut out)
    });
    let h = new_c();
    let mut cout = AgrinavOutputs::default();
    percentiles("c_abi full step", 300, 1.0, |i| {
        c_step(h, &steps, i, &mut cout)
    });
    // SAFETY: destroyed once.
    unsafe { ffi::agrinav_destroy(h) };

    // overhead: per-call cost over 10 000-call batches, 200 batches
    let batch = 10_000;
    let mut ctrl = Controller::new(Config::default()).unwrap();
    let mut t = 0i64;
    percentiles(
        "rust empty step, per call (200 batches of 10 000)",
        200,
        batch as f64,
        |_| {
            for _ in 0..batch {
                t += PERIOD_US;
                ctrl.step_into(
                    black_box(&Inputs {
                        time_us: t,
                        ..Inputs::default()
                    }),
                    &mut out,
                );
            }
        },
    );
    let h = new_c();
    let mut t = 0i64;
    percentiles(
        "c_abi empty step, per call (200 batches of 10 000)",
        200,
        batch as f64,
        |_| {
            for _ in 0..batch {
                t += PERIOD_US;
                let inputs = AgrinavInputs {
                    time_us: t,
                    scan: std::ptr::null(),
                    frame: std::ptr::null(),
                    odometry: std::ptr::null(),
                };
                // SAFETY: live handle, valid inputs and outputs.
                black_box(unsafe { ffi::agrinav_step(h, black_box(&inputs), &mut cout) });
            }
        },
    );
    // SAFETY: destroyed once.
    unsafe { ffi::agrinav_destroy(h) };
}

criterion_group!(step_benches, benches);

fn main() {
    step_benches();
    Criterion::default().configure_from_args().final_summary();
    percentile_pass();
}
