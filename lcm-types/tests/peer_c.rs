//! Byte-for-byte agreement with lcm-gen's C output (Debian liblcm-bin 1.3.1, compiled with gcc
//! against liblcm-dev): fingerprints of every type, lcm-gen's encodings of the sample values
//! equal ours, lcm-gen decodes ours (consuming every byte) and re-encodes them identically, and
//! we decode lcm-gen's encodings back to the sample values.

mod common;

use agrinav_lcm_types::lcm::{LcmType, agrinav, bot_core};
use common::lcmtest;
use std::process::Command;

fn ours() -> Vec<(&'static str, &'static str, u64)> {
    macro_rules! fp {
        ($($t:ty),* $(,)?) => { vec![$((<$t>::LCM_NAME, std::any::type_name::<$t>(), <$t>::FINGERPRINT)),*] };
    }
    fp![
        bot_core::planar_lidar_t,
        bot_core::image_t,
        bot_core::image_metadata_t,
        agrinav::drive_command_t,
        agrinav::status_t,
        agrinav::obstacle_t,
        agrinav::obstacle_list_t,
        lcmtest::primitives_t,
        lcmtest::arrays_t,
        lcmtest::tree_t,
        lcmtest::inner::point_t,
    ]
}

#[test]
fn fingerprints_equal_lcm_gen_for_every_type() {
    let out = common::run_ok(Command::new(common::c_driver()).arg("hash"));
    let text = String::from_utf8(out).expect("utf8");
    let theirs: Vec<(String, u64)> = text
        .lines()
        .map(|l| {
            let (n, h) = l.split_once(' ').expect("name hash");
            (n.to_string(), u64::from_str_radix(h, 16).expect("hex"))
        })
        .collect();
    let ours = ours();
    assert_eq!(theirs.len(), ours.len());
    for (lcm_name, rust_name, fp) in ours {
        let c_name = lcm_name.replace('.', "_");
        let (_, h) = theirs
            .iter()
            .find(|(n, _)| *n == c_name)
            .unwrap_or_else(|| panic!("{c_name} missing"));
        assert_eq!(*h, fp, "{rust_name}: lcm-gen {h:#018x}, ours {fp:#018x}");
    }
    // Every type the generator parsed is in the list above.
    let sources: Vec<_> = common::lcm_files()
        .iter()
        .map(|p| agrinav_lcm_types::codegen::Source {
            name: p.display().to_string(),
            text: std::fs::read_to_string(p).expect("read"),
        })
        .collect();
    let parsed = agrinav_lcm_types::codegen::parse_all(&sources).expect("parse");
    assert_eq!(parsed.len(), theirs.len());
}

#[test]
fn pinned_fingerprints() {
    assert_eq!(bot_core::planar_lidar_t::FINGERPRINT, 0xe3d1_7423_180b_5e8d);
    assert_eq!(bot_core::image_t::FINGERPRINT, 0x1473_9ffe_13d5_f5f0);
    assert_eq!(
        bot_core::image_metadata_t::FINGERPRINT,
        0x9a4b_634d_0577_fb8e
    );
    assert_eq!(bot_core::planar_lidar_t::BASE_HASH, 0xf1e8_ba11_8c05_af46);
    assert_eq!(bot_core::image_t::BASE_HASH, 0x6fee_6cb2_0472_ff6a);
}

fn reencode(c_name: &str, bytes: &[u8]) -> Vec<u8> {
    common::run_with_stdin(
        Command::new(common::c_driver()).args(["reencode", c_name]),
        bytes,
    )
}

#[test]
fn lcm_gen_c_encodes_the_samples_exactly_as_we_do() {
    for (dotted, ours, _) in common::samples() {
        let c_name = &common::c_name(dotted);
        let theirs = common::run_ok(Command::new(common::c_driver()).args(["sample", c_name]));
        assert_eq!(hex(&theirs), hex(&ours), "{c_name}: lcm-gen C vs ours");
    }
}

#[test]
fn lcm_gen_c_decodes_ours_and_we_decode_theirs() {
    for (dotted, ours, redo) in common::samples() {
        let c_name = &common::c_name(dotted);
        // Ours -> lcm-gen's decoder -> lcm-gen's encoder: unchanged.
        assert_eq!(
            hex(&reencode(c_name, &ours)),
            hex(&ours),
            "{c_name}: C re-encoding of ours"
        );
        // lcm-gen's sample -> our decoder -> our encoder: unchanged.
        let theirs = common::run_ok(Command::new(common::c_driver()).args(["sample", c_name]));
        assert_eq!(
            hex(&redo(&theirs).expect("we decode lcm-gen's bytes")),
            hex(&theirs),
            "{c_name}"
        );
    }
    // And the decoded values are the sample values, field for field.
    let theirs =
        common::run_ok(Command::new(common::c_driver()).args(["sample", "lcmtest_arrays_t"]));
    assert_eq!(
        lcmtest::arrays_t::decode(&theirs).expect("decode"),
        common::arrays()
    );
    let theirs =
        common::run_ok(Command::new(common::c_driver()).args(["sample", "bot_core_image_t"]));
    assert_eq!(
        bot_core::image_t::decode(&theirs).expect("decode"),
        common::image()
    );
    let theirs =
        common::run_ok(Command::new(common::c_driver()).args(["sample", "lcmtest_tree_t"]));
    assert_eq!(
        lcmtest::tree_t::decode(&theirs).expect("decode"),
        common::tree()
    );
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}
