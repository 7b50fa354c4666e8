//! `agrinav fmu`: package the controller (or, with `--plant`, the co-simulation plant) as an FMI
//! 2.0 / 3.0 Co-Simulation FMU (`build`), and run a co-simulation system of FMUs with agrinav's
//! own master (`run`).

use agrinav_cosim::fmu::controller::{Layout, fmu_archive};
use agrinav_cosim::fmu::plant;
use agrinav_cosim::fmu::ports::FmiVersion;
use agrinav_cosim::master::System;
use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};

/// Arguments of `agrinav fmu`.
#[derive(clap::Args)]
pub struct FmuArgs {
    #[command(subcommand)]
    command: FmuCommand,
}

#[derive(clap::Subcommand)]
enum FmuCommand {
    /// Package the controller (or `--plant`: the plant) as an FMU (zip with
    /// modelDescription.xml and the shared library).
    Build(BuildArgs),
    /// Run a co-simulation system file (TOML) with agrinav's FMI master.
    Run(RunArgs),
}

#[derive(clap::Args)]
struct BuildArgs {
    /// FMI version: 2 (binaries/linux64, scalars) or 3 (binaries/x86_64-linux, arrays + Binary).
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u8).range(2..=3))]
    fmi: u8,
    /// Package the co-simulation plant (robot, world, LiDAR and camera; scenario chosen by the
    /// `scenario` parameter) instead of the controller: `agrinav_plant.fmu`.
    #[arg(long)]
    plant: bool,
    /// Beams per scan (the number of `scan.range` ports; default 720 for the controller, 3200
    /// for the plant, the RPLIDAR S2 scenarios' `lidar.beams_per_turn`).
    #[arg(long)]
    beams: Option<usize>,
    /// Obstacles reported in the outputs (K).
    #[arg(long, default_value_t = 8)]
    obstacles: usize,
    /// Output file (default `agrinav.fmu`, with `--plant` `agrinav_plant.fmu`).
    #[arg(long)]
    out: Option<PathBuf>,
    /// The `libagrinav.so` (`libagrinav_plant.so`) to package (default: next to this
    /// executable, built with `cargo build -p agrinav-fmu` (`-p agrinav-fmu-plant`) if it is
    /// missing there).
    #[arg(long)]
    lib: Option<PathBuf>,
}

#[derive(clap::Args)]
struct RunArgs {
    /// The system file.
    system: PathBuf,
    /// Write the recorded outputs as CSV here (default: stdout).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Runs `agrinav fmu`.
pub fn run(a: FmuArgs) -> Result<std::process::ExitCode> {
    match a.command {
        FmuCommand::Build(b) => build(b),
        FmuCommand::Run(r) => run_system(r),
    }
}

/// Finds an FMU library (`file`, from cargo package `package`): next to the running executable
/// (`cargo build --workspace` puts it beside `agrinav`), else builds it there with cargo from
/// this source tree.
fn locate_library(file: &str, package: &str) -> Result<PathBuf> {
    let exe = std::env::current_exe().context("locating the agrinav executable")?;
    let dir = exe.parent().context("executable has no directory")?;
    let lib = dir.join(file);
    if lib.is_file() {
        return Ok(lib);
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let profile = dir.file_name().and_then(|n| n.to_str()).unwrap_or("debug");
    let target = dir
        .parent()
        .context("executable is not in a cargo target directory")?;
    if !root.join("Cargo.toml").is_file() {
        bail!(
            "{} is missing and no source tree to build it from; pass --lib",
            lib.display()
        );
    }
    let profile_arg = if profile == "debug" { "dev" } else { profile };
    let status =
        std::process::Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
            .args([
                "build",
                "--quiet",
                "-p",
                package,
                "--profile",
                profile_arg,
                "--target-dir",
            ])
            .arg(target)
            .current_dir(root)
            .status()
            .context("running cargo to build the FMU library")?;
    if !status.success() || !lib.is_file() {
        bail!("cargo build -p {package} did not produce {}", lib.display());
    }
    Ok(lib)
}

/// Which model an FMU holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum FmuKind {
    /// The controller (`agrinav.fmu`).
    Controller,
    /// The co-simulation plant (`agrinav_plant.fmu`).
    Plant,
}

/// Packages one FMU to `out` (library located as [`locate_library`] does unless `lib` is
/// given); returns the archive size and the library used.
pub(crate) fn write_fmu(
    kind: FmuKind,
    version: FmiVersion,
    beams: usize,
    obstacles: usize,
    out: &Path,
    lib: Option<PathBuf>,
) -> Result<(usize, PathBuf)> {
    let lib_path = match (lib, kind) {
        (Some(p), _) => p,
        (None, FmuKind::Controller) => locate_library("libagrinav.so", "agrinav-fmu")?,
        (None, FmuKind::Plant) => locate_library("libagrinav_plant.so", "agrinav-fmu-plant")?,
    };
    let library =
        std::fs::read(&lib_path).with_context(|| format!("reading {}", lib_path.display()))?;
    let bytes = match kind {
        FmuKind::Controller => fmu_archive(version, &Layout { beams, obstacles }, &library)?,
        FmuKind::Plant => plant::fmu_archive(version, &plant::Layout { beams }, &library)?,
    };
    std::fs::write(out, &bytes).with_context(|| format!("writing {}", out.display()))?;
    Ok((bytes.len(), lib_path))
}

fn build(b: BuildArgs) -> Result<std::process::ExitCode> {
    let version = if b.fmi == 3 {
        FmiVersion::Fmi3
    } else {
        FmiVersion::Fmi2
    };
    let (kind, default_beams, default_out) = if b.plant {
        (
            FmuKind::Plant,
            plant::Layout::default().beams,
            "agrinav_plant.fmu",
        )
    } else {
        (FmuKind::Controller, Layout::default().beams, "agrinav.fmu")
    };
    let beams = b.beams.unwrap_or(default_beams);
    let out = b.out.unwrap_or_else(|| PathBuf::from(default_out));
    let (size, lib_path) = write_fmu(kind, version, beams, b.obstacles, &out, b.lib)?;
    let what = if b.plant {
        format!("plant, {beams} beams")
    } else {
        format!("{beams} beams, {} obstacles", b.obstacles)
    };
    eprintln!(
        "wrote {} (FMI {}, {what}, {size} bytes, library {})",
        out.display(),
        version.as_str(),
        lib_path.display()
    );
    Ok(std::process::ExitCode::SUCCESS)
}

fn run_system(r: RunArgs) -> Result<std::process::ExitCode> {
    let mut system = System::from_file(&r.system)?;
    let wall = std::time::Instant::now();
    let result = system.run();
    let wall_s = wall.elapsed().as_secs_f64();
    for s in system.slaves() {
        if let Ok(log) = s.log.lock() {
            for line in log.iter() {
                eprintln!("{line}");
            }
        }
    }
    let rec = result?;
    let simulated_s =
        rec.time_s.last().copied().unwrap_or(0.0) - rec.time_s.first().copied().unwrap_or(0.0);
    eprintln!(
        "simulated {simulated_s:.3} s in {wall_s:.3} s wall ({} steps, real-time factor {:.1})",
        rec.time_s.len().saturating_sub(1),
        simulated_s / wall_s.max(1e-9)
    );
    let csv = rec.to_csv();
    match r.out {
        Some(p) => std::fs::write(&p, csv).with_context(|| format!("writing {}", p.display()))?,
        None => print!("{csv}"),
    }
    Ok(std::process::ExitCode::SUCCESS)
}
