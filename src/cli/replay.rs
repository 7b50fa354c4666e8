//! `agrinav replay FILE`: feeds a recording's inputs through the controller (in order, as fast
//! as possible). An agrinav run recording (MCAP, `--record` of `sim`, `lcm`, `ros`, `rplidar`):
//! every output that differs from the recorded one is reported (exit status 1). A ROS 1 bag or
//! an LCM event log (told apart by their first bytes): one step per scan, compared with the
//! recorded drive commands when there are any.

use super::common::ConfigArgs;
use agrinav_bridge::record::external::{self, BagTopics, ExternalReport, LcmChannels};
use agrinav_bridge::record::run::{self, RunRecorder, SharedRecorder};
use agrinav_bridge::record::{RecorderOptions, bag};
use agrinav_controller::Config;
use agrinav_controller::step::Controller;
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// A run recording at `path` (if any) that starts with the configuration `cfg`.
fn create_recording(path: Option<&Path>, cfg: &Config) -> Result<Option<RunRecorder>> {
    let Some(path) = path else { return Ok(None) };
    let mut r = RunRecorder::create(path, RecorderOptions::default())
        .with_context(|| format!("recording to {}", path.display()))?;
    r.config(cfg)?;
    Ok(Some(r))
}

/// `--record FILE.mcap` of the node subcommands: a shared recorder with the config written.
pub fn start_recording(path: Option<&Path>, cfg: &Config) -> Result<Option<SharedRecorder>> {
    Ok(create_recording(path, cfg)?.map(SharedRecorder::new))
}

/// Closes what [`start_recording`] opened and says how many steps it holds.
pub fn finish_recording(rec: Option<SharedRecorder>, path: Option<&Path>) -> Result<()> {
    if let (Some(r), Some(path)) = (rec, path) {
        let steps = r
            .finish()
            .with_context(|| format!("recording to {}", path.display()))?;
        eprintln!("agrinav: recorded {steps} steps to {}", path.display());
    }
    Ok(())
}

/// Arguments of `agrinav replay`.
#[derive(clap::Args)]
pub struct ReplayArgs {
    /// A run recorded with `--record` (MCAP; topics /agrinav/step and /agrinav/outputs_canonical),
    /// a ROS 1 bag (`#ROSBAG V2.0`) or an LCM event log.
    file: PathBuf,
    #[command(flatten)]
    cfg: ConfigArgs,
    /// Write the replayed run (same inputs, replayed outputs) to this MCAP file.
    #[arg(long)]
    out: Option<PathBuf>,
    /// How many differing steps to print in full.
    #[arg(long, default_value_t = 5)]
    show: usize,
    /// Bag: LaserScan topic.
    #[arg(long, default_value = "/scan")]
    scan_topic: String,
    /// Bag: camera topic, sensor_msgs/Image (or CompressedImage here or on `<topic>/compressed`).
    #[arg(long, default_value = "/camera/image_raw")]
    image_topic: String,
    /// Bag: nav_msgs/Odometry topic (empty: none).
    #[arg(long, default_value = "/odom")]
    odom_topic: String,
    /// Bag: recorded geometry_msgs/Twist commands to compare with (empty: none).
    #[arg(long, default_value = "/cmd_vel")]
    cmd_topic: String,
    /// LCM log: bot_core.planar_lidar_t channel.
    #[arg(long, default_value = "LIDAR")]
    scan_channel: String,
    /// LCM log: bot_core.image_t channel (empty: none).
    #[arg(long, default_value = "CAMERA")]
    camera_channel: String,
    /// LCM log: recorded agrinav.drive_command_t channel to compare with (empty: none).
    #[arg(long, default_value = "AGRINAV_CMD")]
    cmd_channel: String,
    /// LCM log: smallest valid scan range (m).
    #[arg(long, default_value_t = 0.05)]
    range_min_m: f32,
    /// LCM log: largest valid scan range (m).
    #[arg(long, default_value_t = 30.0)]
    range_max_m: f32,
    /// Bag / LCM log: print the report as JSON.
    #[arg(long)]
    json: bool,
}

/// Runs `agrinav replay`. Exit status 0: no difference; 1: outputs differ.
pub fn run(a: ReplayArgs) -> Result<std::process::ExitCode> {
    let bytes = std::fs::read(&a.file).with_context(|| format!("reading {}", a.file.display()))?;
    if bytes.starts_with(bag::MAGIC)
        || bytes.starts_with(&agrinav_bridge::lcm::eventlog::SYNC_WORD.to_be_bytes())
    {
        return run_external(&a, &bytes);
    }
    let t_read = std::time::Instant::now();
    let recorded = run::read_run(&bytes);
    let read_s = t_read.elapsed().as_secs_f64();
    // The recorded configuration unless `--config` names another (`--set` applies to either).
    let cfg = match (&a.cfg.config, &recorded.config_toml) {
        (None, Some(text)) => Config::from_toml_str(text)
            .context("the configuration recorded on /agrinav/config")?
            .with_overrides(&a.cfg.set)?,
        _ => a.cfg.load()?,
    };
    let mut writer = create_recording(a.out.as_deref(), &cfg)?;
    let mut controller = Controller::new(cfg)?;
    let mut write_err = None;
    let t0 = std::time::Instant::now();
    let report = run::replay(&recorded, &mut controller, |s, out| {
        if let Some(w) = writer.as_mut()
            && write_err.is_none()
        {
            let r = s
                .prepared
                .iter()
                .try_for_each(|f| w.prepared_frame(&f.view()))
                .and_then(|()| w.step(&s.step, out));
            if let Err(e) = r {
                write_err = Some(e);
            }
        }
    });
    let wall_s = t0.elapsed().as_secs_f64();
    if let Some(e) = write_err {
        return Err(e).context("writing the replayed run");
    }
    if let Some(w) = writer {
        w.finish().context("finishing the replayed run")?;
    }
    let sim_s = match (recorded.steps.first(), recorded.steps.last()) {
        (Some(f), Some(l)) => (l.step.time_us - f.step.time_us) as f64 / 1e6,
        _ => 0.0,
    };
    println!(
        "replayed {} steps ({:.3} s of recorded time in {:.3} s), compared {}, {} differ",
        report.steps,
        sim_s,
        wall_s,
        report.compared,
        report.differences.len()
    );
    if sim_s > 0.0 && wall_s > 0.0 {
        eprintln!(
            "agrinav: {:.1} simulated s per wall s stepping ({:.1} including the {:.3} s of \
             reading {} bytes)",
            sim_s / wall_s,
            sim_s / (wall_s + read_s),
            read_s,
            bytes.len()
        );
    }
    for d in report.differences.iter().take(a.show) {
        println!(
            "step {} (t = {} us):\n  recorded: {}\n  replayed: {}",
            d.index,
            d.time_us,
            d.recorded.trim_end(),
            d.replayed.trim_end()
        );
    }
    if let Some(damage) = &recorded.damage {
        println!(
            "file damaged: {damage}; the readable prefix ({} steps) was replayed",
            report.steps
        );
    }
    Ok(if report.differences.is_empty() {
        std::process::ExitCode::SUCCESS
    } else {
        std::process::ExitCode::from(1)
    })
}

/// `agrinav replay` of a ROS 1 bag or an LCM event log: one step per scan at its record time.
fn run_external(a: &ReplayArgs, bytes: &[u8]) -> Result<std::process::ExitCode> {
    let cfg = a.cfg.load()?;
    let mut writer = create_recording(a.out.as_deref(), &cfg)?;
    let mut write_err = None;
    let mut each = |inputs: &agrinav_controller::step::Inputs<'_>,
                    out: &agrinav_controller::step::Outputs| {
        if let Some(w) = writer.as_mut()
            && write_err.is_none()
            && let Err(e) = w.observe(inputs, out)
        {
            write_err = Some(e);
        }
    };
    let mut controller = Controller::new(cfg)?;
    let t0 = std::time::Instant::now();
    let (kind, cmd_source, report): (&str, &str, ExternalReport) = if bytes.starts_with(bag::MAGIC)
    {
        let topics = BagTopics {
            scan: a.scan_topic.clone(),
            image: a.image_topic.clone(),
            odom: a.odom_topic.clone(),
            cmd: a.cmd_topic.clone(),
        };
        let r = external::replay_bag(bytes, &topics, &mut controller, &mut each)?;
        ("bag", a.cmd_topic.as_str(), r)
    } else {
        let channels = LcmChannels {
            scan: a.scan_channel.clone(),
            camera: a.camera_channel.clone(),
            cmd: a.cmd_channel.clone(),
            range_min_m: a.range_min_m,
            range_max_m: a.range_max_m,
        };
        let reader = agrinav_bridge::lcm::eventlog::EventLogReader::new(bytes);
        let r = external::replay_lcm_log(reader, &channels, &mut controller, &mut each);
        ("LCM log", a.cmd_channel.as_str(), r)
    };
    let wall_s = t0.elapsed().as_secs_f64();
    if let Some(e) = write_err {
        return Err(e).context("writing the replayed run");
    }
    if let Some(w) = writer {
        w.finish().context("finishing the replayed run")?;
    }
    if a.json {
        println!("{}", serde_json::to_string(&report)?);
        return Ok(std::process::ExitCode::SUCCESS);
    }
    println!(
        "{kind}: replayed {} steps ({:.3} s of recorded time in {:.3} s): {} scans, {} frames, {} odometry",
        report.steps,
        report.span_us as f64 / 1e6,
        wall_s,
        report.scans,
        report.frames,
        report.odometry
    );
    let c = &report.comparison;
    if report.commands > 0 {
        println!(
            "compared {} steps with the {} commands recorded on {cmd_source}: {} differ, \
             max |dv| {:.6} m/s, max |dw| {:.6} rad/s, mean |dv| {:.6} m/s, mean |dw| {:.6} rad/s",
            c.compared,
            report.commands,
            c.differing,
            c.max_abs_dv_mps,
            c.max_abs_domega_radps,
            c.mean_abs_dv_mps,
            c.mean_abs_domega_radps
        );
    } else {
        println!("no commands recorded on {cmd_source} to compare with");
    }
    if report.rejected > 0 {
        println!(
            "{} messages could not be used; the first: {}",
            report.rejected,
            report.first_rejection.as_deref().unwrap_or("")
        );
    }
    if let Some(damage) = &report.damage {
        println!(
            "file damaged: {damage}; the readable prefix ({} steps) was replayed",
            report.steps
        );
    }
    Ok(std::process::ExitCode::SUCCESS)
}
