//! Fuzzes the bot_core.image_t decoder: any bytes give Ok or a typed error, never a panic, and
//! whatever decodes re-encodes to a message of the same length that decodes to the same bytes again.
#![no_main]

use agrinav_lcm_types::lcm::{LcmType, bot_core::image_t as T};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    // Also try the body behind the right fingerprint, so the fuzzer need not find it.
    let mut framed = T::FINGERPRINT.to_be_bytes().to_vec();
    framed.extend_from_slice(data);
    for bytes in [data, &framed[..]] {
        if let Ok(v) = T::decode(bytes) {
            let again = v.encode().expect("a decoded value encodes");
            assert_eq!(again.len(), bytes.len());
            let back = T::decode(&again).expect("re-decodes");
            assert_eq!(back.encode().expect("encodes"), again);
        }
    }
});
