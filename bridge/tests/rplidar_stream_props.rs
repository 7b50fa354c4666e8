//! Properties of the RPLIDAR stream decoder over arbitrary and damaged byte streams: no panic,
//! bounded memory, every emitted node well formed, and the robust policy recovering a clean
//! stream from insertions of garbage.

use agrinav_bridge::rplidar::capsule::CapsuleKind;
use agrinav_bridge::rplidar::stream::MAX_NODES_PER_ROTATION;
use agrinav_bridge::rplidar::{
    Format, LaserScanBuilder, LaserScanParams, Node, Resync, StreamDecoder, encode,
};
use agrinav_controller::lidar::Scan;
use proptest::prelude::*;

const FORMATS: [Format; 3] = [
    Format::Standard,
    Format::Capsule(CapsuleKind::Dense),
    Format::Capsule(CapsuleKind::UltraDense),
];

/// Feeds `bytes` in chunks of `chunk`, collecting rotations; checks invariants on the way.
fn decode(format: Format, resync: Resync, bytes: &[u8], chunk: usize) -> Vec<Vec<Node>> {
    let mut dec = StreamDecoder::new(format, 31, resync);
    let mut rots = Vec::new();
    for mut part in bytes.chunks(chunk.max(1)) {
        while !part.is_empty() {
            let fed = dec.feed(part);
            assert!(fed.consumed > 0 && fed.consumed <= part.len());
            part = &part[fed.consumed..];
            if fed.rotation_ready {
                let r = dec.take_rotation().expect("ready").to_vec();
                assert!(!r.is_empty() && r.len() <= MAX_NODES_PER_ROTATION);
                assert!(r[0].is_sync());
                rots.push(r);
            }
        }
    }
    assert_eq!(dec.stats().bytes, bytes.len() as u64);
    rots
}

fn clean_dense(turns: usize) -> Vec<u8> {
    let mut out = Vec::new();
    for k in 0..turns * 80 {
        let d: [u16; 40] = std::array::from_fn(|j| 500 + ((k * 40 + j) % 3000) as u16);
        encode::dense_capsule(((k as u32 * 288) % 23040) as u16, k == 0, &d, &mut out);
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..6000), chunk in 1usize..300) {
        let mut builder = LaserScanBuilder::new(LaserScanParams::s2(31.25, 30.0));
        let mut raw = LaserScanBuilder::new(LaserScanParams { angle_compensate: false, ..LaserScanParams::s2(31.25, 30.0) });
        let mut scan = Scan::default();
        for format in FORMATS {
            for resync in [Resync::Sdk, Resync::Robust] {
                for r in decode(format, resync, &bytes, chunk) {
                    builder.build(&r, 0, &mut scan).expect("a non-empty rotation always builds");
                    // rplidar_ros publishes a rotation without one valid node as it is (over
                    // 0..359°); any other fills the 3560 compensated bins.
                    let want = if r.iter().all(|n| n.dist_mm_q2 == 0) { r.len() } else { 3560 };
                    prop_assert_eq!(scan.ranges_m.len(), want);
                    prop_assert!(scan.angle_increment_rad > 0.0);
                    // Without compensation a rotation may be too thin for a span: a typed error.
                    let _ = raw.build(&r, 0, &mut scan);
                }
            }
        }
    }

    #[test]
    fn capsule_like_noise_never_panics(seed in proptest::collection::vec((any::<u8>(), any::<u8>()), 0..3000)) {
        // Bytes biased towards sync nibbles, so framing and checksums are exercised, not only
        // the sync search.
        let bytes: Vec<u8> = seed.iter().map(|&(a, b)| match a % 4 { 0 => 0xA0 | (b & 0xF), 1 => 0x50 | (b & 0xF), _ => b }).collect();
        for format in FORMATS {
            for resync in [Resync::Sdk, Resync::Robust] {
                decode(format, resync, &bytes, 97);
            }
        }
    }

    #[test]
    fn robust_recovers_a_clean_stream_from_inserted_garbage(
        cuts in proptest::collection::vec((2usize..3 * 80, proptest::collection::vec(0u8..0xA0, 1..40)), 0..6),
        chunk in 1usize..500,
    ) {
        // Garbage without a 0xA_ high nibble between capsules never fools the sync search, and
        // once one capsule span is known (from capsule 2 on) the robust decoder keeps the capsule
        // before the garbage: the rotations equal the clean ones. (Before any span is known it
        // cannot tell garbage from a lost capsule and drops the cached one, like the SDK.)
        let clean = clean_dense(3);
        let expected = decode(Format::Capsule(CapsuleKind::Dense), Resync::Robust, &clean, 4096);
        let mut dirty = Vec::new();
        for k in 0..3 * 80 {
            for (at, g) in &cuts {
                if *at == k {
                    dirty.extend_from_slice(g);
                }
            }
            dirty.extend_from_slice(&clean[k * 84..(k + 1) * 84]);
        }
        let got = decode(Format::Capsule(CapsuleKind::Dense), Resync::Robust, &dirty, chunk);
        prop_assert_eq!(got, expected);
    }
}

proptest! {
    // A lost byte run splices two capsules; such a splice passes the 8-bit XOR checksum one time
    // in 256 (the protocol's limit, not the decoder's), and a passing splice that also has a
    // plausible start angle could bend a few nodes. A fixed seed keeps this property a
    // deterministic regression test instead of a 1-in-a-few-runs flake.
    #![proptest_config(ProptestConfig { cases: 64, rng_seed: proptest::test_runner::RngSeed::Fixed(0x5A_A5), ..ProptestConfig::default() })]

    #[test]
    fn damaged_streams_never_stretch_a_capsule(
        flips in proptest::collection::btree_map(0usize..3 * 80, (0usize..84, any::<u8>()), 0..8),
        drops in proptest::collection::vec((0usize..3 * 80 * 84, 1usize..200), 0..3),
    ) {
        // Flipped and lost bytes lose capsules, but the nodes that come out keep their angles:
        // within a rotation, consecutive angles advance by one sample step (0.1125°) or skip
        // whole lost capsules, and never run backwards except across 0°.
        let mut bytes = clean_dense(3);
        // At most one flipped byte per capsule, so the XOR checksum always catches it.
        for (capsule, (offset, x)) in flips {
            bytes[capsule * 84 + offset] ^= x | 1;
        }
        for (at, n) in drops {
            let at = at.min(bytes.len());
            let end = (at + n).min(bytes.len());
            bytes.drain(at..end);
        }
        for r in decode(Format::Capsule(CapsuleKind::Dense), Resync::Robust, &bytes, 333) {
            for w in r.windows(2) {
                let step = w[1].angle_deg() - w[0].angle_deg();
                prop_assert!(!(-300.0..=0.0).contains(&step), "step {step}");
                // The step within a capsule is one sample; between capsules at most a capsule.
                let step = if step < 0.0 { step + 360.0 } else { step };
                prop_assert!((step - 0.1125).abs() < 0.02 || (step > 4.0 && step < 200.0), "step {step}");
            }
        }
    }
}
