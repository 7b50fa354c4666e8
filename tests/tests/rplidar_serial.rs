//! The RPLIDAR serial driver against a device emulator on a pseudo-terminal: the real
//! `serialport` code path, requests and answers byte for byte, scans checked against the
//! emulator's scene geometry (not against our own output), faults and unplug.
//!
//! A pty has no line rate; Linux accepts the 1 000 000 baud setting on it, and should a kernel
//! refuse it the driver opens the port at its current rate and says so in `baud_note` (printed
//! here), which is the honest limit of this test: it checks framing, timing-free protocol and
//! error handling, not the UART's electrical rate.

use agrinav_bridge::rplidar::{
    DriverOptions, ModeChoice, Rplidar, RplidarError, S2_BAUD, ScanStream,
};
use agrinav_controller::lidar::Scan;
use agrinav_tests::rplidar_emulator::{Emulator, EmulatorConfig, Fault, scene_mm};
use std::f64::consts::PI;
use std::sync::mpsc;
use std::time::Duration;

fn open(emu: &Emulator, opts: DriverOptions) -> Rplidar {
    let l = Rplidar::open(&emu.path, S2_BAUD, opts).expect("open the pty slave");
    if let Some(note) = &l.baud_note {
        eprintln!("note: {note}");
    }
    l
}

fn start(emu: &Emulator, choice: ModeChoice, opts: DriverOptions) -> ScanStream {
    match open(emu, opts).start_scan(&choice) {
        Ok(s) => s,
        Err(e) => panic!("start_scan: {e}"),
    }
}

/// Runs `f` on a thread and fails the test (instead of hanging) if it takes more than 60 s.
fn bounded<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    rx.recv_timeout(Duration::from_secs(60))
        .expect("the driver hung")
}

/// Every finite beam must lie on the scene: its ROS angle θ maps back to the raw angle π − θ,
/// and the range must be within the scene's distances over ±`win_deg` around it (binning with
/// angle compensation smears a node over ~1°) plus `tol_mm` of quantisation.
fn check_geometry(s: &Scan, win_deg: f64, tol_mm: f64) -> usize {
    let mut finite = 0;
    for (i, &r) in s.ranges_m.iter().enumerate() {
        if !r.is_finite() {
            continue;
        }
        finite += 1;
        let theta = s.angle_min_rad + i as f64 * s.angle_increment_rad;
        let raw = (PI - theta).to_degrees().rem_euclid(360.0);
        let (mut lo, mut hi) = (f64::MAX, f64::MIN);
        let steps = (2.0 * win_deg / 0.01) as i32;
        for k in 0..=steps {
            let d = f64::from(scene_mm(raw - win_deg + f64::from(k) * 0.01));
            if d > 0.0 {
                lo = lo.min(d);
                hi = hi.max(d);
            }
        }
        let mm = f64::from(r) * 1000.0;
        assert!(
            mm >= lo - tol_mm && mm <= hi + tol_mm,
            "beam {i} (raw {raw:.2}°): {mm} mm not in [{lo}, {hi}]"
        );
    }
    finite
}

fn min_range_near(s: &Scan, ros_deg: f64) -> f32 {
    s.ranges_m
        .iter()
        .enumerate()
        .filter(|(i, _)| {
            let a = (s.angle_min_rad + *i as f64 * s.angle_increment_rad).to_degrees();
            (a - ros_deg).abs() < 3.0
        })
        .map(|(_, r)| *r)
        .fold(f32::INFINITY, f32::min)
}

#[test]
fn info_reports_the_device_and_its_modes() {
    let emu = Emulator::spawn(EmulatorConfig::default());
    let path = emu.path.clone();
    let rep = bounded(move || {
        let mut l = Rplidar::open(&path, S2_BAUD, DriverOptions::default()).expect("open");
        l.report().expect("report")
    });
    assert_eq!(rep.info.model_name(), "S2M1");
    assert_eq!(rep.info.firmware, 0x0102);
    assert_eq!(rep.info.hardware, 18);
    assert_eq!(rep.info.serial_hex(), "000102030405060708090A0B0C0D0E0F");
    assert_eq!(rep.health.status_name(), "OK");
    let sr = rep.sample_rate.expect("sample rate");
    assert_eq!((sr.std_us, sr.express_us), (62, 31));
    assert_eq!(rep.typical_mode, 1);
    let names: Vec<&str> = rep.modes.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["Standard", "DenseBoost", "UltraDense"]);
    assert_eq!(rep.modes[1].us_per_sample(), 31.25);
    assert_eq!(rep.modes[1].max_distance_m(), 30.0);
    assert_eq!(rep.modes[1].answer, 0x85);
    let reqs = emu.requests();
    assert_eq!(reqs[0].cmd, 0x25, "STOP first");
    assert!(
        reqs.iter().all(|r| r.checksum_ok),
        "every request checksum (XOR incl. 0xA5) verified by the device"
    );
    // conf 0x71 for mode 1: payload 71 00 00 00 01 00.
    assert!(
        reqs.iter()
            .any(|r| r.cmd == 0x84 && r.payload == [0x71, 0, 0, 0, 1, 0])
    );
}

#[test]
fn dense_boost_scans_match_the_scene() {
    let emu = Emulator::spawn(EmulatorConfig::default());
    let path = emu.path.clone();
    let (scans, stats) = bounded(move || {
        let mut st = match Rplidar::open(&path, S2_BAUD, DriverOptions::default())
            .unwrap()
            .start_scan(&ModeChoice::Typical)
        {
            Ok(s) => s,
            Err(e) => panic!("{e}"),
        };
        assert_eq!(st.mode().name, "DenseBoost");
        let mut out = Vec::new();
        for _ in 0..4 {
            let mut s = Scan::default();
            st.next_scan(&mut s).expect("scan");
            out.push(s);
        }
        let stats = st.stats();
        st.stop().expect("stop");
        (out, stats)
    });
    for s in &scans {
        // rplidar_ros with angle compensation at 31.25 µs and 10 Hz: 3560 beams over −π..π.
        assert_eq!(s.ranges_m.len(), 3560);
        assert!((s.angle_min_rad + PI).abs() < 1e-6);
        assert!((s.angle_min_rad + 3559.0 * s.angle_increment_rad - PI).abs() < 1e-5);
        assert_eq!(s.range_max_m, 30.0);
        let finite = check_geometry(s, 1.2, 2.0);
        assert!(finite > 3300, "{finite} finite beams");
        // The post at raw 45° is at ROS +135°, 1.3 m in front of the wall at 5.66 m.
        let near = min_range_near(s, 135.0);
        assert!((1.29..1.32).contains(&near), "post at {near} m");
        // The open door (raw 200-210°) is at ROS −20..−30°: no return.
        assert!(min_range_near(s, -25.0).is_infinite());
    }
    // The emulated turns are identical, so the scans are too (bit for bit, stamps aside).
    assert_eq!(scans[1].ranges_m, scans[2].ranges_m);
    assert_eq!(scans[2].intensities, scans[3].intensities);
    assert_eq!(stats.checksum_errors, 0);
    let reqs = emu.requests();
    assert!(
        reqs.iter()
            .any(|r| r.cmd == 0xA8 && r.payload == 600u16.to_le_bytes()),
        "motor at 600 rpm"
    );
    assert!(
        reqs.iter()
            .any(|r| r.cmd == 0x82 && r.payload == [1, 0, 0, 0, 0]),
        "EXPRESS_SCAN in mode 1"
    );
    assert_eq!(reqs.last().unwrap().cmd, 0x25, "STOP at the end");
}

#[test]
fn ultra_dense_and_standard_modes_match_the_scene() {
    for (choice, beams, tol) in [
        (ModeChoice::Name("UltraDense".into()), 3560, 6.0),
        (ModeChoice::Id(0), 1960, 2.0),
    ] {
        let emu = Emulator::spawn(EmulatorConfig::default());
        let mut st = start(&emu, choice.clone(), DriverOptions::default());
        for _ in 0..2 {
            let mut s = Scan::default();
            bounded_scan(&mut st, &mut s).expect("scan");
            assert_eq!(s.ranges_m.len(), beams, "{choice:?}");
            let finite = check_geometry(&s, 1.5, tol);
            assert!(finite > beams * 9 / 10, "{choice:?}: {finite} finite");
        }
    }
}

fn bounded_scan(st: &mut ScanStream, s: &mut Scan) -> Result<(), RplidarError> {
    // next_scan returns within the silence timeout by construction; the emulator's unit bound
    // ends every stream.
    st.next_scan(s)
}

#[test]
fn corrupted_bytes_and_a_restart_do_not_bend_the_scan() {
    let faults = vec![
        (100, Fault::Garbage(vec![0x11, 0xA2, 0x33, 0xA5, 0x5A])),
        (150, Fault::Flip(30)),
        (200, Fault::Truncate(50)),
        (260, Fault::Restart),
        (330, Fault::Garbage(vec![0xAA; 7])),
    ];
    let emu = Emulator::spawn(EmulatorConfig {
        faults,
        ..EmulatorConfig::default()
    });
    let mut st = start(&emu, ModeChoice::Typical, DriverOptions::default());
    for _ in 0..6 {
        let mut s = Scan::default();
        st.next_scan(&mut s).expect("scan");
        assert_eq!(s.ranges_m.len(), 3560);
        // No capsule is stretched over a gap: every beam still lies on the scene.
        let finite = check_geometry(&s, 1.2, 2.0);
        assert!(finite > 3000, "{finite}");
    }
    let stats = st.stats();
    assert!(stats.checksum_errors >= 2, "{stats:?}");
    assert_eq!(stats.restarts, 2, "{stats:?}");
    assert!(stats.bytes_skipped >= 5, "{stats:?}");
}

#[test]
fn unplug_gives_a_typed_error_and_stops() {
    let emu = Emulator::spawn(EmulatorConfig {
        faults: vec![(300, Fault::Unplug)],
        ..EmulatorConfig::default()
    });
    let path = emu.path.clone();
    let (ok, err) = bounded(move || {
        let mut st = match Rplidar::open(&path, S2_BAUD, DriverOptions::default())
            .unwrap()
            .start_scan(&ModeChoice::Typical)
        {
            Ok(s) => s,
            Err(e) => panic!("{e}"),
        };
        let mut s = Scan::default();
        let mut ok = 0;
        for _ in 0..20 {
            match st.next_scan(&mut s) {
                Ok(()) => ok += 1,
                Err(e) => return (ok, Some(e)),
            }
        }
        (ok, None)
    });
    // Rotations complete at the 0° crossings of capsules 80, 160 and 240.
    assert_eq!(
        ok, 3,
        "300 capsules = 3.75 turns: three complete rotations before the unplug"
    );
    let e = err.expect("an error after the unplug");
    assert!(matches!(e, RplidarError::Unplugged(_)), "{e:?}");
    assert!(e.to_string().contains("unplugged"));
    drop(emu);
}

#[test]
fn a_silent_device_gives_a_typed_error() {
    let emu = Emulator::spawn(EmulatorConfig {
        faults: vec![(120, Fault::Silence)],
        ..EmulatorConfig::default()
    });
    let opts = DriverOptions {
        silence_timeout: Duration::from_millis(300),
        ..DriverOptions::default()
    };
    let mut st = start(&emu, ModeChoice::Typical, opts);
    let mut s = Scan::default();
    st.next_scan(&mut s)
        .expect("first rotation (capsules 0-80)");
    let e = st.next_scan(&mut s).expect_err("silence");
    assert!(matches!(e, RplidarError::Silent { ms: 300 }), "{e:?}");
}

#[test]
fn a_mute_device_times_out_and_a_missing_port_fails_to_open() {
    let emu = Emulator::spawn(EmulatorConfig {
        mute: true,
        ..EmulatorConfig::default()
    });
    let opts = DriverOptions {
        answer_timeout: Duration::from_millis(200),
        ..DriverOptions::default()
    };
    let mut l = open(&emu, opts);
    let e = l.device_info().expect_err("no answer");
    assert!(
        matches!(
            e,
            RplidarError::Timeout {
                what: "GET_INFO",
                ms: 200
            }
        ),
        "{e:?}"
    );
    let e = Rplidar::open(
        "/dev/agrinav-no-such-port",
        S2_BAUD,
        DriverOptions::default(),
    )
    .err()
    .expect("no port");
    assert!(matches!(e, RplidarError::Open { .. }), "{e:?}");
}
