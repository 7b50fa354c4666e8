//! Device-side encoders: what an RPLIDAR sends. Used by device emulators (the pseudo-terminal
//! tests), the fuzz corpus and the decoding benchmark; the host side never needs them.
//!
//! Layouts: algorithms.md §1.3-§1.5.

use super::capsule::{DENSE_LEN, START_FLAG, ULTRA_DENSE_LEN};
use super::protocol::{Descriptor, SendMode};

/// Appends a response descriptor.
pub fn descriptor(len: u32, mode: SendMode, answer: u8, out: &mut Vec<u8>) {
    out.extend_from_slice(&Descriptor { len, mode, answer }.encode());
}

/// Appends a single-mode response: descriptor + payload.
pub fn single_response(answer: u8, payload: &[u8], out: &mut Vec<u8>) {
    descriptor(payload.len() as u32, SendMode::Single, answer, out);
    out.extend_from_slice(payload);
}

/// Appends a standard 5-byte node (`angle_q6` < 2^15, quality 0..63).
pub fn standard_node(start: bool, quality: u8, angle_q6: u32, dist_q2: u16, out: &mut Vec<u8>) {
    let b0 = ((quality & 0x3F) << 2) | if start { 0b01 } else { 0b10 };
    let a = (((angle_q6 & 0x7FFF) as u16) << 1) | 1;
    out.extend_from_slice(&[
        b0,
        a as u8,
        (a >> 8) as u8,
        dist_q2 as u8,
        (dist_q2 >> 8) as u8,
    ]);
}

fn seal(c: &mut [u8]) {
    let chk = c[2..].iter().fold(0u8, |a, b| a ^ b);
    c[0] = 0xA0 | (chk & 0x0F);
    c[1] = 0x50 | (chk >> 4);
}

fn start_word(start_q6: u16, start: bool) -> [u8; 2] {
    ((start_q6 & 0x7FFF) | if start { START_FLAG } else { 0 }).to_le_bytes()
}

/// Appends a dense capsule (0x85): start angle (q6 degrees), start flag, 40 distances in mm.
pub fn dense_capsule(start_q6: u16, start: bool, dist_mm: &[u16; 40], out: &mut Vec<u8>) {
    let mut c = [0u8; DENSE_LEN];
    c[2..4].copy_from_slice(&start_word(start_q6, start));
    for (k, d) in dist_mm.iter().enumerate() {
        c[4 + 2 * k..6 + 2 * k].copy_from_slice(&d.to_le_bytes());
    }
    seal(&mut c);
    out.extend_from_slice(&c);
}

/// The 20-bit ultra-dense sample word for a distance (mm) and quality: the finest scale that
/// holds the distance (2 mm steps to 2046 mm, 3 mm to 8187 mm, 4 mm to 24567 mm, then 5 mm);
/// quality keeps the bits that scale leaves room for.
pub fn ultra_dense_word(dist_mm: u32, quality: u8) -> u32 {
    let q = u32::from(quality);
    if dist_mm <= 2046 {
        ((dist_mm / 2) << 2) | (q << 12)
    } else if dist_mm <= 8187 {
        (((dist_mm - 2046) / 3) << 2) | 1 | ((q >> 1) << 13)
    } else if dist_mm <= 24567 {
        (((dist_mm - 8187) / 4) << 2) | 2 | ((q >> 2) << 14)
    } else {
        (((dist_mm - 24567) / 5).min(0x1FFF) << 2) | 3 | ((q >> 3) << 15)
    }
}

/// Appends an ultra-dense capsule (0x86) holding 64 samples (distance mm, quality).
pub fn ultra_dense_capsule(
    timestamp: u32,
    start_q6: u16,
    start: bool,
    samples: &[(u32, u8); 64],
    out: &mut Vec<u8>,
) {
    let mut c = [0u8; ULTRA_DENSE_LEN];
    c[2..6].copy_from_slice(&timestamp.to_le_bytes());
    c[8..10].copy_from_slice(&start_word(start_q6, start));
    for cabin in 0..32 {
        let o = 10 + 5 * cabin;
        let w0 = ultra_dense_word(samples[2 * cabin].0, samples[2 * cabin].1);
        let w1 = ultra_dense_word(samples[2 * cabin + 1].0, samples[2 * cabin + 1].1);
        c[o..o + 2].copy_from_slice(&(w0 as u16).to_le_bytes());
        c[o + 2..o + 4].copy_from_slice(&(w1 as u16).to_le_bytes());
        c[o + 4] = ((w0 >> 16) as u8 & 0x0F) | (((w1 >> 16) as u8 & 0x0F) << 4);
    }
    seal(&mut c);
    out.extend_from_slice(&c);
}
