//! `agrinav calibrate-lidar FILE`: the LiDAR pose on the robot from calibration targets (Eq. 4).
//!
//! FILE (JSON, or TOML if it ends in `.toml`):
//! ```toml
//! loss = "tukey"                 # or "huber"
//! [robot_pose]                   # robot pose in the world during calibration
//! x_m = 0.0
//! y_m = 0.0
//! yaw_rad = 0.0
//! [[targets]]
//! world = [2.0, 0.5]             # target centre in the world (m)
//! points = [[1.9, 0.4], ...]     # its returns in the LiDAR frame (m), circle-fitted; or
//! # beams = [[range_m, angle_rad], ...]   (converted by Eq. 2); or
//! # center = [x, y]                        (an already-fitted LiDAR-frame centre)
//! ```
//! Prints JSON: the pose, each target's fit, residual and weight, and a `[lidar]` TOML snippet.

use agrinav_controller::lidar::calibration::{RobustLoss, estimate_mount, fit_circle};
use agrinav_controller::lidar::frames::{polar_to_lidar, pose_isometry};
use agrinav_controller::math::Point2;
use anyhow::{Context, Result, bail};
use serde::Deserialize;
use serde_json::json;
use std::path::PathBuf;

/// Arguments of `agrinav calibrate-lidar`.
#[derive(clap::Args)]
pub struct CalibrateArgs {
    /// Targets and observations (JSON or TOML).
    file: PathBuf,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Input {
    #[serde(default)]
    loss: RobustLoss,
    #[serde(default)]
    robot_pose: Pose,
    targets: Vec<Target>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct Pose {
    #[serde(default)]
    x_m: f64,
    #[serde(default)]
    y_m: f64,
    #[serde(default)]
    yaw_rad: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Target {
    world: [f64; 2],
    points: Option<Vec<[f64; 2]>>,
    beams: Option<Vec<[f64; 2]>>,
    center: Option<[f64; 2]>,
}

/// Runs `agrinav calibrate-lidar`.
pub fn run(a: CalibrateArgs) -> Result<std::process::ExitCode> {
    let text = std::fs::read_to_string(&a.file)
        .with_context(|| format!("reading {}", a.file.display()))?;
    let input: Input = if a.file.extension().is_some_and(|e| e == "toml") {
        toml::from_str(&text).with_context(|| format!("in {}", a.file.display()))?
    } else {
        serde_json::from_str(&text).with_context(|| format!("in {}", a.file.display()))?
    };
    let mut lidar = Vec::new();
    let mut world = Vec::new();
    let mut fits = Vec::new();
    for (i, t) in input.targets.iter().enumerate() {
        let pts: Vec<Point2> = match (&t.points, &t.beams, &t.center) {
            (Some(p), None, None) => p.iter().map(|q| Point2::new(q[0], q[1])).collect(),
            (None, Some(b), None) => b.iter().map(|q| polar_to_lidar(q[0], q[1])).collect(),
            (None, None, Some(c)) => vec![Point2::new(c[0], c[1])],
            _ => bail!("`targets[{i}]` needs exactly one of `points`, `beams`, `center`"),
        };
        let (centre, fit) = if t.center.is_some() {
            (pts[0], None)
        } else {
            let f = fit_circle(i, &pts)?;
            (f.center, Some(f))
        };
        lidar.push(centre);
        world.push(Point2::new(t.world[0], t.world[1]));
        fits.push(fit);
    }
    let robot = pose_isometry(
        input.robot_pose.x_m,
        input.robot_pose.y_m,
        input.robot_pose.yaw_rad,
    );
    let est = estimate_mount(&robot, &lidar, &world, input.loss)?;
    let targets: Vec<_> = (0..lidar.len())
        .map(|i| {
            json!({
                "world": [world[i].x, world[i].y],
                "lidar_center": [lidar[i].x, lidar[i].y],
                "radius_m": fits[i].map(|f| f.radius_m),
                "fit_rms_m": fits[i].map(|f| f.rms_m),
                "residual_m": est.residuals_m[i],
                "weight": est.weights[i],
            })
        })
        .collect();
    let doc = json!({
        "pose": {"x_m": est.x_m, "y_m": est.y_m, "yaw_rad": est.yaw_rad},
        "loss": input.loss,
        "iterations": est.iterations,
        "targets": targets,
        "config": format!(
            "[lidar]\npose_x_m = {}\npose_y_m = {}\npose_yaw_rad = {}\n",
            est.x_m, est.y_m, est.yaw_rad
        ),
    });
    println!("{}", serde_json::to_string_pretty(&doc)?);
    Ok(std::process::ExitCode::SUCCESS)
}
