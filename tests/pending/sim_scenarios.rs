//! NOT COMPILED YET: scenario tests of `agrinav sim` that fail today and are kept as the
//! acceptance tests to reach. Append each to `tests/tests/sim.rs` (they use its helpers and
//! `assert_run_ok`) once it passes:
//! - track short: about ±20 cm lateral deviation until the track-following loop is tuned;
//! - orchard short: at the tests' 160×120 camera the robot leaves its alley (passes at 320×240);
//! - blinding light: a saturated frame still yields `track_found`, so the robot keeps tracking
//!   blind — a vision robustness fault to fix (Otsu on a flat image must not find a track).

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

/// §5.2 shortened to the first three tubes: passed without contact at all three speeds.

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
