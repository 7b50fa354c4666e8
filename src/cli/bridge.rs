//! `agrinav bridge`: translate between ROS 1 and LCM both ways (scans, images, drive command).

use agrinav_bridge::ros1::lcm_bridge::{self, BridgeSettings};
use agrinav_bridge::ros1::lcm_map::LcmScanDefaults;
use anyhow::Result;

/// Which way messages cross.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Direction {
    /// ROS -> LCM and LCM -> ROS.
    Both,
    /// Only ROS -> LCM (scans, images).
    RosToLcm,
    /// Only LCM -> ROS (scans, images, drive command).
    LcmToRos,
}

/// Arguments of `agrinav bridge`. An empty topic or channel switches its mappings off.
#[derive(Debug, clap::Args)]
pub struct BridgeArgs {
    /// Master URI; defaults to $ROS_MASTER_URI, then http://localhost:11311.
    #[arg(long)]
    master_uri: Option<String>,
    /// ROS node name.
    #[arg(long, default_value = "agrinav_bridge")]
    name: String,
    /// LCM provider URL; empty means liblcm's default ($LCM_DEFAULT_URL, else udpm).
    #[arg(long, default_value = "")]
    lcm_url: String,
    /// Which way to translate.
    #[arg(long, value_enum, default_value_t = Direction::Both)]
    direction: Direction,
    /// sensor_msgs/LaserScan topic.
    #[arg(long, default_value = "/scan")]
    scan_topic: String,
    /// bot_core.planar_lidar_t channel.
    #[arg(long, default_value = "LIDAR")]
    scan_channel: String,
    /// sensor_msgs/Image topic.
    #[arg(long, default_value = "/image_raw")]
    image_topic: String,
    /// sensor_msgs/CompressedImage topic (JPEG stays MJPEG on LCM, PNG is decoded).
    #[arg(long, default_value = "/image_raw/compressed")]
    compressed_topic: String,
    /// bot_core.image_t channel.
    #[arg(long, default_value = "CAMERA")]
    camera_channel: String,
    /// agrinav.drive_command_t channel (to ROS only).
    #[arg(long, default_value = "AGRINAV_CMD")]
    cmd_channel: String,
    /// geometry_msgs/Twist topic the LCM drive command goes to.
    #[arg(long, default_value = "/cmd_vel")]
    cmd_vel_topic: String,
    /// header.frame_id of scans from LCM.
    #[arg(long, default_value = "laser")]
    laser_frame: String,
    /// range_min (m) of scans from LCM.
    #[arg(long, default_value_t = 0.05)]
    range_min_m: f32,
    /// range_max (m) of scans from LCM.
    #[arg(long, default_value_t = 30.0)]
    range_max_m: f32,
    /// header.frame_id of images from LCM.
    #[arg(long, default_value = "camera")]
    camera_frame: String,
    /// Stop after this many seconds (0: until SIGINT/SIGTERM).
    #[arg(long, default_value_t = 0.0)]
    duration_s: f64,
}

/// Runs the bridge, then prints its counters as JSON on stdout.
pub fn run(a: BridgeArgs) -> Result<std::process::ExitCode> {
    anyhow::ensure!(
        a.range_min_m.is_finite() && a.range_max_m.is_finite() && a.range_min_m < a.range_max_m,
        "--range-min-m must be below --range-max-m (both finite)"
    );
    anyhow::ensure!(
        a.duration_s.is_finite() && a.duration_s >= 0.0,
        "--duration-s must be finite and not negative"
    );
    let s = BridgeSettings {
        master_uri: super::ros::master_uri(a.master_uri),
        node_name: a.name,
        lcm_url: a.lcm_url,
        ros_to_lcm: a.direction != Direction::LcmToRos,
        lcm_to_ros: a.direction != Direction::RosToLcm,
        scan_topic: a.scan_topic,
        scan_channel: a.scan_channel,
        image_topic: a.image_topic,
        compressed_topic: a.compressed_topic,
        camera_channel: a.camera_channel,
        cmd_channel: a.cmd_channel,
        cmd_vel_topic: a.cmd_vel_topic,
        scan_defaults: LcmScanDefaults {
            frame_id: a.laser_frame,
            range_min_m: a.range_min_m,
            range_max_m: a.range_max_m,
        },
        camera_frame: a.camera_frame,
        duration_s: a.duration_s,
    };
    let counters = lcm_bridge::run(s)?;
    println!("{}", serde_json::to_string(&counters)?);
    Ok(std::process::ExitCode::SUCCESS)
}
