//! `agrinav sim --fmu`: the scenario runs as two FMUs (the plant FMU and the controller FMU,
//! loaded with libloading by agrinav's master) and must give byte-identical files to the direct
//! path, for FMI 2 (OSMP frame pointers) and FMI 3 (arrays, Binary frame).

use agrinav_tests::agrinav_bin;
use serde_json::Value;
use std::path::{Path, PathBuf};

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("agrinav-simfmu-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The short `six-obstacles` run of `tests/tests/sim.rs` at 0.5 m/s, `extra` appended.
fn sim(out: &Path, extra: &[&str]) -> std::process::Output {
    let mut cmd = std::process::Command::new(agrinav_bin());
    cmd.args(["sim", "six-obstacles", "--quiet", "--json", "--no-plots"])
        .arg("--out")
        .arg(out)
        .args(["--speed", "0.5"])
        .args([
            "--set",
            "camera.width_px=160",
            "--set",
            "camera.height_px=120",
        ])
        .args(["--set", "track.points=[[0.0,0.0],[5.8,0.0]]"])
        .args(extra);
    let o = cmd.output().expect("run agrinav sim");
    assert!(
        o.status.success(),
        "agrinav sim {extra:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

#[test]
fn two_fmus_give_the_same_csv_and_summary_as_the_direct_path() {
    let direct = out_dir("direct");
    sim(&direct, &[]);
    let csv = "six-obstacles_0.50mps/steps.csv";
    let read = |d: &Path, f: &str| std::fs::read(d.join(f)).unwrap();
    let want_csv = read(&direct, csv);
    let want_json = read(&direct, "summary.json");
    let summary: Value = serde_json::from_slice(&want_json).unwrap();
    let run = &summary["runs"][0];
    // The run is a real one: it avoided the tubes and reached the goal.
    assert_eq!(run["completed"], true, "{run:#}");
    assert_eq!(run["collided"], false, "{run:#}");
    assert!(
        run["mode_time_s"]["avoid"].as_f64().unwrap_or(0.0) > 0.0,
        "{run:#}"
    );
    let rows = String::from_utf8_lossy(&want_csv).lines().count();
    assert!(rows > 50, "only {rows} CSV lines");
    for fmi in ["2", "3"] {
        let d = out_dir(&format!("fmi{fmi}"));
        sim(&d, &["--fmu", fmi]);
        assert!(
            d.join(format!("fmu/agrinav_plant_fmi{fmi}_b3200.fmu"))
                .is_file()
                && d.join(format!("fmu/agrinav_fmi{fmi}_b3200.fmu")).is_file(),
            "FMI {fmi}: the FMUs were not packaged"
        );
        let got_csv = read(&d, csv);
        if got_csv != want_csv {
            let (a, b) = (
                String::from_utf8_lossy(&want_csv),
                String::from_utf8_lossy(&got_csv),
            );
            let first = a.lines().zip(b.lines()).position(|(x, y)| x != y);
            panic!(
                "FMI {fmi}: CSV differs from the direct path (first differing line {first:?}): \
                 {:?} vs {:?}",
                first.and_then(|i| a.lines().nth(i)),
                first.and_then(|i| b.lines().nth(i))
            );
        }
        assert_eq!(
            String::from_utf8_lossy(&read(&d, "summary.json")),
            String::from_utf8_lossy(&want_json),
            "FMI {fmi}: summary differs"
        );
    }
}

/// The plant FMU refuses a scenario whose LiDAR does not match its beam count, with the reason.
#[test]
fn a_plant_fmu_for_another_beam_count_is_refused_with_the_reason() {
    let out = out_dir("beams");
    let mut cmd = std::process::Command::new(agrinav_bin());
    let o = cmd
        .args(["fmu", "build", "--plant", "--beams", "360", "--out"])
        .arg(out.with_extension("fmu"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let system = format!(
        "step_s = 0.1\nstop_s = 0.3\n[[fmu]]\nname = \"plant\"\npath = {:?}\n",
        out.with_extension("fmu")
    );
    std::fs::create_dir_all(&out).unwrap();
    let file = out.join("system.toml");
    std::fs::write(&file, system).unwrap();
    let o = std::process::Command::new(agrinav_bin())
        .args(["fmu", "run"])
        .arg(&file)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("beams_per_turn = 3200") && err.contains("360"),
        "{err}"
    );
}
