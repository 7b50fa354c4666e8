//! Byte-for-byte agreement with lcm-gen's Python output (Debian `lcm-gen -p` on our .lcm files),
//! the bytes carried through PyPI `lcm` 1.5.3 (`memq://`): Python's encodings of the sample
//! values equal ours, Python decodes ours and re-encodes them identically, and we decode
//! Python's encodings back to the sample values.

mod common;

use agrinav_lcm_types::lcm::{LcmType, agrinav, bot_core};
use std::process::Command;

fn python(mode: &str, dotted: &str, stdin: &[u8]) -> Vec<u8> {
    let (py, types) = common::python_peer();
    let mut cmd = Command::new(py);
    cmd.arg(common::crate_dir().join("tests/peer/peer.py"))
        .arg(types)
        .args([mode, dotted]);
    common::run_with_stdin(&mut cmd, stdin)
}

#[test]
fn python_encodes_the_samples_exactly_as_we_do() {
    for (d, ours, _) in common::samples() {
        let theirs = python("sample", d, &[]);
        assert_eq!(theirs, ours, "{d}: Python vs ours");
    }
}

#[test]
fn python_decodes_ours_and_we_decode_theirs() {
    for (d, ours, redo) in common::samples() {
        assert_eq!(
            python("reencode", d, &ours),
            ours,
            "{d}: Python re-encoding of ours"
        );
        let theirs = python("sample", d, &[]);
        assert_eq!(
            redo(&theirs).expect("we decode Python's bytes"),
            theirs,
            "{d}"
        );
    }
    let theirs = python("sample", "bot_core.planar_lidar_t", &[]);
    assert_eq!(
        bot_core::planar_lidar_t::decode(&theirs).expect("decode"),
        common::planar_lidar()
    );
    let theirs = python("sample", "agrinav.status_t", &[]);
    assert_eq!(
        agrinav::status_t::decode(&theirs).expect("decode"),
        common::status()
    );
    let theirs = python("sample", "lcmtest.arrays_t", &[]);
    assert_eq!(
        common::lcmtest::arrays_t::decode(&theirs).expect("decode"),
        common::arrays()
    );
}
