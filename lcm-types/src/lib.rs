//! agrinav message types.
//!
//! This crate will hold the LCM message definitions (`lcm/*.lcm`: `bot_core.planar_lidar_t`,
//! `bot_core.image_t`, agrinav's own command/status/obstacle types), the Rust codecs generated from
//! them at build time with fingerprints equal to `lcm-gen`'s, and the ROS 1 wire types the bridge
//! uses. It is for adapters (`bridge`, `cosim` recording); the controller never depends on it.
//!
//! Nothing is generated yet: the LCM issue fills this crate.
pub mod ros1;
