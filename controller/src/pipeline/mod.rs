//! The controller's sensor pipelines: each turns one sensor message into the facts the step
//! function decides on.

pub mod lidar;
pub mod vision;
