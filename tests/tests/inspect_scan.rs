//! `agrinav inspect scan` end to end: a synthetic scan of the paper's six-tube test (§5.2) in, the
//! pipeline's JSON out; and every kind of bad input refused with the field named.

use agrinav_controller::lidar::synthetic::{scan_circles, six_tubes, tree_rows};
use agrinav_controller::math::Point2;
use agrinav_tests::agrinav_bin;
use serde_json::{Value, json};
use std::path::PathBuf;
use std::process::Output;

fn temp_file(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("agrinav-inspect-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn inspect(args: &[&str]) -> Output {
    std::process::Command::new(agrinav_bin())
        .arg("inspect")
        .arg("scan")
        .args(args)
        .output()
        .unwrap()
}

fn tube_scan_json() -> Value {
    let mut world = six_tubes();
    world.extend(tree_rows());
    let s = scan_circles(Point2::origin(), 0.0, &world, 3200, 0.003, 0.002, 21);
    json!({
        "angle_min": s.angle_min_rad,
        "angle_max": s.angle_min_rad + (s.ranges_m.len() - 1) as f64 * s.angle_increment_rad,
        "angle_increment": s.angle_increment_rad,
        "range_min": s.range_min_m,
        "range_max": s.range_max_m,
        // No return as null, as rplidar_ros's +inf would not survive JSON.
        "ranges": s.ranges_m.iter().map(|r| if r.is_finite() { json!(r) } else { Value::Null }).collect::<Vec<_>>(),
        "intensities": vec![47.0; s.ranges_m.len()],
    })
}

fn ok_json(out: Output) -> Value {
    assert!(
        out.status.success(),
        "exit {:?}: {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn six_tubes_yield_six_twenty_centimetre_circles() {
    let scan = tube_scan_json();
    let f = temp_file("tubes.json", &scan.to_string());
    let doc = ok_json(inspect(&[f.to_str().unwrap()]));
    let clusters = doc["clusters"].as_array().unwrap();
    assert_eq!(clusters.len(), 6, "{clusters:#?}");
    for tube in six_tubes() {
        let c = clusters
            .iter()
            .find(|c| {
                let (x, y) = (
                    c["center"][0].as_f64().unwrap(),
                    c["center"][1].as_f64().unwrap(),
                );
                (x - tube.center.x).hypot(y - tube.center.y) < 0.05
            })
            .unwrap_or_else(|| panic!("no cluster at {:?}", tube.center));
        let d = c["diameter_m"].as_f64().unwrap();
        assert!((d - 0.20).abs() < 0.02, "{d}");
        let r = c["danger_radius_m"].as_f64().unwrap();
        assert!((2.0 * r - 0.20).abs() < 0.03, "{r}");
        // Members are scan indices whose filtered ranges put them on this tube's surface.
        for m in c["members"].as_array().unwrap() {
            let i = m.as_u64().unwrap() as usize;
            let range = doc["filtered_ranges"][i].as_f64().unwrap();
            let angle = scan["angle_min"].as_f64().unwrap()
                + i as f64 * scan["angle_increment"].as_f64().unwrap();
            let (x, y) = (range * angle.cos(), range * angle.sin());
            let off = (x - tube.center.x).hypot(y - tube.center.y);
            assert!((off - 0.10).abs() < 0.02, "beam {i} at {off} from the axis");
        }
    }
    // Effective parameters are echoed; the histogram has 72 sectors of 5°.
    assert_eq!(doc["parameters"]["cluster"]["dc_quantile"], json!(0.02));
    assert_eq!(doc["histogram"].as_array().unwrap().len(), 72);
    assert!(doc["direction_rad"].is_number());
    assert!(doc["speed_mps"].is_number());
}

#[test]
fn overrides_change_the_result() {
    let f = temp_file("tubes2.json", &tube_scan_json().to_string());
    let path = f.to_str().unwrap();
    // No cluster can reach 10 000 points: free space, straight at the target at cruise speed.
    let doc = ok_json(inspect(&[
        path,
        "--set",
        "cluster.min_points=10000",
        "--target-rad",
        "0.1",
    ]));
    assert!(doc["clusters"].as_array().unwrap().is_empty());
    assert_eq!(doc["direction_rad"], json!(0.1));
    assert_eq!(doc["speed_mps"], json!(0.21));
    // Filter off: filtered ranges are the raw ones.
    let doc = ok_json(inspect(&[path, "--set", "lidar.median_half_window=0"]));
    let raw = tube_scan_json();
    for (a, b) in doc["filtered_ranges"]
        .as_array()
        .unwrap()
        .iter()
        .zip(raw["ranges"].as_array().unwrap())
    {
        match (a.as_f64(), b.as_f64()) {
            (Some(x), Some(y)) => assert_eq!(x as f32, y as f32),
            (None, None) => {}
            other => panic!("{other:?}"),
        }
    }
    // A config file and a bigger sector.
    let cfg = temp_file("cfg.toml", "[planner]\nsector_deg = 10.0\n");
    let doc = ok_json(inspect(&[path, "--config", cfg.to_str().unwrap()]));
    assert_eq!(doc["histogram"].as_array().unwrap().len(), 36);
    // Every parameter key the issue names is accepted.
    for kv in [
        "lidar.median_half_window=3",
        "cluster.dc_quantile=0.03",
        "cluster.rho_min=1",
        "cluster.delta_min_m=0.4",
        "cluster.min_points=4",
        "cluster.roi_radius_m=2.5",
        "planner.threshold_m=0.25",
        "planner.sector_deg=2",
        "planner.safety_margin_m=0.05",
    ] {
        let doc = ok_json(inspect(&[path, "--set", kv]));
        let (k, v) = kv.split_once('=').unwrap();
        let (sec, key) = k.split_once('.').unwrap();
        assert_eq!(
            doc["parameters"][sec][key].as_f64().unwrap(),
            v.parse::<f64>().unwrap(),
            "{kv}"
        );
    }
}

fn assert_fails_naming(text: &str, extra: &[&str], needle: &str) {
    let f = temp_file("bad.json", text);
    let mut args = vec![f.to_str().unwrap()];
    args.extend_from_slice(extra);
    let out = inspect(&args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "accepted {text}");
    assert!(err.contains(needle), "stderr does not name {needle}: {err}");
}

#[test]
fn bad_input_exits_non_zero_naming_the_field() {
    let base = || {
        json!({"angle_min": -1.0, "angle_increment": 0.01, "range_min": 0.1, "range_max": 10.0,
               "ranges": [1.0, 1.0, 1.0, null, 0.0]})
    };
    assert_fails_naming("{ this is not json", &[], "not JSON");
    assert_fails_naming("[1, 2, 3]", &[], "sensor_msgs/LaserScan");
    let mut v = base();
    v["angle_increment"] = json!(-0.01);
    assert_fails_naming(&v.to_string(), &[], "`angle_increment`");
    let mut v = base();
    v["angle_increment"] = json!(0.0);
    assert_fails_naming(&v.to_string(), &[], "`angle_increment`");
    // NaN as Python's json module writes it.
    let nan = base().to_string().replace("-1.0", "NaN");
    assert_fails_naming(&nan, &[], "`angle_min`");
    let inf = base().to_string().replace("0.01", "Infinity");
    assert_fails_naming(&inf, &[], "`angle_increment`");
    let mut v = base();
    v["intensities"] = json!([1.0, 2.0]);
    assert_fails_naming(&v.to_string(), &[], "`intensities`");
    let mut v = base();
    v["angle_max"] = json!(1.0);
    assert_fails_naming(&v.to_string(), &[], "`ranges`");
    let mut v = base();
    v["ranges"] = json!([1.0, "far", 1.0]);
    assert_fails_naming(&v.to_string(), &[], "`ranges[1]`");
    let mut v = base();
    v.as_object_mut().unwrap().remove("range_max");
    assert_fails_naming(&v.to_string(), &[], "`range_max`");
    let mut v = base();
    v["range_min"] = json!(20.0);
    assert_fails_naming(&v.to_string(), &[], "`range_min`");
    let mut v = base();
    v["ranges"] = json!([]);
    assert_fails_naming(&v.to_string(), &[], "`ranges`");
    // Bad parameters name the key.
    assert_fails_naming(
        &base().to_string(),
        &["--set", "cluster.dc_quantile=1.5"],
        "cluster.dc_quantile",
    );
    assert_fails_naming(
        &base().to_string(),
        &["--set", "planner.sector_deg=7"],
        "planner.sector_deg",
    );
    assert_fails_naming(
        &base().to_string(),
        &["--set", "cluster.no_such_key=1"],
        "cluster.no_such_key",
    );
    // The good base scan itself is accepted (so the failures above are about the one change).
    let f = temp_file("good.json", &base().to_string());
    ok_json(inspect(&[f.to_str().unwrap()]));
}
