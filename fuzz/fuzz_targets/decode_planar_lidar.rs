//! Fuzzes the bot_core.planar_lidar_t decoder (see `check.rs` for the property).
#![no_main]

#[path = "check.rs"]
mod check;

use agrinav_lcm_types::lcm::bot_core::planar_lidar_t;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| check::decode_roundtrip::<planar_lidar_t>(data));
