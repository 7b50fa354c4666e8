//! Real-time factor of a whole scenario run two ways in the same process, interleaved: the
//! direct `agrinav sim` path ([`sim::run`]: PlantRig + Controller::step_into) and the two-FMU
//! path (`agrinav sim --fmu`: the release plant FMU and controller FMU, FMI 2, loaded with
//! libloading and coupled by agrinav's master, [`run_fmus`]). Both give the same CSV; the
//! difference is the master and the FMI value exchange (3200 Real ranges, OSMP frame pointer).
//!
//!   cargo build --release -p agrinav-fmu -p agrinav-fmu-plant
//!   cargo bench -p agrinav-cosim --bench sim_fmu [-- SCENARIO [REPS]]   (default: track 2)

use agrinav_cosim::fmu::ports::FmiVersion;
use agrinav_cosim::fmu::{controller, plant};
use agrinav_cosim::master::run_sim::run_fmus;
use agrinav_cosim::scenario::Scenario;
use agrinav_cosim::sim;
use std::path::{Path, PathBuf};
use std::time::Instant;

fn package(dir: &Path, beams: usize) -> Result<(PathBuf, PathBuf), String> {
    let release = Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/release");
    let read = |f: &str| {
        std::fs::read(release.join(f)).map_err(|e| {
            format!("{f}: {e} (cargo build --release -p agrinav-fmu -p agrinav-fmu-plant)")
        })
    };
    let v = FmiVersion::Fmi2;
    let c = controller::fmu_archive(
        v,
        &controller::Layout {
            beams,
            obstacles: controller::MAX_OBSTACLES,
        },
        &read("libagrinav.so")?,
    )
    .map_err(|e| e.to_string())?;
    let p = plant::fmu_archive(v, &plant::Layout { beams }, &read("libagrinav_plant.so")?)
        .map_err(|e| e.to_string())?;
    let (cp, pp) = (dir.join("agrinav.fmu"), dir.join("agrinav_plant.fmu"));
    std::fs::write(&cp, c).map_err(|e| e.to_string())?;
    std::fs::write(&pp, p).map_err(|e| e.to_string())?;
    Ok((pp, cp))
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let name = args.first().map_or("track", String::as_str);
    let reps: usize = args.get(1).and_then(|r| r.parse().ok()).unwrap_or(2);
    let sc = Scenario::builtin::<&str>(name, &[]).expect("built-in scenario");
    let speed = sc.speeds_mps[0];
    let dir = std::env::temp_dir().join(format!("agrinav-bench-simfmu-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let (plant_fmu, ctrl_fmu) = match package(&dir, sc.lidar.beams_per_turn as usize) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("sim_fmu bench: {e}");
            std::process::exit(1);
        }
    };
    println!(
        "{name} @ {speed} m/s, {} beams, {}x{} camera, {reps} interleaved runs per path",
        sc.lidar.beams_per_turn, sc.camera.width_px, sc.camera.height_px
    );
    let mut walls = [Vec::new(), Vec::new()];
    let mut sim_s = 0.0;
    let mut csvs = [String::new(), String::new()];
    for _ in 0..reps {
        let t = Instant::now();
        let d = sim::run(&sc, speed, sc.seed, |_| {}).expect("direct run");
        walls[0].push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        let f = run_fmus(&sc, speed, sc.seed, &plant_fmu, &ctrl_fmu, |_| {}).expect("FMU run");
        walls[1].push(t.elapsed().as_secs_f64());
        sim_s = d.summary.time_s;
        csvs = [d.csv, f.csv];
    }
    println!(
        "simulated {sim_s:.1} s per run; same CSV: {}",
        csvs[0] == csvs[1]
    );
    for (label, w) in ["direct sim::run", "two FMUs, master"].iter().zip(&walls) {
        let best = w.iter().copied().fold(f64::INFINITY, f64::min);
        println!(
            "{label:<18} best wall {best:.3} s  real-time factor {:.1}  (runs: {:?})",
            sim_s / best,
            w.iter()
                .map(|x| (x * 1000.0).round() / 1000.0)
                .collect::<Vec<_>>()
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
