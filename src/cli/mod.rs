//! One module per subcommand; each parses its own arguments and calls the libraries.

pub mod bridge;
pub mod calibrate;
pub mod common;
pub mod config;
pub mod fmu;
pub mod inspect;
pub mod inspect_image;
pub mod lcm;
pub mod replay;
pub mod ros;
pub mod rplidar;
pub mod sim;
pub mod step;
