//! agrinav's controller: the algorithms of Han et al., *Visual Navigation and Obstacle Avoidance
//! Control for Agricultural Robots via LiDAR and Camera* (Remote Sens. 2023, 15, 5402), and the one
//! deterministic step function that runs them.
//!
//! What it is for: turning a LiDAR scan, a camera frame and odometry into a drive command, the
//! same way on the robot, in co-simulation and in replay. What it is not for: I/O of any kind. It
//! reads no clock, opens no file or socket, starts no thread; time arrives in its inputs.
//! Adapters (`agrinav-bridge`, `agrinav-cosim`) convert messages into its input types.
//!
//! Layout follows the paper: [`lidar`] (§2.1), [`vision`] (§2.2, §4), [`cluster`] (§3.1),
//! [`geometry`] (§3.2), [`planner`] (§3.3.1), [`control`] (§3.3.2). All arithmetic uses
//! [`math::Real`] (`f64`).

pub mod cluster;
pub mod config;
pub mod control;
pub mod ffi;
pub mod geometry;
pub mod lidar;
pub mod math;
pub mod pipeline;
pub mod planner;
pub mod step;
pub mod vision;

pub use config::{Config, ConfigError};
