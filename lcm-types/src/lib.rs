//! agrinav message types.
//!
//! Holds the LCM message definitions (`lcm/*.lcm`: `bot_core.planar_lidar_t`,
//! `bot_core.image_t`, agrinav's own command/status/obstacle types), the Rust codecs generated
//! from them at build time with fingerprints equal to `lcm-gen`'s ([`lcm`], generator in
//! [`codegen`]), and the ROS 1 wire types the bridge uses ([`ros1`]). It is for adapters (`bridge`, `cosim`
//! recording); the controller never depends on it.

// Lets generated code name the runtime by an absolute path from inside and outside this crate.
extern crate self as agrinav_lcm_types;

#[path = "../codegen/mod.rs"]
pub mod codegen;
pub mod lcm;
pub mod ros1;
