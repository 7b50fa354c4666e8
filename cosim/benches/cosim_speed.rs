//! Co-simulation speed: simulated seconds per wall-clock second for each built-in scenario, with
//! the camera at 640×480 and LiDAR-only, and how it scales with beam count and resolution; plus
//! the cost of one LiDAR turn and one camera frame alone.
//!
//! `cargo bench -p agrinav-cosim --bench cosim_speed` (prints a Markdown table). Set
//! `COSIM_BENCH_SIM_S` to change the simulated seconds per case (default 20). Set
//! `COSIM_BENCH_ONLY=sensors` to time only the sensor models (e.g. under
//! `valgrind --tool=callgrind`), with `COSIM_BENCH_REPS` calls each (default 200), or
//! `COSIM_BENCH_ONLY=<scenario>:camera` / `<scenario>:lidar` to run one end-to-end case alone
//! (for profiling one case).

use agrinav_controller::lidar::Scan;
use agrinav_cosim::plant::camera::CameraRenderer;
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
    let mut cam = CameraRenderer::new(model, sc.camera.noise_sigma, 1);
    let t0 = Instant::now();
    for _ in 0..n {
        cam.render(&world, pose, 1.0);
    }
    let cam_us = t0.elapsed().as_secs_f64() / n as f64 * 1e6;
    println!("\n### Sensor models alone (orchard world)\n");
    println!("| model | µs per call |");
    println!("|---|---:|");
    println!(
        "| LiDAR turn, 3200 beams, {} obstacles | {lidar_us:.0} |",
        world.obstacles.len()
    );
    println!(
        "| camera frame 640×480 RGB, {} shadows | {cam_us:.0} |",
        world.shadows.len()
    );
}
