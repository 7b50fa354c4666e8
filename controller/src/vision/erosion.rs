//! Erosion (Eq. 25) by the flat diamond B = {(i, j): |i| + |j| <= R} (MATLAB `strel('diamond', R)`),
//! pixels outside the frame counting as set (MATLAB `imerode` / OpenCV's default border value).
//!
//! A ⊖ B = {z | B_z ⊆ A} keeps exactly the pixels whose city-block (L1) distance to the nearest
//! *unset* pixel inside the frame exceeds R. The diamond of radius R is the Minkowski sum of R
//! crosses (the radius-1 diamond), so A ⊖ B is R successive erosions by the 3×3 cross. Forcing
//! the outside back to "set" after every step changes nothing: the frame is a rectangle, and
//! between two pixels of a rectangle a shortest 4-connected path (|dx| + |dy| steps) always stays
//! inside it, so "within L1 distance k of an unset pixel" is the same whether or not paths may
//! leave the frame.
//!
//! Change (speed, same result): until 2026-12-13 this module computed the L1 distance with two
//! row passes and two column passes of saturating byte counters (≈33 instructions per pixel at
//! R = 25, the row passes being serial). Now the mask is packed 64 pixels to a `u64` word and the
//! R cross erosions are bitwise AND / shift on words (two words per SSE2 instruction): measured
//! with callgrind at 640×480 and R = 25, ≈4.9 instructions per pixel in all (packing, 25 steps,
//! unpacking, counting), and the working set (two bit planes, 38 KB) stays in L1/L2. The price
//! is that the cost now grows with R (≈0.065·R instructions per pixel for the steps): the old
//! distance transform's flat cost is only reached again near R ≈ 500, far above the paper's 25. A step after which nothing can change
//! is skipped: after `w + h` steps the result is final (every pixel of the frame is within
//! L1 distance w + h − 2 of every other), so huge R cost no more than that.
//!
//! Change (speed, same result), 2026-12-13: a cross step runs as one flat loop over all rows
//! (frame columns included, restored afterwards) instead of one 10-word loop per row, and the
//! bit planes keep their all-ones frame between calls. Callgrind, 640×480, R = 10 (the `orchard`
//! co-simulation): erosion 1.39 M -> 0.91 M instructions per frame (the 10 cross steps 0.62 M ->
//! 0.28 M, the per-call memset of both planes 0.10 M -> 0); then 0.79 M with the 0/1 packing of
//! [`erode_binary_diamond`] and all-0 / all-1 words unpacked as 64 equal bytes.

/// Reusable scratch of [`erode_diamond`]: two bit planes, `(h + 2)` rows of `words + 2` words,
/// with a frame of all-ones words (the outside counts as set) around the data.
///
/// The frame words (and the padding bits past the width) are written when the frame size
/// changes and are never overwritten after that: [`pack`] writes only data words and each cross
/// step restores the frame words it computed over, so the planes are not re-initialised (a
/// ~90 KB memset at 640×480) on every call.
#[derive(Debug, Clone, Default)]
pub struct ErosionScratch {
    cur: Vec<u64>,
    next: Vec<u64>,
    /// `(w, h)` the frames of `cur` and `next` were laid out for.
    dims: (usize, usize),
}

/// `SPREAD[b]`: the 8 bits of `b` as 8 bytes 0/1, bit k in byte k (little-endian).
const SPREAD: [u64; 256] = {
    let mut t = [0u64; 256];
    let mut b = 0;
    while b < 256 {
        let mut k = 0;
        while k < 8 {
            if b & (1 << k) != 0 {
                t[b] |= 1 << (8 * k);
            }
            k += 1;
        }
        b += 1;
    }
    t
};

/// Bit 0 of each byte of `v` moved to bit k (byte k), by one multiply: the 8 partial products
/// land in distinct bits of the top byte, so no carries.
#[inline(always)]
fn gather_byte_bits(v: u64) -> u64 {
    (v & 0x0101_0101_0101_0101).wrapping_mul(0x0102_0408_1020_4080) >> 56
}

/// Eq. (25): `dst = mask ⊖ diamond(r)`. `mask` is packed `w`×`h`, nonzero = set; `dst` gets 1/0.
/// Returns the number of set pixels of `dst`. A `mask` shorter than `w·h` leaves `dst` empty
/// (and returns 0).
pub fn erode_diamond(
    mask: &[u8],
    w: usize,
    h: usize,
    r: u32,
    dst: &mut Vec<u8>,
    scratch: &mut ErosionScratch,
) -> u64 {
    erode_diamond_with::<true>(cross_step, mask, w, h, r, dst, scratch)
}

/// [`erode_diamond`] of a mask whose bytes are all 0 or 1 (what [`super::otsu::binarize`]
/// writes): the packing then reads bit 0 of each byte as it is, without first mapping nonzero
/// bytes to 1 (a pass over a 64-byte copy of every word's pixels; ≈0.08 M instructions per
/// 640×480 frame). Other byte values count by their bit 0 (2 is unset, 3 is set); no panic.
pub fn erode_binary_diamond(
    mask: &[u8],
    w: usize,
    h: usize,
    r: u32,
    dst: &mut Vec<u8>,
    scratch: &mut ErosionScratch,
) -> u64 {
    erode_diamond_with::<false>(cross_step, mask, w, h, r, dst, scratch)
}

/// A cross step: `(cur, next, words, h, pad)`.
type CrossStep = fn(&[u64], &mut [u64], usize, usize, u64);

/// [`erode_diamond`] (`NONZERO`: any nonzero byte is set) or [`erode_binary_diamond`] (bit 0
/// decides) with the given build of the cross step.
fn erode_diamond_with<const NONZERO: bool>(
    cross_step: CrossStep,
    mask: &[u8],
    w: usize,
    h: usize,
    r: u32,
    dst: &mut Vec<u8>,
    scratch: &mut ErosionScratch,
) -> u64 {
    let n = w * h;
    if mask.len() < n || n == 0 {
        dst.clear();
        return 0;
    }
    dst.resize(n, 0);
    let words = w.div_ceil(64);
    let stride = words + 2;
    let len = stride * (h + 2);
    // Bits of the last word beyond the width: always set (outside the frame).
    let pad = if w.is_multiple_of(64) {
        0
    } else {
        !0u64 << (w % 64)
    };
    if scratch.dims != (w, h) || scratch.cur.len() != len || scratch.next.len() != len {
        for plane in [&mut scratch.cur, &mut scratch.next] {
            plane.clear();
            plane.resize(len, !0);
        }
        scratch.dims = (w, h);
    }
    pack::<NONZERO>(&mask[..n], w, h, stride, pad, &mut scratch.cur);
    let steps = (r as usize).min(w + h);
    for _ in 0..steps {
        cross_step(&scratch.cur, &mut scratch.next, words, h, pad);
        std::mem::swap(&mut scratch.cur, &mut scratch.next);
    }
    unpack(&scratch.cur, w, h, stride, pad, dst)
}

/// Packs `mask` (nonzero = set) into the data words of `plane` (row y at `(y + 1)·stride + 1`),
/// bit j of word i being pixel `64 i + j`; bits past the width are set. With `NONZERO = false`
/// a byte's bit 0 is its value (the mask is 0/1).
fn pack<const NONZERO: bool>(
    mask: &[u8],
    w: usize,
    h: usize,
    stride: usize,
    pad: u64,
    plane: &mut [u64],
) {
    let words = w.div_ceil(64);
    for y in 0..h {
        let src = &mask[y * w..(y + 1) * w];
        let out = &mut plane[(y + 1) * stride + 1..(y + 1) * stride + 1 + words];
        let mut chunks = src.chunks_exact(64);
        for (o, c) in out.iter_mut().zip(&mut chunks) {
            let mut ones = [0u8; 64];
            let ones: &[u8] = if NONZERO {
                // Nonzero -> 1 first, 16 bytes per instruction.
                for (t, &m) in ones.iter_mut().zip(c) {
                    *t = m.min(1);
                }
                &ones
            } else {
                c
            };
            let mut word = 0u64;
            for (k, b) in ones.chunks_exact(8).enumerate() {
                let v = u64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]);
                word |= gather_byte_bits(v) << (8 * k);
            }
            *o = word;
        }
        let rest = chunks.remainder();
        if !rest.is_empty() {
            let mut word = pad;
            for (j, &m) in rest.iter().enumerate() {
                let set = if NONZERO { m != 0 } else { m & 1 != 0 };
                word |= u64::from(set) << j;
            }
            out[words - 1] = word;
        }
    }
}

/// One erosion by the 3×3 cross: a data bit stays set iff it and its four neighbours are set
/// (the all-ones frame around the data supplies the outside). Bits past the width are set again.
/// Compiled for the baseline and for AVX2 (four words per instruction), dispatched at run time.
#[multiversion::multiversion(targets("x86_64+avx2"))]
fn cross_step(cur: &[u64], next: &mut [u64], words: usize, h: usize, pad: u64) {
    cross_step_portable(cur, next, words, h, pad)
}

/// The body of [`cross_step`], inlined into each of its versions; called directly it is the
/// baseline build (the tests run both).
///
/// Rows 1..=h are one flat run of `h·stride` words, frame columns included: one long loop over
/// five shifted slices (which the compiler vectorises) instead of `h` loops of `words` (10 at
/// 640 px, mostly loop overhead). The frame columns come out of it wrong and are set back to
/// all ones afterwards, with the padding bits; the data words read only `cur`, whose frame is
/// intact, so they are exactly what the row-by-row loop gave.
#[inline(always)]
fn cross_step_portable(cur: &[u64], next: &mut [u64], words: usize, h: usize, pad: u64) {
    let stride = words + 2;
    let n = h * stride;
    let (up, down) = (&cur[..n], &cur[2 * stride..2 * stride + n]);
    let (left, mid, right) = (
        &cur[stride - 1..stride - 1 + n],
        &cur[stride..stride + n],
        &cur[stride + 1..stride + 1 + n],
    );
    let out = &mut next[stride..stride + n];
    for (((((o, &a), &l), &r), &u), &d) in out
        .iter_mut()
        .zip(mid)
        .zip(left)
        .zip(right)
        .zip(up)
        .zip(down)
    {
        // Pixel x − 1 is bit j − 1 (or bit 63 of the word before), x + 1 is bit j + 1.
        let west = (a << 1) | (l >> 63);
        let east = (a >> 1) | (r << 63);
        *o = a & west & east & u & d;
    }
    for row in out.chunks_exact_mut(stride) {
        row[0] = !0;
        row[words] |= pad;
        row[words + 1] = !0;
    }
}

/// Unpacks the data words of `plane` into `dst` (1/0 bytes), returning the number of set pixels.
fn unpack(plane: &[u64], w: usize, h: usize, stride: usize, pad: u64, dst: &mut [u8]) -> u64 {
    let words = w.div_ceil(64);
    let mut count = 0u64;
    for y in 0..h {
        let src = &plane[(y + 1) * stride + 1..][..words];
        let out = &mut dst[y * w..(y + 1) * w];
        let mut chunks = out.chunks_exact_mut(64);
        for (c, &word) in (&mut chunks).zip(src) {
            count += u64::from(word.count_ones());
            // Most words lie inside the ground or the track: 64 equal bytes, stored whole
            // (a few vector stores instead of 8 table look-ups).
            if let (0 | u64::MAX, Ok(c)) = (word, <&mut [u8; 64]>::try_from(&mut *c)) {
                *c = [(word & 1) as u8; 64];
                continue;
            }
            for (k, o) in c.chunks_exact_mut(8).enumerate() {
                o.copy_from_slice(&SPREAD[((word >> (8 * k)) & 0xff) as usize].to_le_bytes());
            }
        }
        let rest = chunks.into_remainder();
        if !rest.is_empty() {
            let word = src[words - 1] & !pad;
            count += u64::from(word.count_ones());
            for (j, o) in rest.iter_mut().enumerate() {
                *o = ((word >> j) & 1) as u8;
            }
        }
    }
    count
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(mask: &[u8], w: usize, h: usize, r: i64) -> Vec<u8> {
        let mut out = vec![0; w * h];
        for y in 0..h as i64 {
            for x in 0..w as i64 {
                let mut keep = true;
                for dy in -r..=r {
                    for dx in -(r - dy.abs())..=(r - dy.abs()) {
                        let (yy, xx) = (y + dy, x + dx);
                        let inside = yy >= 0 && xx >= 0 && yy < h as i64 && xx < w as i64;
                        if inside && mask[(yy as usize) * w + xx as usize] == 0 {
                            keep = false;
                        }
                    }
                }
                out[y as usize * w + x as usize] = u8::from(keep);
            }
        }
        out
    }

    #[test]
    fn single_hole_carves_a_diamond() {
        // 7x7 all set except the centre: R = 2 clears exactly the 13 pixels with L1 <= 2.
        let mut m = vec![1u8; 49];
        m[24] = 0;
        let (mut d, mut s) = (Vec::new(), ErosionScratch::default());
        erode_diamond(&m, 7, 7, 2, &mut d, &mut s);
        let cleared = d.iter().filter(|&&v| v == 0).count();
        assert_eq!(cleared, 13);
        assert_eq!(d[24 - 2], 0);
        assert_eq!(d[24 - 3], 1);
        assert_eq!(d[24 - 8], 0); // (-1, -1): L1 2
        assert_eq!(d[24 - 16], 1); // (-2, -2): L1 4
        // Outside the frame counts as set: a full mask stays full.
        erode_diamond(&[1; 12], 4, 3, 25, &mut d, &mut s);
        assert_eq!(d, vec![1; 12]);
    }

    #[test]
    fn matches_direct_definition() {
        let (mut d, mut s) = (Vec::new(), ErosionScratch::default());
        for &(w, h) in &[(1usize, 1usize), (9, 7), (13, 4), (1, 11), (20, 17)] {
            let m: Vec<u8> = (0..w * h)
                .map(|i| u8::from((i * 2654435761usize) % 97 > 9))
                .collect();
            for r in [0u32, 1, 2, 3, 5, 30, 254, 255, 300] {
                erode_diamond(&m, w, h, r, &mut d, &mut s);
                assert_eq!(d, naive(&m, w, h, i64::from(r)), "{w}x{h} r={r}");
            }
        }
    }

    #[test]
    fn reused_scratch_gives_what_a_fresh_one_gives() {
        // The frame words are laid out once per size and kept: switching sizes back and forth,
        // and running fewer steps after more (so the planes were swapped an odd number of
        // times), must give what a fresh scratch gives, in both builds of the cross step.
        let mut s = ErosionScratch::default();
        let mut d = Vec::new();
        let builds: [CrossStep; 2] = [cross_step, cross_step_portable];
        let mut seed = 40;
        for &(w, h, r) in &[
            (65usize, 9usize, 3u32),
            (70, 5, 2),
            (65, 9, 0),
            (64, 9, 5),
            (65, 9, 1),
            (130, 4, 4),
            (65, 9, 3),
        ] {
            seed += 1;
            let m = random_mask(w, h, 240, seed);
            for step in builds {
                let count = erode_diamond_with::<true>(step, &m, w, h, r, &mut d, &mut s);
                let (mut fresh, mut fs) = (Vec::new(), ErosionScratch::default());
                let want = erode_diamond_with::<true>(step, &m, w, h, r, &mut fresh, &mut fs);
                assert_eq!((count, &d), (want, &fresh), "{w}x{h} r={r}");
                assert_eq!(d, naive(&m, w, h, i64::from(r)), "{w}x{h} r={r}");
            }
        }
    }

    #[test]
    fn binary_entry_goes_by_bit_0() {
        // 0/1 masks are checked against the definition with the others (below); other bytes
        // go by bit 0: 2 and 0xfe are unset, 3 and 0xff set, in a partial and a whole word.
        let (mut e, mut s) = (Vec::new(), ErosionScratch::default());
        let m = [3u8, 2, 0xff, 0xfe, 1, 0, 3, 3, 2];
        erode_binary_diamond(&m, 9, 1, 0, &mut e, &mut s);
        assert_eq!(e, vec![1, 0, 1, 0, 1, 0, 1, 1, 0]);
        let long: Vec<u8> = (0..130).map(|i| [3u8, 2][i % 2]).collect();
        erode_binary_diamond(&long, 130, 1, 0, &mut e, &mut s);
        let want: Vec<u8> = (0..130).map(|i| [1u8, 0][i % 2]).collect();
        assert_eq!(e, want);
        // Too short a mask: empty result, as erode_diamond.
        assert_eq!(erode_binary_diamond(&[1; 5], 3, 2, 1, &mut e, &mut s), 0);
        assert!(e.is_empty());
    }

    /// xorshift bytes, `density` of 256 set (set values vary: any nonzero byte counts).
    fn random_mask(w: usize, h: usize, density: u64, seed: u64) -> Vec<u8> {
        let mut x = seed | 1;
        (0..w * h)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                if (x >> 8) % 256 < density {
                    (x as u8) | 1
                } else {
                    0
                }
            })
            .collect()
    }

    #[test]
    fn bit_packed_rows_match_direct_definition_at_word_edges() {
        // Widths around the 64-pixel word boundary, sparse and dense holes, R from 0 to larger
        // than the image; the count returned is the number of set pixels.
        let (mut d, mut s) = (Vec::new(), ErosionScratch::default());
        let mut seed = 7;
        for &(w, h) in &[
            (1usize, 1usize),
            (63, 5),
            (64, 4),
            (65, 6),
            (127, 3),
            (128, 2),
            (130, 7),
            (200, 2),
        ] {
            for density in [250u64, 254, 200, 40] {
                seed += 1;
                let m = random_mask(w, h, density, seed);
                // The same mask as 0/1 bytes, for the bit-0 packing of `erode_binary_diamond`.
                let m01: Vec<u8> = m.iter().map(|&v| v.min(1)).collect();
                for r in [0u32, 1, 2, 3, 6, 9] {
                    let want = naive(&m, w, h, i64::from(r));
                    // The dispatched build (AVX2 on AVX2 CPUs) and the baseline build.
                    let builds: [CrossStep; 2] = [cross_step, cross_step_portable];
                    for step in builds {
                        let count = erode_diamond_with::<true>(step, &m, w, h, r, &mut d, &mut s);
                        assert_eq!(d, want, "{w}x{h} density {density} r={r}");
                        assert_eq!(count, want.iter().map(|&v| u64::from(v)).sum::<u64>());
                        let count =
                            erode_diamond_with::<false>(step, &m01, w, h, r, &mut d, &mut s);
                        assert_eq!(d, want, "0/1 {w}x{h} density {density} r={r}");
                        assert_eq!(count, want.iter().map(|&v| u64::from(v)).sum::<u64>());
                    }
                }
            }
        }
        // R beyond w + h: one hole clears everything, no hole keeps everything.
        let mut m = vec![3u8; 70 * 3];
        assert_eq!(erode_diamond(&m, 70, 3, 1000, &mut d, &mut s), 210);
        assert_eq!(d, vec![1; 210]);
        m[69] = 0;
        assert_eq!(erode_diamond(&m, 70, 3, 72, &mut d, &mut s), 0);
        assert_eq!(d, naive(&m, 70, 3, 72));
        assert_eq!(erode_diamond(&m, 70, 3, u32::MAX, &mut d, &mut s), 0);
        assert_eq!(d, vec![0; 210]);
        // All zeros stay zeros; R = 0 normalises any nonzero byte to 1.
        assert_eq!(erode_diamond(&[0; 65], 65, 1, 0, &mut d, &mut s), 0);
        assert_eq!(d, vec![0; 65]);
        let bytes: Vec<u8> = (0..=255u8).collect();
        assert_eq!(erode_diamond(&bytes, 256, 1, 0, &mut d, &mut s), 255);
        let want: Vec<u8> = bytes.iter().map(|&b| u8::from(b != 0)).collect();
        assert_eq!(d, want);
        // Too short a mask: empty result.
        assert_eq!(erode_diamond(&[1; 5], 3, 2, 1, &mut d, &mut s), 0);
        assert!(d.is_empty());
    }
}
