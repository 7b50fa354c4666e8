use super::*;

#[test]
fn builtins_parse_and_build() {
    for (name, _) in BUILTIN {
        let s = Scenario::builtin::<&str>(name, &[]).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(s.name, *name);
        let w = s.world().unwrap();
        assert!(w.track.length_m() > 1.0);
        // Round trip: the serialised form parses to the same scenario.
        let again = Scenario::from_toml_str::<&str>(&s.to_toml_string(), &[]).unwrap();
        assert_eq!(again, s, "{name}");
    }
}

/// The track scenario's turns start and end where §5.3 says, at the paper's 20 r/min.
#[test]
fn track_turns_are_at_the_papers_samples() {
    let s = Scenario::builtin::<&str>("track", &[]).unwrap();
    let t = s.track().unwrap();
    let v = crate::plant::robot::rpm_to_rad_s(20.0) * s.robot.wheel_radius_m;
    assert!((s.speeds_mps[0] - v).abs() < 1e-4);
    // Walk the centre line at v and record where curved edges begin and end, in samples.
    let mut changes = Vec::new();
    let mut prev = false;
    let mut station = 0.0;
    for e in 0..t.edge_count() {
        let c = t.is_curved(e);
        if c != prev {
            changes.push((station / v / s.period_s).round() as i64);
            prev = c;
        }
        let (a, b) = (t.points()[e], t.points()[e + 1]);
        station += (b[0] - a[0]).hypot(b[1] - a[1]);
    }
    // Chords are a hair shorter than arcs: allow one sample.
    let want = [100, 150, 250, 290];
    assert_eq!(changes.len(), 4, "{changes:?}");
    for (g, w) in changes.iter().zip(want) {
        assert!((g - w).abs() <= 1, "{changes:?}");
    }
    // Right turn first: heading goes negative.
    let mid = t.point_at(2.6);
    assert!(mid[2] < 0.0);
}

#[test]
fn six_obstacles_has_six_twenty_cm_tubes_and_three_speeds() {
    let s = Scenario::builtin::<&str>("six-obstacles", &[]).unwrap();
    let w = s.world().unwrap();
    assert_eq!(w.obstacles.len(), 6);
    assert!(w.obstacles.iter().all(|o| o.diameter_m() == Some(0.2)));
    assert_eq!(s.speeds_mps, vec![0.25, 0.5, 1.0]);
}

#[test]
fn orchard_has_rows_shadows_and_obstacles_on_track() {
    let s = Scenario::builtin::<&str>("orchard", &[]).unwrap();
    let w = s.world().unwrap();
    let trunks = w
        .obstacles
        .iter()
        .filter(|o| o.kind == crate::plant::ObstacleKind::Trunk)
        .count();
    assert_eq!(trunks, 3 * 7);
    assert_eq!(w.shadows.len(), trunks);
    let on_track = w
        .obstacles
        .iter()
        .filter(|o| o.kind == crate::plant::ObstacleKind::Obstacle)
        .filter(|o| w.track.project(o.center).left_offset_m.abs() < 0.2)
        .count();
    assert_eq!(on_track, 2);
    // The U-turn ends heading back along -x.
    let end = w.track.point_at(w.track.length_m());
    assert!((end[2].abs() - std::f64::consts::PI).abs() < 1e-9);
}

#[test]
fn overrides_apply_and_unknown_keys_are_named() {
    let s = Scenario::builtin(
        "track",
        &["duration_s=5", "lidar.beams_per_turn=400", "seed=9"],
    )
    .unwrap();
    assert_eq!(s.duration_s, 5.0);
    assert_eq!(s.lidar.beams_per_turn, 400);
    assert_eq!(s.seed, 9);
    let e = Scenario::builtin("track", &["lidar.beams=400"]).unwrap_err();
    assert!(e.to_string().contains("beams"), "{e}");
    let e = Scenario::builtin("track", &["duration_s"]).unwrap_err();
    assert!(matches!(e, ScenarioError::Override(..)), "{e}");
    let e = Scenario::builtin("track", &["duration_s=-1"]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "scenario: `duration_s` must be finite and > 0, got -1"
    );
    let e = Scenario::builtin("track", &["robot.wheel_radius_m=0"]).unwrap_err();
    assert!(e.to_string().contains("robot.wheel_radius_m"), "{e}");
    let e = Scenario::builtin::<&str>("nope", &[]).unwrap_err();
    assert!(
        e.to_string().contains("track, six-obstacles, orchard"),
        "{e}"
    );
}

#[test]
fn bad_documents_are_typed_errors() {
    for (text, needle) in [
        ("duration_s = ", "scenario"),
        (
            "nonsense = 1\n[track]\npoints = [[0.0,0.0],[1.0,0.0]]",
            "nonsense",
        ),
        ("[track]\npoints = [[0.0,0.0],[0.0,0.0]]", "track"),
        ("[track]\n", "exactly one of"),
        (
            "obstacles = [{ center = [1.0, 0.0], diameter_m = -0.2 }]\n[track]\npoints = [[0.0,0.0],[1.0,0.0]]",
            "diameter",
        ),
        (
            "[[faults]]\nkind = \"lidar_off\"\nstart_s = 3.0\nend_s = 1.0\n[track]\npoints = [[0.0,0.0],[1.0,0.0]]",
            "faults[0]",
        ),
        (
            "[camera]\nnoise_sigma = -1.0\n[track]\npoints = [[0.0,0.0],[1.0,0.0]]",
            "camera.noise_sigma",
        ),
    ] {
        let e = Scenario::from_toml_str::<&str>(text, &[]).unwrap_err();
        assert!(e.to_string().contains(needle), "{text:?}: {e}");
    }
}

#[test]
fn minimal_user_scenario_takes_defaults() {
    let s = Scenario::from_toml_str::<&str>(
        "name = \"mine\"\n[track]\npoints = [[0.0, 0.0], [3.0, 0.0], [3.0, 3.0]]\n",
        &[],
    )
    .unwrap();
    assert_eq!(s.period_s, 0.1);
    assert_eq!(s.lidar.beams_per_turn, 3200);
    let t = s.track().unwrap();
    assert!((s.goal_station_m(&t) - 4.5).abs() < 1e-12);
}

#[test]
fn lighting_gain_is_piecewise_linear() {
    let s = Scenario::from_toml_str::<&str>(
        "[track]\npoints = [[0.0, 0.0], [3.0, 0.0]]\n[[lighting.changes]]\nat_s = 2.0\ngain = 1.0\n[[lighting.changes]]\nat_s = 4.0\ngain = 5.0\n[[faults]]\nkind = \"camera_off\"\nstart_s = 1.0\nend_s = 2.0\n",
        &[],
    )
    .unwrap();
    assert_eq!(s.lighting_gain(0.0), 1.0);
    assert_eq!(s.lighting_gain(3.0), 3.0);
    assert_eq!(s.lighting_gain(10.0), 5.0);
    assert!(s.fault_active(FaultKind::CameraOff, 1.5));
    assert!(!s.fault_active(FaultKind::CameraOff, 2.0));
    assert!(!s.fault_active(FaultKind::LidarOff, 1.5));
}
