//! End-to-end tests of `agrinav sim`: the built binary runs short versions of the paper's
//! experiments through the real controller step, and its files are checked.
//!
//! Short versions keep debug-build test time low: a 160×120 camera (the vision pipeline scales
//! its windows with the frame) and shortened tracks; the geometry of each experiment (tubes,
//! turns, tree rows) is unchanged.

use agrinav_tests::agrinav_bin;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Output;

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("agrinav-sim-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn sim(args: &[&str], out: &Path) -> Output {
    let mut cmd = std::process::Command::new(agrinav_bin());
    cmd.arg("sim").arg("--quiet").arg("--out").arg(out);
    cmd.args([
        "--set",
        "camera.width_px=160",
        "--set",
        "camera.height_px=120",
    ]);
    cmd.args(args);
    cmd.output().expect("run agrinav sim")
}

fn json_of(o: &Output) -> Value {
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| {
        panic!(
            "stdout is not JSON ({e}): {}\nstderr: {}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        )
    })
}

fn runs(v: &Value) -> &Vec<Value> {
    v["runs"].as_array().expect("runs array")
}

/// Same seed: byte-identical CSV and JSON. Another seed: different noise (the CSV changes), same
/// verdict.
#[test]
fn same_seed_same_bytes_other_seed_same_verdict() {
    let args = |seed: &'static str| {
        vec![
            "track",
            "--seed",
            seed,
            "--no-plots",
            "--set",
            "track.pieces=[{straight={length_m=3.5}}]",
            "--set",
            // A tube well clear of the path, so the LiDAR's noise shows in the CSV.
            "obstacles=[{center=[1.5,1.2],diameter_m=0.2}]",
        ]
    };
    let (a, b, c) = (out_dir("seed-a"), out_dir("seed-b"), out_dir("seed-c"));
    let oa = sim(&args("7"), &a);
    let ob = sim(&args("7"), &b);
    let oc = sim(&args("8"), &c);
    let read = |d: &Path, f: &str| std::fs::read(d.join(f)).unwrap();
    let csv = "track_0.21mps/steps.csv";
    assert!(read(&a, csv) == read(&b, csv), "same seed, different CSV");
    assert_eq!(read(&a, "summary.json"), read(&b, "summary.json"));
    assert_eq!(oa.stdout, ob.stdout);
    assert_ne!(
        read(&a, csv),
        read(&c, csv),
        "seed 8 should change the noise"
    );
    let ja: Value = serde_json::from_slice(&read(&a, "summary.json")).unwrap();
    let jc: Value = serde_json::from_slice(&read(&c, "summary.json")).unwrap();
    for k in ["completed", "collided", "passed"] {
        assert_eq!(ja["runs"][0][k], jc["runs"][0][k], "{k}");
    }
    assert_eq!(ja["runs"][0]["seed"], 7);
    assert_eq!(jc["runs"][0]["seed"], 8);
    assert_eq!(oa.status.code(), oc.status.code());
}

fn run_with(out: &Path, extra: &[&str]) -> Value {
    let mut args = vec![
        "six-obstacles",
        "--json",
        "--no-plots",
        "--speed",
        "0.5",
        "--set",
        "track.points=[[0.0,0.0],[5.0,0.0]]",
        "--set",
        "duration_s=20",
    ];
    args.extend_from_slice(extra);
    let o = sim(&args, out);
    json_of(&o)
}

fn csv_rows(out: &Path) -> Vec<Vec<String>> {
    let csv = std::fs::read_to_string(out.join("six-obstacles_0.50mps/steps.csv")).unwrap();
    csv.lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

/// The LiDAR goes silent from 1.5 s on, before the first tube: the controller must stop (scan
/// stale) instead of driving into it, and stay stopped.
#[test]
fn lidar_dropout_stops_the_robot_safely() {
    let out = out_dir("dropout");
    let v = run_with(
        &out,
        &[
            "--set",
            "faults=[{kind=\"lidar_off\",start_s=1.5,end_s=100.0}]",
        ],
    );
    let r = &runs(&v)[0];
    assert_eq!(r["collided"], false, "{r:#}");
    assert_eq!(r["completed"], false, "{r:#}");
    assert!(r["mode_time_s"]["stop"].as_f64().unwrap() > 10.0, "{r:#}");
    // From 1 s after the dropout on, the command is zero and the wheels stand still.
    for row in csv_rows(&out) {
        let t: f64 = row[1].parse().unwrap();
        if t >= 2.5 {
            assert_eq!(row[10].parse::<f64>().unwrap(), 0.0, "{row:?}");
            assert!(row[8].parse::<f64>().unwrap().abs() < 1e-9, "{row:?}");
        }
    }
}

#[test]
fn user_scenario_file_runs_and_failures_set_the_exit_status() {
    let out = out_dir("user");
    std::fs::create_dir_all(&out).unwrap();
    // A tube right on a short straight track with avoidance disabled by a huge stop distance
    // would be a controller test; here the run simply cannot reach the goal in 1 s.
    let file = out.join("mine.toml");
    std::fs::write(
        &file,
        "name = \"mine\"\nduration_s = 1.0\nspeeds_mps = [0.3]\n[track]\npoints = [[0.0, 0.0], [6.0, 0.0]]\n[camera]\nenabled = false\n",
    )
    .unwrap();
    let o = sim(&[file.to_str().unwrap(), "--json", "--no-plots"], &out);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v = json_of(&o);
    let r = &runs(&v)[0];
    assert_eq!(r["scenario"], "mine");
    assert_eq!(r["completed"], false);
    assert_eq!(v["passed"], false);
    assert!(r["failures"][0].as_str().unwrap().contains("goal"), "{r:#}");
}

#[test]
fn bad_input_is_a_clear_error() {
    let out = out_dir("bad");
    let o = sim(&["no-such-scenario"], &out);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("no-such-scenario") && e.contains("six-obstacles"),
        "{e}"
    );
    let o = sim(&["track", "--set", "lidar.beams_per_turn=3"], &out);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("lidar.beams_per_turn"), "{e}");
    let o = sim(&["track", "--set", "lidar.bogus=3"], &out);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("bogus"));
    std::fs::create_dir_all(&out).unwrap();
    let file = out.join("broken.toml");
    std::fs::write(&file, "duration_s = [").unwrap();
    let o = sim(&[file.to_str().unwrap()], &out);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("broken.toml"));
}

#[test]
fn list_and_print_builtins() {
    let o = std::process::Command::new(agrinav_bin())
        .args(["sim", "--list"])
        .output()
        .unwrap();
    assert!(o.status.success());
    let s = String::from_utf8_lossy(&o.stdout);
    for n in ["track", "six-obstacles", "orchard"] {
        assert!(s.contains(n), "{s}");
    }
    let o = std::process::Command::new(agrinav_bin())
        .args(["sim", "--print", "six-obstacles"])
        .output()
        .unwrap();
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("diameter_m = 0.2"));
}

// Scenario behaviour on the wired step controller (six-obstacles, orchard, blinding light).

fn assert_run_ok(r: &Value) {
    assert_eq!(r["completed"], true, "{r:#}");
    assert_eq!(r["collided"], false, "{r:#}");
    assert_eq!(r["passed"], true, "{r:#}");
}

#[test]
fn six_obstacles_short_passes_at_all_three_speeds() {
    let out = out_dir("six");
    let o = sim(
        &[
            "six-obstacles",
            "--json",
            "--set",
            "track.points=[[0.0,0.0],[5.8,0.0]]",
        ],
        &out,
    );
    let v = json_of(&o);
    let rs = runs(&v);
    assert_eq!(rs.len(), 3);
    let speeds: Vec<f64> = rs
        .iter()
        .map(|r| r["speed_mps"].as_f64().unwrap())
        .collect();
    assert_eq!(speeds, vec![0.25, 0.5, 1.0]);
    for r in rs {
        assert_run_ok(r);
        assert!(r["min_clearance_m"].as_f64().unwrap() > 0.0, "{r:#}");
        assert!(
            r["mode_time_s"]["avoid"].as_f64().unwrap_or(0.0) > 0.0,
            "never avoided: {r:#}"
        );
    }
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// §5.3 shortened to its first straight and right turn: the robot follows the tape, reaches the
/// goal, and its deviations are within the scenario's criteria.
#[test]
fn track_short_passes_its_criteria() {
    let out = out_dir("track");
    let o = sim(
        &[
            "track",
            "--json",
            "--set",
            "track.pieces=[{straight={length_m=2.0944}},{arc={radius_m=1.3333,angle_deg=-45.0}},{straight={length_m=1.2}}]",
        ],
        &out,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v = json_of(&o);
    let r = &runs(&v)[0];
    assert_run_ok(r);
    assert_eq!(r["scenario"], "track");
    for key in ["lateral_dev_cm", "heading_dev_deg"] {
        for f in ["min", "max", "rms"] {
            assert!(r[key][f].is_number(), "{key}.{f}: {r:#}");
        }
    }
    assert!(r["wheel_rpm_spread_straight"].is_number(), "{r:#}");
    assert!(r["time_s"].as_f64().unwrap() > 10.0);
    // Files: CSV of every step and the four figures, SVG and PNG.
    let dir = out.join("track_0.21mps");
    let csv = std::fs::read_to_string(dir.join("steps.csv")).unwrap();
    let steps = r["steps"].as_u64().unwrap() as usize;
    assert_eq!(csv.lines().count(), steps + 1);
    assert!(csv.starts_with("step,t_s,x_m,y_m,"));
    for fig in ["trajectory", "wheels", "lateral", "heading"] {
        let svg = std::fs::read_to_string(dir.join(format!("{fig}.svg"))).unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        let png = std::fs::read(dir.join(format!("{fig}.png"))).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    }
    let summary: Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary, v);
}

/// The orchard from just before the U-turn: around the row end and past the tube in the next
/// alley, between the tree rows.
#[test]
fn orchard_short_passes() {
    let out = out_dir("orchard");
    let o = sim(
        &[
            "orchard",
            "--json",
            "--set",
            "start.station_m=10.5",
            "--set",
            "goal.station_m=23.0",
        ],
        &out,
    );
    let v = json_of(&o);
    let r = &runs(&v)[0];
    assert_run_ok(r);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// A blinding light (gain 8: the frame saturates) from 1 s on: the track is lost; the robot must
/// not collide and must not keep following a track it cannot see.
#[test]
fn blinding_light_makes_the_robot_stop_or_slow_safely() {
    let out = out_dir("blind");
    let v = run_with(
        &out,
        &[
            "--set",
            "lighting.changes=[{at_s=0.0,gain=1.0},{at_s=1.0,gain=1.0},{at_s=1.2,gain=8.0}]",
        ],
    );
    let r = &runs(&v)[0];
    assert_eq!(r["collided"], false, "{r:#}");
    let rows = csv_rows(&out);
    // Some steps after the light came on, the controller is no longer in track mode.
    let late: Vec<&Vec<String>> = rows
        .iter()
        .filter(|row| row[1].parse::<f64>().unwrap() >= 3.0)
        .collect();
    assert!(!late.is_empty());
    assert!(
        late.iter().all(|row| row[12] != "track"),
        "still tracking blind"
    );
    // Never faster than the run's cruise speed.
    assert!(
        rows.iter()
            .all(|row| row[10].parse::<f64>().unwrap() <= 0.5 + 1e-9)
    );
}
