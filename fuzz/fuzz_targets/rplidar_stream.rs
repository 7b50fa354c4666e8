//! Arbitrary bytes into the RPLIDAR stream decoder, in every format and resync policy, fed in
//! chunks whose sizes come from the input; every rotation goes through the rplidar_ros scan
//! builder. Checks: no panic, the decoder consumes every byte, rotations are capped, and the
//! decoder's buffers never grow past their fixed capacity (bounded memory).
#![no_main]

use agrinav_bridge::rplidar::capsule::CapsuleKind;
use agrinav_bridge::rplidar::stream::MAX_NODES_PER_ROTATION;
use agrinav_bridge::rplidar::{Format, LaserScanBuilder, LaserScanParams, Resync, StreamDecoder};
use agrinav_controller::lidar::Scan;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if data.is_empty() {
        return;
    }
    // First byte: format, policy and chunk size.
    let sel = data[0];
    let bytes = &data[1..];
    let format = match sel % 3 {
        0 => Format::Standard,
        1 => Format::Capsule(CapsuleKind::Dense),
        _ => Format::Capsule(CapsuleKind::UltraDense),
    };
    let resync = if sel & 0x4 == 0 { Resync::Robust } else { Resync::Sdk };
    let chunk = 1 + usize::from(sel >> 3) * 7;
    let sample_us = u32::from(sel >> 5) * 20; // 0 (no threshold) .. 140 µs
    let mut dec = StreamDecoder::new(format, sample_us, resync);
    let mut builder = LaserScanBuilder::new(LaserScanParams::s2(31.25, 30.0));
    let mut scan = Scan::default();
    let mut fed_total = 0usize;
    for mut part in bytes.chunks(chunk) {
        while !part.is_empty() {
            let fed = dec.feed(part);
            assert!(fed.consumed >= 1 && fed.consumed <= part.len());
            fed_total += fed.consumed;
            part = &part[fed.consumed..];
            if fed.rotation_ready {
                let rot = dec.take_rotation().expect("rotation ready");
                assert!(!rot.is_empty() && rot.len() <= MAX_NODES_PER_ROTATION);
                builder.build(rot, 0, &mut scan).expect("non-empty rotation");
                assert_eq!(scan.ranges_m.len(), 3560);
            }
        }
    }
    assert_eq!(fed_total, bytes.len());
    assert_eq!(dec.stats().bytes, bytes.len() as u64);
});
