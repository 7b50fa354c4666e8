//! Fuzzes the decoders of agrinav's own types: command, status, obstacles (see `check.rs`).
#![no_main]

#[path = "check.rs"]
mod check;

use agrinav_lcm_types::lcm::agrinav;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    check::decode_roundtrip::<agrinav::drive_command_t>(data);
    check::decode_roundtrip::<agrinav::status_t>(data);
    check::decode_roundtrip::<agrinav::obstacle_list_t>(data);
});
