//! `agrinav sim --record`: a co-simulation run recorded to MCAP replays through `agrinav replay`
//! with zero differences (the recorded configuration is used without `--config`), the recording
//! holds every input the controller took (LiDAR scans, camera frames, odometry), and a changed
//! configuration is reported as differing outputs.

use agrinav_bridge::record::run::read_run;
use std::path::Path;
use std::process::Output;

fn agrinav(args: &[&str]) -> Output {
    // Every command here ends by itself.
    agrinav_tests::run_agrinav(args)
}

fn text(o: &Output) -> String {
    agrinav_tests::output_text(o)
}

fn record_sim(dir: &Path, scenario: &str, record: &Path) {
    let o = agrinav(&[
        "sim",
        scenario,
        "--set",
        "duration_s=2",
        "--no-plots",
        "--out",
        dir.join("out").to_str().unwrap(),
        "--record",
        record.to_str().unwrap(),
    ]);
    // The shortened run does not reach the goal (exit 1); it must not fail otherwise.
    assert!(
        matches!(o.status.code(), Some(0 | 1)),
        "sim failed: {}",
        text(&o)
    );
    assert!(text(&o).contains("recorded 20 steps to"), "{}", text(&o));
}

#[test]
fn a_recorded_sim_run_replays_with_zero_differences() {
    let dir = std::env::temp_dir().join(format!("agrinav-sim-record-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let run = dir.join("track.mcap");
    record_sim(&dir, "track", &run);

    let bytes = std::fs::read(&run).unwrap();
    let recorded = read_run(&bytes);
    assert_eq!(recorded.damage, None);
    assert_eq!(recorded.steps.len(), 20);
    assert!(recorded.config_toml.is_some(), "config not recorded");
    // Every step took odometry; the 10 Hz LiDAR and camera give a scan and a frame each step.
    for s in &recorded.steps {
        assert!(s.step.odometry.is_some());
        assert!(s.step.scan.is_some());
        let f = s.step.frame.as_ref().expect("frame");
        assert_eq!(f.data.len(), (f.stride_bytes * f.height) as usize);
        assert!(s.recorded.is_some());
    }

    let o = agrinav(&["replay", run.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("compared 20, 0 differ"), "{}", text(&o));

    // The same inputs through a differently tuned controller: reported, exit status 1.
    let o = agrinav(&[
        "replay",
        run.to_str().unwrap(),
        "--set",
        "vision.speed_gain_mps=0.1",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("compared 20, 20 differ"), "{}", text(&o));

    // The defaults are not the sim's configuration (its speed and robot are): replaying with
    // an explicit default config file differs too, so the recorded config really is used.
    let empty = dir.join("empty.toml");
    std::fs::write(&empty, "").unwrap();
    let o = agrinav(&[
        "replay",
        run.to_str().unwrap(),
        "--config",
        empty.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));

    // A directory gets one file per run, named after scenario and speed.
    let rec_dir = dir.join("runs");
    record_sim(&dir, "track", &rec_dir);
    let one = rec_dir.join("track_0.21mps.mcap");
    let o = agrinav(&["replay", one.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    std::fs::remove_dir_all(&dir).ok();
}

/// `agrinav ros --record` through the ROS node's step path (`--replay-recording`, no master):
/// the steps it records replay with zero differences under the configuration it recorded.
#[test]
fn the_ros_node_step_path_records_a_replayable_run() {
    let dir = std::env::temp_dir().join(format!("agrinav-ros-record-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let sim = dir.join("sim.mcap");
    record_sim(&dir, "track", &sim);
    let steps: Vec<_> = read_run(&std::fs::read(&sim).unwrap())
        .steps
        .into_iter()
        .map(|s| s.step)
        .collect();
    let bin = dir.join("steps.bin");
    std::fs::write(&bin, agrinav_controller::step::recording::encode(&steps)).unwrap();
    let ros = dir.join("ros.mcap");
    let o = agrinav(&[
        "ros",
        "--replay-recording",
        bin.to_str().unwrap(),
        "--record",
        ros.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(String::from_utf8_lossy(&o.stdout).lines().count(), 20);
    let run = read_run(&std::fs::read(&ros).unwrap());
    assert_eq!(run.steps.len(), 20);
    // The recorded inputs are the inputs the node was given, bit for bit.
    assert!(run.steps.iter().zip(&steps).all(|(r, s)| r.step == *s));
    let o = agrinav(&["replay", ros.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("compared 20, 0 differ"), "{}", text(&o));
    std::fs::remove_dir_all(&dir).ok();
}
