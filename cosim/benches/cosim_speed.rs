//! Co-simulation speed: simulated seconds per wall-clock second for each built-in scenario, with
//! the camera at 640×480 and LiDAR-only, and how it scales with beam count and resolution; plus
//! the cost of one LiDAR turn and one camera frame alone.
//!
//! `cargo bench -p agrinav-cosim --bench cosim_speed` (prints a Markdown table). Set
//! `COSIM_BENCH_SIM_S` to change the simulated seconds per case (default 20). Set
//! `COSIM_BENCH_ONLY=sensors` to time only the sensor models (e.g. under
//! `valgrind --tool=callgrind`), with `COSIM_BENCH_REPS` calls each (default 200), or
//! `COSIM_BENCH_ONLY=<scenario>:camera` / `<scenario>:lidar` to run one end-to-end case alone
//! (for profiling one case). `COSIM_BENCH_CAMERA_THREADS=1,2` (the default) lists the camera
//! render thread counts timed. `COSIM_BENCH_ONLY=frames` runs each built-in scenario to its end
//! and prints the number of camera frames and an FNV-1a hash chained over every frame's bytes
//! (to compare renderer builds for bit-identical frames; `COSIM_BENCH_FRAME_HASHES=<file>` also
//! writes one hash per frame). `COSIM_BENCH_ONLY=outcomes` runs every built-in run (each speed,
//! with the camera and LiDAR-only) to its end and prints a hash chained over every step's
//! controller outputs and full LiDAR outcome (their `Debug` text, which spells every float
//! exactly): equal hashes before and after a change mean bit-identical behaviour.

use agrinav_controller::lidar::Scan;
use agrinav_cosim::plant::camera::{CameraRenderer, lens_map};
use agrinav_cosim::plant::lidar::Lidar;
use agrinav_cosim::plant::robot::Pose2;
use agrinav_cosim::scenario::{BUILTIN, Scenario};
use agrinav_cosim::sim::{Simulation, controller_config};
use std::time::Instant;

fn sim_rate(name: &str, overrides: &[String], sim_s: f64) -> (f64, f64) {
    let mut ov = overrides.to_vec();
    ov.push(format!("duration_s={sim_s}"));
    // Keep driving for the whole window: the goal beyond reach.
    ov.push("goal.station_m=10000".into());
    let sc = Scenario::builtin(name, &ov).expect("scenario");
    let mut sim = Simulation::new(&sc, sc.speeds_mps[0], sc.seed).expect("sim");
    let t0 = Instant::now();
    let mut steps = 0u64;
    while sim.step() {
        steps += 1;
    }
    let wall = t0.elapsed().as_secs_f64();
    let simulated = (steps + 1) as f64 * sc.period_s;
    (simulated / wall, wall / (steps + 1) as f64 * 1e3)
}

fn main() {
    let sim_s: f64 = std::env::var("COSIM_BENCH_SIM_S")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20.0);
    let sensors_only = std::env::var("COSIM_BENCH_ONLY").is_ok_and(|v| v == "sensors");
    let reps: i64 = std::env::var("COSIM_BENCH_REPS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(200);
    if std::env::var("COSIM_BENCH_ONLY").is_ok_and(|v| v == "outcomes") {
        outcome_hashes();
        return;
    }
    if std::env::var("COSIM_BENCH_ONLY").is_ok_and(|v| v == "frames") {
        frame_hashes();
        return;
    }
    if let Some((name, sensors)) = std::env::var("COSIM_BENCH_ONLY")
        .ok()
        .as_deref()
        .and_then(|v| v.split_once(':'))
    {
        let ov = match sensors {
            "lidar" => vec!["camera.enabled=false".to_string()],
            _ => vec![],
        };
        let (rate, ms) = sim_rate(name, &ov, sim_s);
        println!("| {name} | {sensors} | {rate:.0} | {ms:.2} |");
        return;
    }
    if !sensors_only {
        scenario_tables(sim_s);
    }
    sensor_models(reps);
}

fn scenario_tables(sim_s: f64) {
    println!("## Co-simulation speed ({sim_s} s simulated per case)\n");
    println!("| scenario | sensors | sim s / wall s | ms per step |");
    println!("|---|---|---:|---:|");
    for (name, _) in BUILTIN {
        for (label, ov) in [
            ("LiDAR 3200 + camera 640×480", vec![]),
            ("LiDAR 3200 only", vec!["camera.enabled=false".to_string()]),
        ] {
            let (rate, ms) = sim_rate(name, &ov, sim_s);
            println!("| {name} | {label} | {rate:.0} | {ms:.2} |");
        }
    }
    println!("\n### Scaling (orchard)\n");
    println!("| sensors | sim s / wall s | ms per step |");
    println!("|---|---:|---:|");
    for beams in [800, 1600, 3200, 6400] {
        let ov = vec![
            "camera.enabled=false".to_string(),
            format!("lidar.beams_per_turn={beams}"),
        ];
        let (rate, ms) = sim_rate("orchard", &ov, sim_s);
        println!("| LiDAR {beams} beams only | {rate:.0} | {ms:.2} |");
    }
    for (w, h) in [(320, 240), (640, 480), (1280, 960)] {
        let ov = vec![
            format!("camera.width_px={w}"),
            format!("camera.height_px={h}"),
        ];
        let (rate, ms) = sim_rate("orchard", &ov, sim_s);
        println!("| LiDAR 3200 + camera {w}×{h} | {rate:.0} | {ms:.2} |");
    }
}

/// Sensor models alone, orchard world, `n` calls each.
fn sensor_models(n: i64) {
    let sc = Scenario::builtin::<&str>("orchard", &[]).expect("orchard");
    let world = sc.world().expect("world");
    let pose = Pose2 {
        x_m: 4.0,
        y_m: 0.0,
        heading_rad: 0.0,
    };
    let mut lidar = Lidar::new(sc.lidar.clone(), 1).expect("lidar");
    let mut scan = Scan::default();
    let t0 = Instant::now();
    for k in 0..n {
        lidar.scan(&world, pose, k, &mut scan);
    }
    let lidar_us = t0.elapsed().as_secs_f64() / n as f64 * 1e6;
    let cfg = controller_config(&sc, 0.4).expect("config");
    let model = cfg
        .vision
        .camera
        .model()
        .expect("camera")
        .scaled_to(640, 480);
    // Construction (the lens map) against the exact per-pixel inverse it replaces.
    let t0 = Instant::now();
    let exact = lens_map::lens_map_exact(&model);
    let exact_ms = t0.elapsed().as_secs_f64() * 1e3;
    let mut fast_ms = Vec::new();
    let mut same = true;
    let mut solved_exactly = 0;
    for threads in [1, 2] {
        let t0 = Instant::now();
        let (fast, n) = lens_map::lens_map_counted(&model, threads);
        fast_ms.push(t0.elapsed().as_secs_f64() * 1e3);
        same &= fast == exact;
        solved_exactly = n;
    }
    let t0 = Instant::now();
    let cam = CameraRenderer::new(model, sc.camera.noise_sigma, 1);
    let new_ms = t0.elapsed().as_secs_f64() * 1e3;
    let mut cam_us = Vec::new();
    let mut sums = Vec::new();
    let thread_counts: Vec<usize> = std::env::var("COSIM_BENCH_CAMERA_THREADS")
        .unwrap_or_else(|_| "1,2".into())
        .split(',')
        .filter_map(|t| t.trim().parse().ok())
        .collect();
    for &threads in &thread_counts {
        let mut cam = cam.clone();
        cam.set_threads(threads);
        // Warm-up (first touch of the buffers, thread start-up paths).
        cam.render(&world, pose, 1.0);
        let t0 = Instant::now();
        for _ in 0..n {
            cam.render(&world, pose, 1.0);
        }
        cam_us.push(t0.elapsed().as_secs_f64() / n as f64 * 1e6);
        sums.push(frame_sum(cam.frame_bytes()));
    }
    println!("\n### Sensor models alone (orchard world)\n");
    println!("| model | µs per call |");
    println!("|---|---:|");
    println!(
        "| LiDAR turn, 3200 beams, {} obstacles | {lidar_us:.0} |",
        world.obstacles.len()
    );
    for (threads, us) in thread_counts.iter().zip(&cam_us) {
        println!(
            "| camera frame 640×480 RGB, {} shadows, {threads} thread(s) | {us:.0} |",
            world.shadows.len()
        );
    }
    println!("| `CameraRenderer::new` 640×480 | {:.0} |", new_ms * 1e3);
    for (threads, ms) in [1, 2].iter().zip(&fast_ms) {
        println!(
            "| lens map 640×480: fast, {threads} thread(s) | {:.0} |",
            ms * 1e3
        );
    }
    println!(
        "| lens map 640×480: exact per-pixel inverse | {:.0} |",
        exact_ms * 1e3
    );
    // The last frame of each thread count (the same frame number: equal sums expected).
    let sums: Vec<String> = sums.iter().map(|s| format!("{s:016x}")).collect();
    println!(
        "\nlens maps equal: {same} (pixels solved exactly on 2 threads: {solved_exactly} of {}); \
         frame checksums ({thread_counts:?} threads): {}",
        exact.len(),
        sums.join(" ")
    );
}

/// Every camera frame of each built-in scenario run to its end, hashed (FNV-1a per frame, and
/// one hash chained over all of a scenario's frames).
fn frame_hashes() {
    let mut per_frame = String::new();
    for (name, _) in BUILTIN {
        let sc = Scenario::builtin::<&str>(name, &[]).expect("scenario");
        let mut sim = Simulation::new(&sc, sc.speeds_mps[0], sc.seed).expect("sim");
        let (mut frames, mut chain) = (0u64, 0xcbf2_9ce4_8422_2325u64);
        let mut observe = |inputs: &agrinav_controller::step::Inputs<'_>, _: &_| {
            if let Some(f) = &inputs.frame {
                let h = frame_sum(f.data);
                per_frame.push_str(&format!("{name} {frames} {h:016x}\n"));
                chain = (chain ^ h).wrapping_mul(0x0100_0000_01b3);
                frames += 1;
            }
        };
        while sim.step_observed(&mut observe) {}
        println!("{name}: {frames} frames, chained hash {chain:016x}");
    }
    if let Ok(path) = std::env::var("COSIM_BENCH_FRAME_HASHES") {
        std::fs::write(path, per_frame).expect("write frame hashes");
    }
}

/// Every step of every built-in run, LiDAR-only and with the camera: the controller's outputs
/// and a second LiDAR pipeline's full outcome on the same scan, hashed (FNV-1a of their `Debug`
/// text, chained per run).
fn outcome_hashes() {
    use agrinav_controller::pipeline::lidar::{LidarPipeline, PlannerRequest};
    for (name, _) in BUILTIN {
        for camera in [false, true] {
            let ov: Vec<String> = if camera {
                vec![]
            } else {
                vec!["camera.enabled=false".into()]
            };
            let sc = Scenario::builtin(name, &ov).expect("scenario");
            for &v in &sc.speeds_mps {
                let cfg = controller_config(&sc, v).expect("config");
                let mut lidar = LidarPipeline::new(&cfg);
                let mut sim = Simulation::new(&sc, v, sc.seed).expect("sim");
                let (mut steps, mut chain) = (0u64, 0xcbf2_9ce4_8422_2325u64);
                let mut text = String::new();
                let mut observe = |inputs: &agrinav_controller::step::Inputs<'_>, out: &_| {
                    use std::fmt::Write;
                    text.clear();
                    let _ = write!(text, "{out:?}");
                    if let Some(s) = &inputs.scan {
                        let _ = write!(
                            text,
                            "{:?}",
                            lidar.process(&s.scan, &PlannerRequest::default())
                        );
                    }
                    chain = (chain ^ frame_sum(text.as_bytes())).wrapping_mul(0x0100_0000_01b3);
                    steps += 1;
                };
                while sim.step_observed(&mut observe) {}
                println!("{name} camera={camera} v={v}: {steps} steps, chained hash {chain:016x}");
            }
        }
    }
}

/// FNV-1a of the frame bytes (to compare builds and thread counts).
fn frame_sum(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}
