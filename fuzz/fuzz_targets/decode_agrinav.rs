//! Fuzzes the decoders of agrinav's own types (command, status, obstacles): Ok or a typed error,
//! never a panic; whatever decodes re-encodes to the same length.
#![no_main]

use agrinav_lcm_types::lcm::{LcmType, agrinav};
use libfuzzer_sys::fuzz_target;

fn check<T: LcmType + PartialEq + std::fmt::Debug>(data: &[u8]) {
    let mut framed = T::FINGERPRINT.to_be_bytes().to_vec();
    framed.extend_from_slice(data);
    for bytes in [data, &framed[..]] {
        if let Ok(v) = T::decode(bytes) {
            let again = v.encode().expect("a decoded value encodes");
            assert_eq!(again.len(), bytes.len());
        }
    }
}

fuzz_target!(|data: &[u8]| {
    check::<agrinav::drive_command_t>(data);
    check::<agrinav::status_t>(data);
    check::<agrinav::obstacle_list_t>(data);
});
