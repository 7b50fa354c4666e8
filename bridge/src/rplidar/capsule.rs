//! Express-family capsules: the dense capsule (answer 0x85, the S2's DenseBoost) and the
//! ultra-dense capsule (0x86), algorithms.md §1.5 and §1.7.
//!
//! A capsule carries its own start angle but not its end: the samples of capsule *k* are spread
//! between its start angle and the start angle of capsule *k + 1*, so a capsule is decoded one
//! capsule late ([`interpolate`]). The integer arithmetic is the SDK's (`handler_capsules.cpp`),
//! so angles agree with rplidar_ros to the last bit.

use super::node::Node;

/// Bit 15 of the start-angle word: the device has (re)started measuring.
pub const START_FLAG: u16 = 0x8000;

/// The two capsule layouts this decoder understands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CapsuleKind {
    /// 0x85: 2 sync/checksum bytes, u16 start angle, 40 × u16 distance (mm).
    Dense,
    /// 0x86: 2 sync/checksum bytes, u32 timestamp, u16 status, u16 start angle, 32 cabins of
    /// 2 × u16 (low 16 bits of a 20-bit word) + 1 byte (two 4-bit high nibbles): 64 samples.
    UltraDense,
}

/// Bytes in a dense capsule.
pub const DENSE_LEN: usize = 84;
/// Bytes in an ultra-dense capsule.
pub const ULTRA_DENSE_LEN: usize = 170;
/// Largest capsule (buffer size for the stream decoder).
pub const MAX_CAPSULE_LEN: usize = ULTRA_DENSE_LEN;

impl CapsuleKind {
    /// Capsule length in bytes.
    pub const fn byte_len(self) -> usize {
        match self {
            CapsuleKind::Dense => DENSE_LEN,
            CapsuleKind::UltraDense => ULTRA_DENSE_LEN,
        }
    }

    /// Offset of the u16 start-angle word.
    pub const fn start_angle_offset(self) -> usize {
        match self {
            CapsuleKind::Dense => 2,
            CapsuleKind::UltraDense => 8,
        }
    }

    /// Samples per capsule (the divisor of the angle increment).
    pub const fn samples(self) -> i32 {
        match self {
            CapsuleKind::Dense => 40,
            CapsuleKind::UltraDense => 64,
        }
    }

    /// The count the SDK uses in its discard threshold: `_countof(cabins)`, which is 40 for the
    /// dense capsule but 32 (cabins, not samples) for the ultra-dense one.
    const fn threshold_count(self) -> i32 {
        match self {
            CapsuleKind::Dense => 40,
            CapsuleKind::UltraDense => 32,
        }
    }
}

/// Received checksum: low nibble of byte 0, high nibble from byte 1.
pub fn received_checksum(c: &[u8]) -> u8 {
    (c[0] & 0x0F) | (c[1] << 4)
}

/// Computed checksum: XOR of every byte after the two sync bytes (for the ultra-dense capsule
/// that starts at the timestamp, which also sits at offset 2).
pub fn computed_checksum(c: &[u8]) -> u8 {
    c[2..].iter().fold(0, |a, b| a ^ b)
}

/// The raw start-angle word of a complete capsule (flag bit included).
pub fn start_word(kind: CapsuleKind, c: &[u8]) -> u16 {
    let o = kind.start_angle_offset();
    u16::from_le_bytes([c[o], c[o + 1]])
}

/// Largest accepted angle between two capsule starts, q8 degrees: the SDK's
/// `(360 · 100 · count / (1e6 / sample_duration_us)) << 8`, i.e. an implied rotation rate of
/// 100 Hz. A zero sample duration (or one so long that 1e6 / it is 0) would divide by zero in the
/// SDK; here it disables the check.
pub fn max_diff_q8(kind: CapsuleKind, sample_duration_us: u32) -> i32 {
    if sample_duration_us == 0 || 1_000_000 / sample_duration_us == 0 {
        return i32::MAX;
    }
    let rate = (1_000_000 / sample_duration_us) as i32;
    (360 * 100 * kind.threshold_count() / rate) << 8
}

/// Angle from `prev_word` to `cur_word` (start flags masked), q8 degrees, in [0, 360°).
pub fn diff_q8(prev_word: u16, cur_word: u16) -> i32 {
    let cur = i32::from(cur_word & 0x7FFF) << 2;
    let prev = i32::from(prev_word & 0x7FFF) << 2;
    let mut d = cur - prev;
    if prev > cur {
        d += 360 << 8;
    }
    d
}

/// State the SDK keeps across capsules while emitting nodes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EmitState {
    /// Sync bit of the last emitted node (a rotation is flagged once, on its first candidate).
    pub last_sync: bool,
    /// Last ultra-dense distance (q2), for the SDK's averaging of close scale-0 samples.
    pub last_dist_q2: u32,
}

/// Emits the nodes of the cached capsule `prev`, whose samples span `diff_q8` (see [`diff_q8`])
/// up to the next capsule's start. `emit` receives each node in order.
pub fn interpolate(
    kind: CapsuleKind,
    prev: &[u8],
    diff_q8: i32,
    st: &mut EmitState,
    mut emit: impl FnMut(Node),
) {
    let n = kind.samples();
    let prev_q8 = i32::from(start_word(kind, prev) & 0x7FFF) << 2;
    let inc_q16 = (diff_q8 << 8) / n;
    let full_q16 = 360 << 16;
    let mut cur_q16 = prev_q8 << 8;
    for k in 0..n as usize {
        let (dist_q2, quality) = match kind {
            CapsuleKind::Dense => dense_sample(prev, k),
            CapsuleKind::UltraDense => ultra_dense_sample(prev, k, &mut st.last_dist_q2),
        };
        let mut angle_q6 = cur_q16 >> 10;
        let candidate = ((cur_q16 + inc_q16) % full_q16) < (inc_q16 << 1);
        let sync = candidate && !st.last_sync;
        cur_q16 += inc_q16;
        if angle_q6 < 0 {
            angle_q6 += 360 << 6;
        }
        if angle_q6 >= 360 << 6 {
            angle_q6 -= 360 << 6;
        }
        emit(Node::from_q6(angle_q6 as u32, dist_q2, quality, sync));
        st.last_sync = sync;
    }
}

/// Sample `k` of a dense capsule: distance in mm → q2; valid points get quality 0x2F << 2.
fn dense_sample(c: &[u8], k: usize) -> (u32, u8) {
    let o = 4 + 2 * k;
    let dist_q2 = u32::from(u16::from_le_bytes([c[o], c[o + 1]])) << 2;
    (dist_q2, if dist_q2 != 0 { 0x2F << 2 } else { 0 })
}

/// Distance thresholds of the ultra-dense piecewise code (mm): (2^10 − 1)·2, then + (2^11 − 1)·3,
/// then + (2^12 − 1)·4.
const SCALE_1_MM: u32 = 2046;
const SCALE_2_MM: u32 = 8187;
const SCALE_3_MM: u32 = 24567;

/// Sample `k` (0..64) of an ultra-dense capsule. The 20-bit word is the cabin's 16-bit low part
/// with a 4-bit high nibble; its low 2 bits choose the scale (2, 3, 4 or 5 mm steps), the bits
/// above the distance field are the quality. Scale-0 samples within 2 mm of the previous sample
/// are averaged with it, as the SDK does.
fn ultra_dense_sample(c: &[u8], k: usize, last_dist_q2: &mut u32) -> (u32, u8) {
    let cabin = 10 + 5 * (k >> 1);
    let lo_off = cabin + 2 * (k & 1);
    let lo = u32::from(u16::from_le_bytes([c[lo_off], c[lo_off + 1]]));
    let hi_byte = u32::from(c[cabin + 4]);
    let hi = if k & 1 == 0 {
        hi_byte & 0x0F
    } else {
        hi_byte >> 4
    };
    let v = lo | (hi << 16);
    let (quality, mut dist_q2) = match v & 0x3 {
        0 => (v >> 12, (v & 0xFFC) * 2),
        1 => ((v >> 13) << 1, (v & 0x1FFC) * 3 + (SCALE_1_MM << 2)),
        2 => ((v >> 14) << 2, (v & 0x3FFC) * 4 + (SCALE_2_MM << 2)),
        _ => ((v >> 15) << 3, (v & 0x7FFC) * 5 + (SCALE_3_MM << 2)),
    };
    if v & 0x3 == 0 && *last_dist_q2 != 0 && dist_q2.abs_diff(*last_dist_q2) <= 8 {
        dist_q2 = (dist_q2 + *last_dist_q2) >> 1;
    }
    *last_dist_q2 = dist_q2;
    (dist_q2, quality as u8)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A dense capsule written out by hand from the layout table (not with the encoder).
    fn hand_dense(start_q6: u16, dists: [u16; 40]) -> Vec<u8> {
        let mut c = vec![0u8; 84];
        c[2..4].copy_from_slice(&start_q6.to_le_bytes());
        for (k, d) in dists.iter().enumerate() {
            c[4 + 2 * k..6 + 2 * k].copy_from_slice(&d.to_le_bytes());
        }
        let chk = c[2..].iter().fold(0u8, |a, b| a ^ b);
        c[0] = 0xA0 | (chk & 0xF);
        c[1] = 0x50 | (chk >> 4);
        c
    }

    #[test]
    fn checksum_nibbles_round_trip() {
        let c = hand_dense(100 * 64, [1000; 40]);
        assert_eq!(c[0] >> 4, 0xA);
        assert_eq!(c[1] >> 4, 0x5);
        assert_eq!(received_checksum(&c), computed_checksum(&c));
    }

    #[test]
    fn dense_samples_are_spread_to_the_next_start() {
        // 10° → 14.5°: 40 samples, 0.1125° apart, distances in mm.
        let mut d = [0u16; 40];
        for (k, v) in d.iter_mut().enumerate() {
            *v = 1000 + k as u16;
        }
        d[5] = 0;
        let c = hand_dense(10 * 64, d);
        let diff = diff_q8(start_word(CapsuleKind::Dense, &c), (14 * 64 + 32) as u16);
        assert_eq!(diff, (4 << 8) + 128);
        let mut nodes = Vec::new();
        interpolate(
            CapsuleKind::Dense,
            &c,
            diff,
            &mut EmitState::default(),
            |n| nodes.push(n),
        );
        assert_eq!(nodes.len(), 40);
        assert!((nodes[0].angle_deg() - 10.0).abs() < 0.01);
        assert!((nodes[39].angle_deg() - (10.0 + 39.0 * 0.1125)).abs() < 0.02);
        assert_eq!(nodes[1].dist_mm_q2, 1001 * 4);
        assert_eq!(nodes[1].quality, 188);
        assert_eq!(nodes[5].dist_mm_q2, 0);
        assert_eq!(nodes[5].quality, 0);
        assert!(nodes.iter().all(|n| !n.is_sync()));
    }

    #[test]
    fn the_zero_crossing_is_flagged_once() {
        let c = hand_dense(358 * 64, [500; 40]);
        let diff = diff_q8(start_word(CapsuleKind::Dense, &c), 2 * 64);
        assert_eq!(diff, 4 << 8);
        let mut nodes = Vec::new();
        interpolate(
            CapsuleKind::Dense,
            &c,
            diff,
            &mut EmitState::default(),
            |n| nodes.push(n),
        );
        let syncs: Vec<usize> = (0..40).filter(|&k| nodes[k].is_sync()).collect();
        assert_eq!(syncs.len(), 1);
        // The flagged sample is the one just before 0° (≥ 359.9°) or at 0°.
        let a = nodes[syncs[0]].angle_deg();
        assert!(!(0.2..359.8).contains(&a), "sync at {a}");
        // Angles after the crossing wrap into [0, 360).
        assert!(nodes[39].angle_deg() < 2.0);
    }

    #[test]
    fn threshold_matches_the_documented_integer_result() {
        // 1e6/31 → 32258 samples/s, 1 440 000 / 32258 = 44°.
        assert_eq!(max_diff_q8(CapsuleKind::Dense, 31), 44 << 8);
        assert_eq!(max_diff_q8(CapsuleKind::Dense, 0), i32::MAX);
    }

    #[test]
    fn ultra_dense_scales_decode_piecewise() {
        let mut c = vec![0u8; 170];
        // Sample 0: scale 0, 1000 mm → units 500 → v = 500 << 2, quality 0x12 in bits 12..19.
        let v0: u32 = (500 << 2) | (0x12 << 12);
        // Sample 1: scale 1, 2046 + 3·100 mm → units 100 → (100 << 2) | 1, quality bits 13.. = 0x21.
        let v1: u32 = (100 << 2) | 1 | (0x21 << 13);
        c[10..12].copy_from_slice(&(v0 as u16).to_le_bytes());
        c[12..14].copy_from_slice(&(v1 as u16).to_le_bytes());
        c[14] = ((v0 >> 16) as u8 & 0xF) | (((v1 >> 16) as u8 & 0xF) << 4);
        let mut last = 0;
        let (d0, q0) = ultra_dense_sample(&c, 0, &mut last);
        assert_eq!((d0, q0), (1000 * 4, 0x12));
        let (d1, q1) = ultra_dense_sample(&c, 1, &mut last);
        assert_eq!((d1, q1), ((2046 + 300) * 4, 0x21 << 1));
    }
}
