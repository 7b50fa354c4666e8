//! `agrinav replay`: a run recorded from the serial LiDAR (`rplidar scan --control --record`)
//! replays with zero differences, a tampered output is reported, a truncated file replays its
//! readable prefix and says so, and `--out` writes a run that replays identically.

use agrinav_bridge::record::RecorderOptions;
use agrinav_bridge::record::run::{RunRecorder, read_run};
use agrinav_controller::Config;
use agrinav_controller::lidar::Scan;
use agrinav_controller::step::recording::RecordedStep;
use agrinav_controller::step::{Controller, Outputs};
use agrinav_tests::rplidar_emulator::{Emulator, EmulatorConfig};
use std::process::Output;

fn agrinav(args: &[&str]) -> Output {
    // Every command here ends by itself.
    agrinav_tests::run_agrinav(args)
}

fn text(o: &Output) -> String {
    agrinav_tests::output_text(o)
}

#[test]
fn a_recorded_serial_run_replays_identically_and_a_truncated_one_replays_its_prefix() {
    let dir = std::env::temp_dir().join(format!("agrinav-replay-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let run = dir.join("run.mcap");
    let emu = Emulator::spawn(EmulatorConfig::default());
    let o = agrinav(&[
        "rplidar",
        "scan",
        "--port",
        &emu.path,
        "--count",
        "12",
        "--control",
        "--record",
        run.to_str().unwrap(),
        "--record-chunk-kib",
        "64",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("recorded 12 scans and 12 controller steps"),
        "{}",
        text(&o)
    );
    drop(emu);

    let bytes = std::fs::read(&run).unwrap();
    let recorded = read_run(&bytes);
    assert_eq!(recorded.steps.len(), 12);
    assert!(recorded.damage.is_none());
    assert!(
        recorded
            .steps
            .iter()
            .all(|s| s.recorded.is_some() && s.step.scan.is_some())
    );
    // The recorded scans are the driver's (3560 beams, rplidar_ros convention).
    assert_eq!(
        recorded.steps[0]
            .step
            .scan
            .as_ref()
            .unwrap()
            .0
            .ranges_m
            .len(),
        3560
    );

    let replayed = dir.join("replayed.mcap");
    let o = agrinav(&[
        "replay",
        run.to_str().unwrap(),
        "--out",
        replayed.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("replayed 12 steps"), "{}", text(&o));
    assert!(text(&o).contains("compared 12, 0 differ"), "{}", text(&o));
    // The replayed run has the same inputs and outputs as the recording.
    let again = read_run(&std::fs::read(&replayed).unwrap());
    assert_eq!(again.steps, recorded.steps);

    // Cut the file in the middle of its last chunk: the chunks before it still replay, the
    // damage is named.
    let summary = mcap::Summary::read(&bytes).unwrap().expect("summary");
    assert!(
        summary.chunk_indexes.len() >= 3,
        "64 KiB chunks: {}",
        summary.chunk_indexes.len()
    );
    let last = summary.chunk_indexes.last().unwrap();
    let cut_at = (last.chunk_start_offset + last.chunk_length / 2) as usize;
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..cut_at]).unwrap();
    let o = agrinav(&["replay", cut.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    assert!(t.contains("file damaged"), "{t}");
    let number_after = |key: &str| -> usize {
        t.split(key)
            .nth(1)
            .and_then(|s| s.split([' ', ',']).next())
            .and_then(|s| s.parse().ok())
            .expect(&t)
    };
    // Something of the last chunk is lost: steps, or the outputs recorded with the last step.
    let (steps, compared) = (number_after("replayed "), number_after("compared "));
    assert!(steps > 0 && compared < 12 && compared <= steps, "{t}");
    assert_eq!(t.matches("differ").count(), 1);
    assert!(t.contains(", 0 differ"), "{t}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_tampered_output_is_reported_as_a_difference() {
    let path = std::env::temp_dir().join(format!("agrinav-tampered-{}.mcap", std::process::id()));
    let mut ctl = Controller::new(Config::default()).unwrap();
    let mut rec = RunRecorder::create(&path, RecorderOptions::default()).unwrap();
    let mut out = Outputs::default();
    for k in 0..6i64 {
        let scan = Scan {
            stamp_us: 1_000_000 + k * 100_000,
            angle_min_rad: -std::f64::consts::PI,
            angle_increment_rad: std::f64::consts::TAU / 360.0,
            range_min_m: 0.15,
            range_max_m: 12.0,
            ranges_m: (0..360).map(|i| 2.0 + (i % 7) as f32 * 0.1).collect(),
            intensities: Vec::new(),
        };
        let step = RecordedStep {
            time_us: scan.stamp_us,
            scan: Some((scan, None)),
            frame: None,
            odometry: None,
        };
        ctl.step_into(&step.inputs(), &mut out);
        let mut written = out.clone();
        if k == 4 {
            written.v_mps += 0.25;
        }
        rec.step(&step, &written).unwrap();
    }
    rec.finish().unwrap();
    let o = agrinav(&["replay", path.to_str().unwrap(), "--show", "3"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let t = text(&o);
    assert!(t.contains("compared 6, 1 differ"), "{t}");
    assert!(t.contains("step 4 (t = 1400000 us)"), "{t}");
    let _ = std::fs::remove_file(&path);
}

#[test]
fn replay_of_a_non_mcap_file_reports_the_damage() {
    let path = std::env::temp_dir().join(format!("agrinav-notmcap-{}.mcap", std::process::id()));
    std::fs::write(&path, b"this is not an MCAP file").unwrap();
    let o = agrinav(&["replay", path.to_str().unwrap()]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(
        t.contains("replayed 0 steps") && t.contains("file damaged: not a readable MCAP file"),
        "{t}"
    );
    let _ = std::fs::remove_file(&path);
}
