//! `agrinav rplidar`: talk to an RPLIDAR S2 on a serial port (no ROS needed).
//!
//! `info` prints the device, its health and scan modes; `scan` streams scans (rplidar_ros
//! conventions) as text or JSON lines.

use super::common::ConfigArgs;
use agrinav_bridge::record::RecorderOptions;
use agrinav_bridge::record::run::RunRecorder;
use agrinav_bridge::rplidar::publish::ScanPublisher;
use agrinav_bridge::rplidar::{DriverOptions, ModeChoice, Resync, Rplidar, S2_BAUD};
use agrinav_controller::lidar::Scan;
use agrinav_controller::step::recording::RecordedStep;
use agrinav_controller::step::{Controller, Outputs};
use anyhow::{Context, Result};
use std::io::Write;
use std::time::Duration;

/// Arguments of `agrinav rplidar`.
#[derive(clap::Args)]
pub struct RplidarArgs {
    #[command(subcommand)]
    cmd: RplidarCmd,
}

#[derive(clap::Subcommand)]
enum RplidarCmd {
    /// Print device info, health, sample rate and scan modes.
    Info(InfoArgs),
    /// Stream scans (one per rotation).
    Scan(Box<ScanArgs>),
}

#[derive(clap::Args)]
struct PortArgs {
    /// Serial port of the LiDAR, e.g. /dev/ttyUSB0.
    #[arg(long)]
    port: String,
    /// Line rate (the S2 runs at 1 000 000).
    #[arg(long, default_value_t = S2_BAUD)]
    baud: u32,
    /// Longest wait for an answer, ms.
    #[arg(long, default_value_t = 1000)]
    timeout_ms: u64,
}

#[derive(clap::Args)]
struct InfoArgs {
    #[command(flatten)]
    port: PortArgs,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
struct ScanArgs {
    #[command(flatten)]
    port: PortArgs,
    /// Stop after this many scans (default: until the device stops or is unplugged).
    #[arg(long)]
    count: Option<u64>,
    /// Print each scan as one JSON line (ranges in m, null = no return).
    #[arg(long)]
    json: bool,
    /// Print each rotation's raw nodes as one JSON line instead of scans:
    /// `{"nodes": [[angle_z_q14, dist_mm_q2, quality, flag], ...]}` in arrival order.
    #[arg(long, conflicts_with = "json")]
    nodes: bool,
    /// Record every scan as sensor_msgs/LaserScan on /scan into this MCAP file (ros1 profile,
    /// zstd chunks; a crash loses at most the last chunk).
    #[arg(long, value_name = "FILE.mcap")]
    record: Option<std::path::PathBuf>,
    /// Publish every scan: `lcm` (bot_core.planar_lidar_t on --lcm-channel) or `ros`
    /// (sensor_msgs/LaserScan on --ros-topic, registered with the ROS master).
    #[arg(long, value_name = "lcm|ros", value_parser = ["lcm", "ros"])]
    publish: Option<String>,
    /// LCM provider URL for --publish lcm; empty means liblcm's default ($LCM_DEFAULT_URL).
    #[arg(long, default_value = "")]
    lcm_url: String,
    /// LCM channel for --publish lcm.
    #[arg(long, default_value = "LIDAR")]
    lcm_channel: String,
    /// Master URI for --publish ros; defaults to $ROS_MASTER_URI, then http://localhost:11311.
    #[arg(long)]
    master_uri: Option<String>,
    /// Topic for --publish ros.
    #[arg(long, default_value = "/scan")]
    ros_topic: String,
    /// ROS node name for --publish ros.
    #[arg(long, default_value = "rplidar")]
    ros_node_name: String,
    /// --publish ros: after advertising, wait this long (ms) before scanning, so subscribers
    /// that are already registered connect before the first scan.
    #[arg(long, default_value_t = 500)]
    publish_delay_ms: u64,
    /// Close (and flush) a recording chunk after this many KiB of messages (or 1 s).
    #[arg(long, default_value_t = 1024)]
    record_chunk_kib: u64,
    /// Run the controller on every scan (one step per scan) and record its inputs and outputs
    /// too (with --record), for `agrinav replay`.
    #[arg(long)]
    control: bool,
    #[command(flatten)]
    cfg: ConfigArgs,
    /// frame_id of recorded scans (rplidar_s2.launch uses `laser`).
    #[arg(long, default_value = "laser")]
    frame_id: String,
    /// Scan mode by name or id (default: the device's typical mode, DenseBoost on an S2).
    #[arg(long)]
    mode: Option<String>,
    /// Rotation rate, Hz (rplidar_ros `scan_frequency`; sets the motor speed).
    #[arg(long, default_value_t = 10.0)]
    frequency: f32,
    /// Error out after this long without a complete rotation, ms.
    #[arg(long, default_value_t = 2000)]
    silence_ms: u64,
    /// Publish nodes as they come instead of rplidar_ros's angle-compensated bins.
    #[arg(long)]
    no_angle_compensate: bool,
    /// Upside-down mount (rplidar_ros `inverted`).
    #[arg(long)]
    inverted: bool,
    /// Resynchronise exactly as Slamtec's SDK does instead of the more robust default.
    #[arg(long)]
    sdk_resync: bool,
}

/// Runs `agrinav rplidar`.
pub fn run(a: RplidarArgs) -> Result<std::process::ExitCode> {
    match a.cmd {
        RplidarCmd::Info(i) => info(i),
        RplidarCmd::Scan(s) => scan(*s),
    }
}

fn open(p: &PortArgs, opts: DriverOptions) -> Result<Rplidar> {
    let l = Rplidar::open(&p.port, p.baud, opts)?;
    if let Some(note) = &l.baud_note {
        eprintln!("agrinav: note: {note}");
    }
    Ok(l)
}

fn info(a: InfoArgs) -> Result<std::process::ExitCode> {
    let opts = DriverOptions {
        answer_timeout: Duration::from_millis(a.port.timeout_ms),
        ..DriverOptions::default()
    };
    let mut l = open(&a.port, opts)?;
    let r = l
        .report()
        .with_context(|| format!("querying the LiDAR on {}", a.port.port))?;
    let mut out = std::io::stdout().lock();
    if a.json {
        let modes: Vec<serde_json::Value> = r
            .modes
            .iter()
            .map(|m| {
                serde_json::json!({
                    "id": m.id, "name": m.name, "answer_type": m.answer,
                    "us_per_sample": m.us_per_sample(), "max_distance_m": m.max_distance_m(),
                })
            })
            .collect();
        let v = serde_json::json!({
            "model": r.info.model, "model_name": r.info.model_name(),
            "firmware": format!("{}.{:02}", r.info.firmware >> 8, r.info.firmware & 0xFF),
            "hardware": r.info.hardware, "serial": r.info.serial_hex(),
            "health": r.health.status_name(), "health_error_code": r.health.error_code,
            "sample_rate_us": r.sample_rate.map(|s| serde_json::json!({"standard": s.std_us, "express": s.express_us})),
            "typical_mode": r.typical_mode, "modes": modes,
        });
        writeln!(out, "{v}")?;
    } else {
        writeln!(
            out,
            "model: {} (0x{:02X})",
            r.info.model_name(),
            r.info.model
        )?;
        writeln!(
            out,
            "firmware: {}.{:02}",
            r.info.firmware >> 8,
            r.info.firmware & 0xFF
        )?;
        writeln!(out, "hardware: {}", r.info.hardware)?;
        writeln!(out, "serial: {}", r.info.serial_hex())?;
        writeln!(
            out,
            "health: {} (error code 0x{:04X})",
            r.health.status_name(),
            r.health.error_code
        )?;
        if let Some(s) = r.sample_rate {
            writeln!(
                out,
                "sample duration: standard {} us, express {} us",
                s.std_us, s.express_us
            )?;
        }
        for m in &r.modes {
            let typical = if m.id == r.typical_mode {
                " (typical)"
            } else {
                ""
            };
            writeln!(
                out,
                "mode {}: {}{typical}: {:.3} us/sample ({:.1} kHz), max {} m, answer 0x{:02X}",
                m.id,
                m.name,
                m.us_per_sample(),
                1000.0 / m.us_per_sample(),
                m.max_distance_m(),
                m.answer
            )?;
        }
    }
    Ok(std::process::ExitCode::SUCCESS)
}

fn scan(a: ScanArgs) -> Result<std::process::ExitCode> {
    let opts = DriverOptions {
        answer_timeout: Duration::from_millis(a.port.timeout_ms),
        silence_timeout: Duration::from_millis(a.silence_ms),
        scan_frequency_hz: a.frequency,
        resync: if a.sdk_resync {
            Resync::Sdk
        } else {
            Resync::Robust
        },
        angle_compensate: !a.no_angle_compensate,
        inverted: a.inverted,
    };
    let choice = match a.mode.as_deref() {
        None => ModeChoice::Typical,
        Some(s) => s
            .parse::<u16>()
            .map(ModeChoice::Id)
            .unwrap_or_else(|_| ModeChoice::Name(s.to_string())),
    };
    let l = open(&a.port, opts)?;
    // Before the scan starts: a ROS subscriber may take a while to connect, and scans that
    // pile up meanwhile would overflow the publisher's queue.
    let mut publisher = match a.publish.as_deref() {
        Some("lcm") => Some(
            ScanPublisher::lcm(&a.lcm_url, &a.lcm_channel)
                .with_context(|| format!("opening LCM at {:?}", a.lcm_url))?,
        ),
        Some(_) => {
            let master = a
                .master_uri
                .clone()
                .or_else(|| std::env::var("ROS_MASTER_URI").ok())
                .unwrap_or_else(|| "http://localhost:11311".into());
            let p = ScanPublisher::ros(&master, &a.ros_node_name, &a.ros_topic)?;
            p.settle(std::time::Duration::from_millis(a.publish_delay_ms));
            Some(p)
        }
        None => None,
    };
    let mut st = l
        .start_scan(&choice)
        .with_context(|| format!("starting a scan on {}", a.port.port))?;
    let m = st.mode().clone();
    eprintln!(
        "agrinav: scanning in mode {} ({}), {:.3} us/sample, max {} m, {} beams per scan",
        m.id,
        m.name,
        m.us_per_sample(),
        m.max_distance_m(),
        st.params().compensated_count()
    );
    let mut recorder = match &a.record {
        Some(path) => {
            let opts = RecorderOptions {
                chunk_bytes: a.record_chunk_kib.max(1) * 1024,
                ..RecorderOptions::default()
            };
            Some(RunRecorder::create(path, opts)?)
        }
        None => None,
    };
    let mut controller = if a.control {
        let cfg = a.cfg.load()?;
        Some((Controller::new(cfg)?, Outputs::default()))
    } else {
        None
    };
    let mut scan = Scan::default();
    let mut out = std::io::stdout().lock();
    let mut n = 0u64;
    while a.count.is_none_or(|c| n < c) {
        if a.nodes {
            let stats = st.stats();
            let rot = st
                .next_rotation()
                .with_context(|| format!("after {n} rotation(s), {stats:?}"))?;
            n += 1;
            let v: Vec<[u32; 4]> = rot
                .iter()
                .map(|x| {
                    [
                        u32::from(x.angle_z_q14),
                        x.dist_mm_q2,
                        u32::from(x.quality),
                        u32::from(x.flag),
                    ]
                })
                .collect();
            writeln!(out, "{}", serde_json::json!({ "nodes": v }))?;
            out.flush()?;
            continue;
        }
        st.next_scan(&mut scan)
            .with_context(|| format!("after {n} scan(s), {:?}", st.stats()))?;
        n += 1;
        if recorder.is_some() || publisher.is_some() {
            let msg = st.laserscan_msg(&scan, (n - 1) as u32, &a.frame_id);
            if let Some(r) = recorder.as_mut() {
                r.scan(&msg, scan.stamp_us).context("recording")?;
            }
            if let Some(p) = publisher.as_mut() {
                p.publish(&msg).context("publishing")?;
            }
        }
        if let Some((ctl, outputs)) = controller.as_mut() {
            // One step per scan, at the scan's stamp: the LiDAR-only robot of §3.
            let step = RecordedStep {
                time_us: scan.stamp_us,
                scan: Some((scan.clone(), None)),
                frame: None,
                odometry: None,
            };
            ctl.step_into(&step.inputs(), outputs);
            if let Some(r) = recorder.as_mut() {
                r.step(&step, outputs).context("recording")?;
            }
        }
        if a.json {
            let v = serde_json::json!({
                "stamp_us": scan.stamp_us,
                "angle_min_rad": scan.angle_min_rad,
                "angle_increment_rad": scan.angle_increment_rad,
                "range_min_m": scan.range_min_m,
                "range_max_m": scan.range_max_m,
                "ranges_m": scan.ranges_m.iter().map(|r| r.is_finite().then_some(*r)).collect::<Vec<_>>(),
                "intensities": scan.intensities,
            });
            writeln!(out, "{v}")?;
        } else {
            let (nearest_i, nearest) = scan
                .ranges_m
                .iter()
                .enumerate()
                .filter(|(_, r)| r.is_finite())
                .fold(
                    (0, f32::INFINITY),
                    |acc, (i, &r)| if r < acc.1 { (i, r) } else { acc },
                );
            let returns = scan.ranges_m.iter().filter(|r| r.is_finite()).count();
            let at_deg =
                (scan.angle_min_rad + nearest_i as f64 * scan.angle_increment_rad).to_degrees();
            writeln!(
                out,
                "scan {n}: {} beams, {returns} returns, nearest {nearest:.3} m at {at_deg:.1} deg",
                scan.ranges_m.len()
            )?;
        }
        out.flush()?;
    }
    let stats = st.stats();
    st.stop()?;
    if let Some(p) = publisher {
        p.close();
    }
    if let Some(r) = recorder {
        let steps = r.steps();
        r.finish().context("finishing the recording")?;
        eprintln!("agrinav: recorded {n} scans and {steps} controller steps");
    }
    eprintln!(
        "agrinav: {n} scans; {} bytes, {} checksum errors, {} bytes skipped, {} restarts",
        stats.bytes, stats.checksum_errors, stats.bytes_skipped, stats.restarts
    );
    Ok(std::process::ExitCode::SUCCESS)
}
