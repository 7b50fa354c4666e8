//! `agrinav ros`: the controller as a ROS 1 node (subscribes /scan and the camera, publishes
//! /cmd_vel, obstacle markers, status and the track mask).

use super::common::load_config;
use agrinav_bridge::ros1::NodeSettings;
use agrinav_bridge::ros1::controller::ControllerBrain;
use agrinav_bridge::ros1::params::private_params;
use agrinav_controller::step::SensorPose;
use anyhow::{Context, Result};
use std::path::PathBuf;
use std::time::Duration;

/// Arguments of `agrinav ros`.
#[derive(clap::Args)]
pub struct RosArgs {
    /// Controller configuration (TOML); the paper's defaults when absent or empty.
    #[arg(long)]
    config: Option<String>,
    /// Override a controller key, e.g. `--set safety.max_speed_mps=0.3` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Master URI; defaults to $ROS_MASTER_URI, then http://localhost:11311.
    #[arg(long)]
    master_uri: Option<String>,
    /// Node name.
    #[arg(long, default_value = "agrinav")]
    name: String,
    /// LaserScan topic (rplidar_ros: CCW, -pi..pi, +inf for no return).
    #[arg(long, default_value = "/scan")]
    scan_topic: String,
    /// Camera topic; with --compressed a sensor_msgs/CompressedImage topic
    /// (e.g. /image_raw/compressed). Empty: no camera.
    #[arg(long, default_value = "/image_raw")]
    image_topic: String,
    /// Subscribe the camera as CompressedImage (JPEG/PNG): `--compressed` or `--compressed true`.
    #[arg(long, num_args = 0..=1, default_missing_value = "true", default_value_t = false,
          action = clap::ArgAction::Set)]
    compressed: bool,
    /// Odometry topic (nav_msgs/Odometry); empty: none.
    #[arg(long, default_value = "/odom")]
    odom_topic: String,
    /// CameraInfo topic; empty: none.
    #[arg(long, default_value = "/camera_info")]
    camera_info_topic: String,
    /// Twist output topic.
    #[arg(long, default_value = "/cmd_vel")]
    cmd_vel_topic: String,
    /// Robot frame of the obstacle markers.
    #[arg(long, default_value = "base_link")]
    base_frame: String,
    /// LiDAR pose on the robot as `x_m,y_m,yaw_rad` (robot frame: x forward, y left, yaw CCW).
    /// Absent or empty: the calibrated pose of the config's `[lidar]` section.
    #[arg(long, value_name = "X,Y,YAW", allow_hyphen_values = true)]
    lidar_pose: Option<String>,
    /// Zero /cmd_vel when no scan arrived for this long (ms).
    #[arg(long, default_value_t = 500)]
    scan_stale_ms: u64,
    /// Stop after this many seconds (0: until SIGINT/SIGTERM).
    #[arg(long, default_value_t = 0.0)]
    duration_s: f64,
    /// Print the final counters as JSON on stdout when the node stops.
    #[arg(long)]
    print_counters: bool,
    /// Do not connect: step the controller over this step recording (the format of
    /// `agrinav_controller::step::recording`) the way the node does and print one JSON line per
    /// step: the /cmd_vel the node would publish and the controller outputs it reports in
    /// /agrinav/status.
    #[arg(long, value_name = "FILE")]
    replay_recording: Option<PathBuf>,
    /// ROS remapping arguments as roslaunch passes them (`__name:=agrinav`, `scan:=/front/scan`).
    #[arg(value_name = "NAME:=VALUE")]
    remaps: Vec<String>,
}

/// Runs `agrinav ros`.
pub fn run(a: RosArgs) -> Result<std::process::ExitCode> {
    let mut s = NodeSettings {
        master_uri: master_uri(a.master_uri),
        node_name: a.name,
        scan_topic: a.scan_topic,
        image_topic: a.image_topic,
        compressed: a.compressed,
        odom_topic: a.odom_topic,
        camera_info_topic: a.camera_info_topic,
        cmd_vel_topic: a.cmd_vel_topic,
        base_frame: a.base_frame,
        scan_stale_ms: a.scan_stale_ms,
        duration_s: a.duration_s,
        ..NodeSettings::default()
    };
    s.apply_ros_args(&a.remaps)?;
    let mut config = a.config;
    let mut lidar_pose = a.lidar_pose;
    let mut sets = a.set;
    if a.replay_recording.is_none() {
        // `~` parameters win over the command line and the config file.
        match private_params(&s.master_uri, &s.node_name, Duration::from_secs(2)) {
            Ok(p) => {
                let extra = s
                    .apply_params(&p)
                    .context("in the node's private parameters")?;
                config = extra.config.or(config);
                lidar_pose = extra.lidar_pose.or(lidar_pose);
                sets.extend(extra.controller_sets);
            }
            Err(e) => eprintln!("agrinav ros: private parameters not read ({e})"),
        }
    }
    let config = config.filter(|p| !p.is_empty()).map(PathBuf::from);
    let cfg = load_config(config.as_deref(), &sets)?;
    let pose = match lidar_pose.as_deref().map(str::trim) {
        None | Some("") => None,
        Some(text) => Some(parse_pose(text)?),
    };
    let mut brain = ControllerBrain::new(cfg, pose).context("building the controller")?;
    if let Some(path) = a.replay_recording {
        return replay(&mut brain, &path);
    }
    let counters = agrinav_bridge::ros1::node::run(s, brain)?;
    if a.print_counters {
        println!("{}", serde_json::to_string(&counters)?);
    }
    Ok(std::process::ExitCode::SUCCESS)
}

/// `--replay-recording`: the node's step path without the transport.
fn replay(brain: &mut ControllerBrain, path: &std::path::Path) -> Result<std::process::ExitCode> {
    use std::io::Write;
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let steps = agrinav_controller::step::recording::decode(&bytes)
        .with_context(|| format!("in {}", path.display()))?;
    let mut stdout = std::io::stdout().lock();
    for step in &steps {
        let out = brain.step_inputs(&step.inputs());
        let line = serde_json::json!({
            "time_us": step.time_us,
            "linear_mps": out.linear_mps,
            "angular_radps": out.angular_radps,
            "outputs": out.status,
        });
        writeln!(stdout, "{line}")?;
    }
    Ok(std::process::ExitCode::SUCCESS)
}

/// `--master-uri`, else $ROS_MASTER_URI, else `http://localhost:11311`.
pub fn master_uri(flag: Option<String>) -> String {
    flag.or_else(|| std::env::var("ROS_MASTER_URI").ok())
        .unwrap_or_else(|| "http://localhost:11311".into())
}

/// `x_m,y_m,yaw_rad`.
fn parse_pose(text: &str) -> Result<SensorPose> {
    let v: Vec<f64> = text
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("--lidar-pose {text:?}: expected x_m,y_m,yaw_rad"))?;
    let [x_m, y_m, yaw_rad] = v[..] else {
        anyhow::bail!("--lidar-pose {text:?}: expected three numbers x_m,y_m,yaw_rad");
    };
    anyhow::ensure!(
        v.iter().all(|x| x.is_finite()),
        "--lidar-pose {text:?}: numbers must be finite"
    );
    Ok(SensorPose { x_m, y_m, yaw_rad })
}
