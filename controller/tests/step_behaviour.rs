//! What the wired step does over the synthetic orchard sequence (see `common::sequence`): track
//! following with priority, a hand-over to LiDAR avoidance as the obstacle closes in, the return
//! to the track, and each awkward input reported as its fault without upsetting the rest.

mod common;

use agrinav_controller::Config;
use agrinav_controller::step::{Controller, InputFaults, Mode, Outputs, Reason, SafetyFlags};

fn run(steps: &[agrinav_controller::step::recording::RecordedStep]) -> Vec<Outputs> {
    let mut c = Controller::new(Config::default()).unwrap();
    steps.iter().map(|s| c.step(&s.inputs())).collect()
}

#[test]
fn orchard_sequence_modes_faults_and_hand_overs() {
    let steps = common::sequence(260, 720, 160, 120);
    let out = run(&steps);
    let cfg = Config::default();

    // Track following from the first step: camera and scan agree there is a clear track.
    assert!(
        out[..85]
            .iter()
            .enumerate()
            .all(|(k, o)| o.mode == Mode::Track || k == 50 || k == 80),
        "{:?}",
        out[..85].iter().map(|o| o.mode).collect::<Vec<_>>()
    );
    assert!(out[5].vision.track_found && out[5].vision.geometry_valid);
    assert!(!out[5].obstacles.is_empty(), "trunks are obstacles");

    // The malformed scan and frame are reported; the other sensor and the last good result carry on.
    assert!(out[50].faults.contains(InputFaults::SCAN_INVALID));
    assert_eq!(out[50].mode, Mode::Track);
    assert!(out[80].faults.contains(InputFaults::CAMERA_INVALID));
    assert_eq!(out[80].mode, Mode::Track);

    // The obstacle (3 m ahead at step 0, 0.02 m closer per step) makes LiDAR take over.
    let first_avoid = out
        .iter()
        .position(|o| o.mode == Mode::Avoid)
        .expect("avoidance");
    assert!(
        (85..110).contains(&first_avoid),
        "first avoid at {first_avoid}"
    );
    assert_eq!(out[first_avoid].reason, Reason::ObstacleAhead);
    assert!(out[first_avoid].lidar_direction_rad.is_some());

    // Time running backwards: the step is not run and the robot stands still.
    assert_eq!(
        (out[120].mode, out[120].reason),
        (Mode::Fault, Reason::InvalidInput)
    );
    assert_eq!(out[120].faults, InputFaults::TIME_BACKWARDS);
    assert_eq!((out[120].v_mps, out[120].omega_radps), (0.0, 0.0));

    // Once the obstacle has gone, the robot returns to the track through the hysteresis.
    let back = (first_avoid..200)
        .find(|&k| out[k].mode == Mode::Track)
        .expect("re-acquired");
    assert!(
        out[first_avoid..back]
            .iter()
            .any(|o| o.reason == Reason::Reacquiring)
    );
    assert!(out[back..200].iter().all(|o| o.mode == Mode::Track));

    // The sensor dropout at 200..208 stops the robot with the reason, then it drives on.
    let stale: Vec<_> = (200..212).filter(|&k| out[k].mode == Mode::Stop).collect();
    assert!(stale.len() >= 5, "{stale:?}");
    for &k in &stale {
        assert_eq!(out[k].reason, Reason::ScanStale);
        assert!(out[k].safety.contains(SafetyFlags::STOP_SCAN_STALE));
        assert!(out[k].faults.contains(InputFaults::SCAN_STALE));
        assert_eq!((out[k].v_mps, out[k].omega_radps), (0.0, 0.0));
    }
    assert!(out[215..].iter().all(|o| o.mode == Mode::Track));

    // Mode changes are few: no chatter.
    let changes = out.windows(2).filter(|w| w[0].mode != w[1].mode).count();
    assert!(changes <= 10, "{changes} mode changes");

    // Every command respects the limits, and the wheels realise (v, ω).
    let c = &cfg.control;
    for (k, o) in out.iter().enumerate() {
        assert!(o.v_mps.abs() <= c.max_speed_mps && o.omega_radps.abs() <= c.max_yaw_rate_rps);
        let v = 0.5 * (o.wheel_left_radps + o.wheel_right_radps) * c.wheel_radius_m;
        let w = (o.wheel_right_radps - o.wheel_left_radps) * c.wheel_radius_m / c.track_m;
        assert!(
            (v - o.v_mps).abs() < 1e-12 && (w - o.omega_radps).abs() < 1e-12,
            "step {k}"
        );
        assert!(
            (o.wheel_left_rpm - o.wheel_left_radps * 60.0 / std::f64::consts::TAU).abs() < 1e-9
        );
        if k > 0 && o.mode != Mode::Stop && o.mode != Mode::Fault && out[k - 1].mode != Mode::Fault
        {
            assert!((o.v_mps - out[k - 1].v_mps).abs() <= cfg.safety.max_accel_mps2 * 0.1 + 1e-12);
        }
    }
}

#[test]
fn lidar_alone_carries_on_and_no_scan_stops() {
    let mut steps = common::sequence(40, 360, 64, 48);
    for s in &mut steps {
        s.frame = None;
    }
    let out = run(&steps);
    assert!(out[5..].iter().filter(|o| o.scan_ok()).all(|o| {
        o.mode == Mode::Avoid && o.reason == Reason::CameraUnavailable && o.v_mps > 0.0
    }));
    assert!(
        out.iter()
            .all(|o| o.faults.contains(InputFaults::CAMERA_MISSING)
                || o.faults.contains(InputFaults::TIME_BACKWARDS))
    );

    let mut steps = common::sequence(20, 360, 64, 48);
    for s in &mut steps {
        s.scan = None;
    }
    let out = run(&steps);
    for o in &out {
        assert_eq!(
            (o.mode, o.reason, o.v_mps),
            (Mode::Stop, Reason::ScanStale, 0.0)
        );
        assert!(o.faults.contains(InputFaults::SCAN_MISSING));
    }
}

trait ScanOk {
    fn scan_ok(&self) -> bool;
}
impl ScanOk for Outputs {
    fn scan_ok(&self) -> bool {
        !self.faults.intersects(InputFaults(
            InputFaults::SCAN_INVALID.0 | InputFaults::SCAN_STALE.0 | InputFaults::SCAN_MISSING.0,
        ))
    }
}
