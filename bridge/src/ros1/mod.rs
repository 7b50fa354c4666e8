//! agrinav as a ROS 1 node: drop-in local planner between rplidar_ros / a camera driver and a
//! diff_drive_controller.
//!
//! [`convert`] turns ROS messages ([`agrinav_lcm_types::ros1`]) into controller inputs and
//! outputs back into messages; [`node`] is the transport (roslibrust, native TCPROS), the step
//! per scan, watchdog, reconnects and counters. The message types and their codec live in
//! `agrinav-lcm-types` so that recording (MCAP `ros1` profile) and the LCM bridge share them.

pub mod controller;
pub mod convert;
pub mod lcm_bridge;
pub mod lcm_map;
pub mod node;
pub mod params;

pub use node::{Brain, Counters, MaskView, NodeError, NodeSettings, OdomSample, StepIn, StepOut};
