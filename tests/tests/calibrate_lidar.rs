//! `agrinav calibrate-lidar` end to end: targets seen by a LiDAR mounted at a known pose, one of
//! them mis-surveyed; the M-estimator must recover the pose and reject that target.

use agrinav_controller::lidar::frames::pose_isometry;
use agrinav_controller::math::Point2;
use agrinav_tests::agrinav_bin;
use serde_json::{Value, json};

#[test]
fn recovers_the_mount_despite_one_bad_target() {
    let mount = pose_isometry(0.12, -0.04, 0.15);
    let robot = pose_isometry(1.0, -0.5, 0.4);
    let world = [(3.0, 0.5), (2.5, 2.0), (0.5, 2.5), (-1.0, 0.0), (1.5, -2.5)];
    let mut targets = Vec::new();
    for (k, &(x, y)) in world.iter().enumerate() {
        // Returns on the near half of a 10 cm-radius post, in the LiDAR frame.
        let c = mount.inverse_transform_point(&robot.inverse_transform_point(&Point2::new(x, y)));
        let facing = (-c.y).atan2(-c.x);
        let beams: Vec<Value> = (0..25)
            .map(|i| {
                let a = facing - 1.2 + 2.4 * i as f64 / 24.0;
                let p = Point2::new(c.x + 0.1 * a.cos(), c.y + 0.1 * a.sin());
                json!([p.coords.norm(), p.y.atan2(p.x)])
            })
            .collect();
        // Target 3 was surveyed 0.4 m off.
        let w = if k == 3 {
            json!([x + 0.4, y])
        } else {
            json!([x, y])
        };
        targets.push(json!({"world": w, "beams": beams}));
    }
    let input =
        json!({"robot_pose": {"x_m": 1.0, "y_m": -0.5, "yaw_rad": 0.4}, "targets": targets});
    let dir = std::env::temp_dir().join(format!("agrinav-calib-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("targets.json");
    std::fs::write(&f, input.to_string()).unwrap();
    let out = std::process::Command::new(agrinav_bin())
        .arg("calibrate-lidar")
        .arg(&f)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc: Value = serde_json::from_slice(&out.stdout).unwrap();
    let pose = &doc["pose"];
    assert!(
        (pose["x_m"].as_f64().unwrap() - 0.12).abs() < 1e-3,
        "{doc:#}"
    );
    assert!((pose["y_m"].as_f64().unwrap() + 0.04).abs() < 1e-3);
    assert!((pose["yaw_rad"].as_f64().unwrap() - 0.15).abs() < 1e-3);
    assert_eq!(doc["targets"][3]["weight"], json!(0.0));
    for t in doc["targets"].as_array().unwrap() {
        assert!((t["radius_m"].as_f64().unwrap() - 0.1).abs() < 1e-6);
    }
    assert!(
        doc["config"]
            .as_str()
            .unwrap()
            .starts_with("[lidar]\npose_x_m = ")
    );

    // Bad input names what is wrong.
    std::fs::write(&f, r#"{"targets": [{"world": [1, 2]}]}"#).unwrap();
    let out = std::process::Command::new(agrinav_bin())
        .arg("calibrate-lidar")
        .arg(&f)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("targets[0]"));
}
