//! The property every decoder fuzz target checks, shared by the targets (`#[path]`-included).

use agrinav_lcm_types::lcm::LcmType;

/// Decodes `data` as `T`, raw and behind `T`'s fingerprint (so the fuzzer need not find it):
/// Ok or a typed error, never a panic; whatever decodes re-encodes to as many bytes, and that
/// encoding decodes and re-encodes to itself.
pub fn decode_roundtrip<T: LcmType>(data: &[u8]) {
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
}
