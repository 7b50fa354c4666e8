//! `agrinav`: the command-line front of the agrinav controller.
//!
//! Thin by design: it parses arguments, reads and writes files, and calls into
//! `agrinav-controller`, `agrinav-cosim` and `agrinav-bridge`. No algorithm lives here.

use anyhow::Result;
use clap::{Parser, Subcommand};

mod cli;

/// Navigation and obstacle-avoidance controller for agricultural robots (Han et al. 2023).
#[derive(Parser)]
#[command(name = "agrinav", version, about)]
struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print or check the controller configuration.
    Config(cli::config::ConfigArgs),
    /// Package the controller as an FMI 2.0/3.0 FMU, or run FMUs with agrinav's FMI master.
    Fmu(cli::fmu::FmuArgs),
    /// Run one controller stage on a file and print what it computed (JSON).
    Inspect(cli::inspect::InspectArgs),
    /// Estimate the LiDAR pose on the robot from calibration targets (Eq. 4).
    CalibrateLidar(cli::calibrate::CalibrateArgs),
    /// Replay a step recording through the controller and print its outputs.
    Step(cli::step::StepArgs),
    /// Talk to an RPLIDAR S2 on a serial port: device info, scans.
    Rplidar(cli::rplidar::RplidarArgs),
    /// Run the controller as a ROS 1 node (/scan + camera in, /cmd_vel out).
    Ros(Box<cli::ros::RosArgs>),
    /// Replay a recorded run (MCAP) through the controller and report differing outputs.
    Replay(cli::replay::ReplayArgs),
    /// Run scenarios in co-simulation: the paper's experiments by default.
    Sim(cli::sim::SimArgs),
    /// Run the controller as an LCM node (bot_core scans/images in, agrinav command/status out).
    Lcm(cli::lcm::LcmArgs),
    /// Translate between ROS 1 and LCM both ways (scans, images; LCM drive command -> Twist).
    Bridge(Box<cli::bridge::BridgeArgs>),
}

fn main() -> std::process::ExitCode {
    let args = Args::parse();
    match run(args) {
        Ok(code) => code,
        Err(err) => {
            eprintln!("agrinav: error: {err:#}");
            std::process::ExitCode::from(2)
        }
    }
}

fn run(args: Args) -> Result<std::process::ExitCode> {
    match args.command {
        Command::Config(a) => cli::config::run(a),
        Command::Fmu(a) => cli::fmu::run(a),
        Command::Inspect(a) => cli::inspect::run(a),
        Command::CalibrateLidar(a) => cli::calibrate::run(a),
        Command::Step(a) => cli::step::run(a),
        Command::Rplidar(a) => cli::rplidar::run(a),
        Command::Ros(a) => cli::ros::run(*a),
        Command::Replay(a) => cli::replay::run(a),
        Command::Sim(a) => cli::sim::run(a),
        Command::Lcm(a) => cli::lcm::run(a),
        Command::Bridge(a) => cli::bridge::run(*a),
    }
}
