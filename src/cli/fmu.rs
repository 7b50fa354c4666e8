//! `agrinav fmu`: package the controller as an FMI 2.0 / 3.0 Co-Simulation FMU (`build`), and
//! run a co-simulation system of FMUs with agrinav's own master (`run`).

use agrinav_cosim::fmu::controller::{Layout, fmu_archive};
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
    /// Package the controller as an FMU (zip with modelDescription.xml and the shared library).
    Build(BuildArgs),
    /// Run a co-simulation system file (TOML) with agrinav's FMI master.
    Run(RunArgs),
}

#[derive(clap::Args)]
struct BuildArgs {
    /// FMI version: 2 (binaries/linux64, scalars) or 3 (binaries/x86_64-linux, arrays + Binary).
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u8).range(2..=3))]
    fmi: u8,
    /// Beams per scan (the number of `scan.range` inputs).
    #[arg(long, default_value_t = 720)]
    beams: usize,
    /// Obstacles reported in the outputs (K).
    #[arg(long, default_value_t = 8)]
    obstacles: usize,
    /// Output file.
    #[arg(long, default_value = "agrinav.fmu")]
    out: PathBuf,
    /// The `libagrinav.so` to package (default: next to this executable, built with
    /// `cargo build -p agrinav-fmu` if it is missing there).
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

/// Finds the FMU library: next to the running executable (`cargo build --workspace` puts
/// `libagrinav.so` beside `agrinav`), else builds it there with cargo from this source tree.
fn locate_library() -> Result<PathBuf> {
    let exe = std::env::current_exe().context("locating the agrinav executable")?;
    let dir = exe.parent().context("executable has no directory")?;
    let lib = dir.join("libagrinav.so");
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
                "agrinav-fmu",
                "--profile",
                profile_arg,
                "--target-dir",
            ])
            .arg(target)
            .current_dir(root)
            .status()
            .context("running cargo to build the FMU library")?;
    if !status.success() || !lib.is_file() {
        bail!(
            "cargo build -p agrinav-fmu did not produce {}",
            lib.display()
        );
    }
    Ok(lib)
}

fn build(b: BuildArgs) -> Result<std::process::ExitCode> {
    let version = if b.fmi == 3 {
        FmiVersion::Fmi3
    } else {
        FmiVersion::Fmi2
    };
    let layout = Layout {
        beams: b.beams,
        obstacles: b.obstacles,
    };
    let lib_path = match b.lib {
        Some(p) => p,
        None => locate_library()?,
    };
    let library =
        std::fs::read(&lib_path).with_context(|| format!("reading {}", lib_path.display()))?;
    let bytes = fmu_archive(version, &layout, &library)?;
    std::fs::write(&b.out, &bytes).with_context(|| format!("writing {}", b.out.display()))?;
    eprintln!(
        "wrote {} (FMI {}, {} beams, {} obstacles, {} bytes, library {})",
        b.out.display(),
        version.as_str(),
        layout.beams,
        layout.obstacles,
        bytes.len(),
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
