//! `agrinav lcm`: the controller as an LCM node (Debian liblcm 1.3.1).

use crate::cli::common::load_config;
use agrinav_bridge::lcm::Lcm;
use agrinav_bridge::lcm::node::{Channels, Node, NodeOptions, shutdown_on_signals};
use anyhow::{Context, Result};
use std::path::PathBuf;

/// Run the controller on LCM: bot_core scans and images in, agrinav command/status/obstacles out.
#[derive(Debug, clap::Args)]
pub struct LcmArgs {
    /// LCM provider URL; empty means liblcm's default ($LCM_DEFAULT_URL, else udpm).
    #[arg(long, default_value = "")]
    pub url: String,
    /// Controller configuration (TOML); defaults when omitted.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override one config value, `key=value` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Channel of bot_core.planar_lidar_t scans.
    #[arg(long, default_value = "LIDAR")]
    pub scan_channel: String,
    /// Channel of bot_core.image_t frames (RGB, BGR, GRAY or MJPEG).
    #[arg(long, default_value = "CAMERA")]
    pub camera_channel: String,
    /// Channel for agrinav.drive_command_t.
    #[arg(long, default_value = "AGRINAV_CMD")]
    pub cmd_channel: String,
    /// Channel for agrinav.status_t.
    #[arg(long, default_value = "AGRINAV_STATUS")]
    pub status_channel: String,
    /// Channel for agrinav.obstacle_list_t.
    #[arg(long, default_value = "AGRINAV_OBSTACLES")]
    pub obstacles_channel: String,
    /// A scan older than this many seconds stops the robot (zero command).
    #[arg(long, default_value_t = 0.5)]
    pub stale_after_s: f64,
    /// Smallest valid range (m) of the scans.
    #[arg(long, default_value_t = 0.05)]
    pub range_min_m: f32,
    /// Largest valid range (m) of the scans.
    #[arg(long, default_value_t = 30.0)]
    pub range_max_m: f32,
    /// Stop after this many steps (0: until SIGINT/SIGTERM).
    #[arg(long, default_value_t = 0)]
    pub max_steps: u64,
    /// Record every step's inputs and outputs to this MCAP file, for `agrinav replay`.
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
}

/// Runs the node until a signal (or `--max-steps`), then prints its counters as JSON.
pub fn run(a: LcmArgs) -> Result<std::process::ExitCode> {
    let cfg = load_config(a.config.as_deref(), &a.set)?;
    let opts = NodeOptions {
        channels: Channels {
            scan: a.scan_channel,
            camera: a.camera_channel,
            command: a.cmd_channel,
            status: a.status_channel,
            obstacles: a.obstacles_channel,
        },
        stale_after_s: a.stale_after_s,
        range_min_m: a.range_min_m,
        range_max_m: a.range_max_m,
        lidar_pose: None,
        max_steps: a.max_steps,
    };
    let shutdown = shutdown_on_signals().context("installing SIGINT/SIGTERM handlers")?;
    let lcm = Lcm::new(&a.url).with_context(|| format!("opening LCM at {:?}", a.url))?;
    let recorder = super::replay::start_recording(a.record.as_deref(), &cfg)?;
    let mut node = Node::new(lcm, cfg, opts)?;
    if let Some(r) = &recorder {
        node.set_observer(r.observer());
    }
    let stats = node.run(&shutdown)?;
    super::replay::finish_recording(recorder, a.record.as_deref())?;
    println!("{}", serde_json::to_string(&stats)?);
    Ok(std::process::ExitCode::SUCCESS)
}
