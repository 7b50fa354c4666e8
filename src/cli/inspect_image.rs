//! `agrinav inspect image FILE`: the vision pipeline on one PNG/JPEG, with optional stage dumps.

use super::common::load_config;
use agrinav_controller::pipeline::vision::VisionPipeline;
use agrinav_controller::vision::{FrameView, PixelFormat};
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// Arguments of `agrinav inspect image`.
#[derive(clap::Args)]
pub struct ImageArgs {
    /// PNG or JPEG image (colour images are read as RGB, gray ones as gray).
    file: PathBuf,
    /// Configuration file (TOML); defaults otherwise.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Override a key, e.g. `--set vision.diamond_radius_px=25` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Write each stage as an 8-bit PNG here: hue.png (round(255·H)), mean.png, binary.png and
    /// eroded.png (masks as 0/255).
    #[arg(long)]
    dump_dir: Option<PathBuf>,
}

fn save_gray(dir: &Path, name: &str, w: u32, h: u32, data: Vec<u8>) -> Result<()> {
    let img = image::GrayImage::from_raw(w, h, data).context("stage buffer size")?;
    let path = dir.join(name);
    img.save_with_format(&path, image::ImageFormat::Png)
        .with_context(|| format!("writing {}", path.display()))
}

/// Runs `agrinav inspect image`.
pub fn run(a: ImageArgs) -> Result<std::process::ExitCode> {
    let cfg = load_config(a.config.as_deref(), &a.set)?;
    let img = image::ImageReader::open(&a.file)
        .with_context(|| format!("opening {}", a.file.display()))?
        .with_guessed_format()
        .with_context(|| format!("reading {}", a.file.display()))?
        .decode()
        .with_context(|| format!("decoding {}", a.file.display()))?;
    let (w, h) = (img.width(), img.height());
    let (format, data) = if img.color().has_color() {
        (PixelFormat::Rgb8, img.to_rgb8().into_raw())
    } else {
        (PixelFormat::Gray8, img.to_luma8().into_raw())
    };
    let frame = FrameView {
        stamp_us: 0,
        width: w,
        height: h,
        stride_bytes: w as usize * format.bytes_per_pixel(),
        format,
        data: &data,
    };
    let mut pipeline = VisionPipeline::new(&cfg);
    let outcome = pipeline.process(&frame)?.clone();
    let vc = pipeline.config();
    let doc = serde_json::json!({
        "file": a.file.display().to_string(),
        "width": w,
        "height": h,
        "pixel_format": format,
        "parameters": {
            "mean_window_px": outcome.mean_window_px,
            "diamond_radius_px": outcome.diamond_radius_px,
            "track_polarity": vc.track_polarity,
            "otsu_tie": vc.otsu_tie,
            "scan_lines": vc.scan_lines,
            "rule_table": vc.rule_table,
            "speed_gain_mps": vc.speed_gain_mps,
            "undistort_frame": vc.undistort_frame,
            "pc_left_breakpoints": outcome.pc_left_breakpoints,
            "pc_right_breakpoints": outcome.pc_right_breakpoints,
            "camera": pipeline.camera(),
        },
        "hue_threshold": outcome.hue_threshold,
        "track_found": outcome.track_found,
        "status": outcome.status,
        "track_above": outcome.track_above,
        "track_pixels": outcome.track_pixels,
        "pc_left": outcome.pc_left,
        "pc_right": outcome.pc_right,
        "v_vis": outcome.v_vis,
        "theta_vis_deg": outcome.theta_vis_deg,
        "lateral_offset_m": outcome.lateral_offset_m,
        "track_angle_rad": outcome.track_angle_rad,
        "geometry_valid": outcome.geometry_valid,
        "outcome": outcome,
    });
    if let Some(dir) = &a.dump_dir {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let mask = |m: &[u8]| m.iter().map(|&v| if v != 0 { 255 } else { 0 }).collect();
        save_gray(dir, "hue.png", w, h, pipeline.hue_plane().to_vec())?;
        save_gray(dir, "mean.png", w, h, pipeline.mean_plane().to_vec())?;
        save_gray(dir, "binary.png", w, h, mask(pipeline.binary_mask()))?;
        save_gray(dir, "eroded.png", w, h, mask(pipeline.eroded_mask()))?;
    }
    println!("{}", serde_json::to_string_pretty(&doc)?);
    Ok(std::process::ExitCode::SUCCESS)
}
