//! Decoding untrusted bytes: every malformed input is a typed `DecodeError`, never a panic, and
//! no array is reserved beyond what the remaining bytes can hold.

mod common;

use agrinav_lcm_types::lcm::codec::MAX_DEPTH;
use agrinav_lcm_types::lcm::{DecodeError, EncodeError, LcmType, bot_core};
use common::lcmtest;
use proptest::prelude::*;

#[test]
fn wrong_fingerprint() {
    let mut b = common::planar_lidar().encode().unwrap();
    b[7] ^= 1;
    let e = bot_core::planar_lidar_t::decode(&b).unwrap_err();
    assert!(
        matches!(
            e,
            DecodeError::Fingerprint {
                expected: 0xe3d17423180b5e8d,
                ..
            }
        ),
        "{e}"
    );
    // An image is not a scan.
    let e = bot_core::planar_lidar_t::decode(&common::image().encode().unwrap()).unwrap_err();
    assert!(
        matches!(
            e,
            DecodeError::Fingerprint {
                found: 0x14739ffe13d5f5f0,
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn every_truncation_is_a_typed_error() {
    for (name, bytes, redo) in common::samples() {
        for cut in 0..bytes.len() {
            let e = redo(&bytes[..cut]).expect_err(name);
            assert!(!e.is_empty());
        }
    }
    let b = common::image().encode().unwrap();
    let e = bot_core::image_t::decode(&b[..30]).unwrap_err();
    assert!(
        matches!(
            e,
            DecodeError::Truncated { .. } | DecodeError::LengthTooLarge { .. }
        ),
        "{e}"
    );
}

#[test]
fn trailing_bytes() {
    let mut b = common::drive_command().encode().unwrap();
    b.extend_from_slice(&[0, 0, 0]);
    let e = agrinav_lcm_types::lcm::agrinav::drive_command_t::decode(&b).unwrap_err();
    assert!(
        matches!(e, DecodeError::TrailingBytes { count: 3, .. }),
        "{e}"
    );
}

fn planar_with_nranges(n: i32) -> Vec<u8> {
    let mut b = common::planar_lidar().encode().unwrap();
    b[16..20].copy_from_slice(&n.to_be_bytes());
    b
}

#[test]
fn negative_and_huge_lengths() {
    let e = bot_core::planar_lidar_t::decode(&planar_with_nranges(-1)).unwrap_err();
    assert!(
        matches!(e, DecodeError::NegativeLength { len: -1, .. }),
        "{e}"
    );
    // 2^31-1 floats would be 8 GiB: refused before any allocation.
    let e = bot_core::planar_lidar_t::decode(&planar_with_nranges(i32::MAX)).unwrap_err();
    match e {
        DecodeError::LengthTooLarge {
            field,
            needed,
            remaining,
            ..
        } => {
            assert_eq!(field, "bot_core.planar_lidar_t.ranges");
            assert_eq!(needed, 4 * i32::MAX as u128);
            assert!(remaining < 100);
        }
        other => panic!("{other}"),
    }
    // A huge metadata count: each entry needs at least 9 bytes.
    let mut img = common::image();
    img.nmetadata = 0;
    img.metadata.clear();
    let mut b = img.encode().unwrap();
    let at = b.len() - 4;
    b[at..].copy_from_slice(&i32::MAX.to_be_bytes());
    let e = bot_core::image_t::decode(&b).unwrap_err();
    assert!(
        matches!(e, DecodeError::LengthTooLarge { needed, .. } if needed == 9 * i32::MAX as u128),
        "{e}"
    );
}

#[test]
fn strings_without_nul_or_with_bad_lengths() {
    let m = bot_core::image_metadata_t {
        key: "ab".into(),
        n: 0,
        value: vec![],
    };
    let good = m.encode().unwrap();
    assert_eq!(&good[8..15], &[0, 0, 0, 3, b'a', b'b', 0]);
    let mut b = good.clone();
    b[14] = b'c';
    let e = bot_core::image_metadata_t::decode(&b).unwrap_err();
    assert!(
        matches!(
            e,
            DecodeError::StringNul {
                field: "bot_core.image_metadata_t.key"
            }
        ),
        "{e}"
    );
    let mut b = good.clone();
    b[8..12].copy_from_slice(&0i32.to_be_bytes());
    assert!(matches!(
        bot_core::image_metadata_t::decode(&b),
        Err(DecodeError::StringLength { len: 0, .. })
    ));
    let mut b = good;
    b[8..12].copy_from_slice(&i32::MAX.to_be_bytes());
    assert!(matches!(
        bot_core::image_metadata_t::decode(&b),
        Err(DecodeError::Truncated { .. })
    ));
}

#[test]
fn deep_recursion_is_refused() {
    // A chain of tree_t nodes, each with one child, deeper than MAX_DEPTH.
    let mut b = lcmtest::tree_t::FINGERPRINT.to_be_bytes().to_vec();
    for _ in 0..(MAX_DEPTH + 10) {
        b.extend_from_slice(&[0, 0, 0, 1, 0]); // label ""
        b.extend_from_slice(&1i32.to_be_bytes()); // one child
    }
    let e = lcmtest::tree_t::decode(&b).unwrap_err();
    assert!(
        matches!(
            e,
            DecodeError::TooDeep {
                type_name: "lcmtest.tree_t"
            }
        ),
        "{e}"
    );
}

#[test]
fn encode_checks_lengths_and_strings() {
    let mut s = common::planar_lidar();
    s.nranges = 4;
    let e = s.encode().unwrap_err();
    assert!(
        matches!(
            e,
            EncodeError::LengthMismatch {
                declared: 4,
                actual: 5,
                ..
            }
        ),
        "{e}"
    );
    let mut out = vec![1, 2, 3];
    assert!(s.encode_into(&mut out).is_err());
    assert!(out.is_empty());
    let mut m = common::image();
    m.metadata[0].key = "a\0b".into();
    assert!(matches!(m.encode(), Err(EncodeError::StringNul { .. })));
    let mut a = common::arrays();
    a.mixed2[1].pop();
    assert!(matches!(
        a.encode(),
        Err(EncodeError::LengthMismatch {
            field: "lcmtest.arrays_t.mixed2",
            ..
        })
    ));
}

#[test]
fn encoded_size_matches() {
    assert_eq!(
        common::arrays().encoded_size(),
        common::arrays().encode().unwrap().len()
    );
    assert_eq!(
        common::image().encoded_size(),
        common::image().encode().unwrap().len()
    );
    assert_eq!(
        common::tree().encoded_size(),
        common::tree().encode().unwrap().len()
    );
}

fn any_scan() -> impl Strategy<Value = bot_core::planar_lidar_t> {
    (
        any::<i64>(),
        prop::collection::vec(any::<f32>(), 0..64),
        prop::collection::vec(any::<f32>(), 0..8),
        any::<f32>(),
        any::<f32>(),
    )
        .prop_map(
            |(utime, ranges, intensities, rad0, radstep)| bot_core::planar_lidar_t {
                utime,
                nranges: ranges.len() as i32,
                ranges,
                nintensities: intensities.len() as i32,
                intensities,
                rad0,
                radstep,
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..256), fp in 0usize..4) {
        // Half the time give a right fingerprint so the body decoder is exercised.
        let mut b = bytes;
        let fps = [bot_core::planar_lidar_t::FINGERPRINT, bot_core::image_t::FINGERPRINT,
                   lcmtest::arrays_t::FINGERPRINT, lcmtest::tree_t::FINGERPRINT];
        if b.len() >= 8 && b[0] & 1 == 0 {
            b[..8].copy_from_slice(&fps[fp].to_be_bytes());
        }
        let _ = bot_core::planar_lidar_t::decode(&b);
        let _ = bot_core::image_t::decode(&b);
        let _ = bot_core::image_metadata_t::decode(&b);
        let _ = lcmtest::arrays_t::decode(&b);
        let _ = lcmtest::tree_t::decode(&b);
        let _ = agrinav_lcm_types::lcm::agrinav::status_t::decode(&b);
    }

    #[test]
    fn mutated_samples_decode_or_fail_cleanly(idx in any::<prop::sample::Index>(), pos in any::<prop::sample::Index>(), val in any::<u8>()) {
        let samples = common::samples();
        let (_, bytes, redo) = &samples[idx.index(samples.len())];
        let mut b = bytes.clone();
        let p = pos.index(b.len());
        b[p] = val;
        // Whatever we accept re-encodes to as many bytes, and to exactly the bytes given except
        // that a boolean byte other than 0/1 reads as true (as lcm-gen's C and Python read it).
        if let Ok(again) = redo(&b) {
            prop_assert_eq!(again.len(), b.len());
            prop_assert_eq!(redo(&again).unwrap(), again.clone());
            let diffs: Vec<_> = (0..b.len()).filter(|&i| again[i] != b[i]).collect();
            prop_assert!(diffs.iter().all(|&i| again[i] == 1 && b[i] > 1), "{:?}", diffs);
        }
    }

    #[test]
    fn scans_round_trip(scan in any_scan()) {
        let b = scan.encode().unwrap();
        prop_assert_eq!(b.len(), scan.encoded_size());
        let back = bot_core::planar_lidar_t::decode(&b).unwrap();
        prop_assert_eq!(back.encode().unwrap(), b);
    }
}
