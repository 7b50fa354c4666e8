//! RGB -> H of HSV (paper §4.2), MATLAB `rgb2hsv` convention: H in [0, 1), red at 0, through
//! yellow (1/6), green (1/3), cyan, blue (2/3), magenta, back to red; gray pixels (max = min) get 0.
//!
//! The pipeline works on the 8-bit code `round(255·H)` (what `hue.png` holds), computed exactly:
//! bit-identical everywhere. [`hue_of_rgb`] is the real-valued reference the code is tested
//! against.
//!
//! Change (speed, same codes), 2026-12-13: the code was an integer formula with a per-pixel table
//! lookup (`ceil(2^32 / 12d)`), which kept the row loop scalar (≈37 instructions per pixel). It
//! is now one `f32` division with branch-free selects ([`hue_code_of_rgb`]), which the compiler
//! vectorises on plain SSE2 (4 divisions per instruction): ≈16 instructions per pixel, about half
//! of them picking the channels out of the packed 3-byte pixels (SSE2 has no byte shuffle). An
//! exhaustive test over all 2^24 colours pins it to exact integer division and to the `f64`
//! reference.
//!
//! Change (speed, same codes and counts), 2026-12-13: the pipeline's washed-out test no longer
//! makes its own pass over every 4th row's bytes; [`hue_row_counting`] writes the chroma flags
//! from the hue loop's `max − min`. Callgrind, 640×480 (`orchard` co-simulation): hue plus chroma
//! 1.65 M -> 1.36 M instructions per frame.

use super::frame::{FrameError, FrameView, PixelFormat};

/// H of HSV in [0, 1) for one 8-bit RGB pixel, as MATLAB `rgb2hsv` computes it.
pub fn hue_of_rgb(r: u8, g: u8, b: u8) -> f64 {
    let (r, g, b) = (f64::from(r), f64::from(g), f64::from(b));
    let v = r.max(g).max(b);
    let delta = v - r.min(g).min(b);
    if delta == 0.0 {
        return 0.0;
    }
    // MATLAB assigns the r, g, b branches in that order, later ones overwriting; at ties the
    // branches agree, so the order does not change the value.
    let h6 = if b == v {
        4.0 + (r - g) / delta
    } else if g == v {
        2.0 + (b - r) / delta
    } else {
        (g - b) / delta
    };
    let h = h6 / 6.0;
    if h < 0.0 { h + 1.0 } else { h }
}

/// `1.5 · 2^23`: adding it to an `f32` in (−0.5, 256) rounds to the nearest integer and leaves
/// that integer in the low mantissa bits (the exponent stays 2^23 over the whole range).
const ROUND_MAGIC: f32 = 12_582_912.0;

/// `round(255·H)` (halves up) for one pixel, exact. With d = max − min and N = 6·d·H (an integer
/// in [0, 6d)), the code is `floor((85 N + d) / (2d))`, and that equals
/// `round((170 N + 1) / (4d))`: moving the numerator down by half a step (d − 1/2 of 2d) turns
/// the floor into a rounding that is never a tie and never within 1/(4d) ≥ 1/1020 of one, far
/// more than the `f32` division's error (< 2^-16 here; numerator < 2^18 and denominator ≤ 1020
/// are exact in `f32`). Gray pixels (d = 0) have N = 0 and divide 1 by 4: code 0.
#[inline(always)]
pub fn hue_code_of_rgb(r: u8, g: u8, b: u8) -> u8 {
    hue_code_and_chroma(r, g, b).0
}

/// [`hue_code_of_rgb`] and the pixel's chroma `max(R,G,B) − min(R,G,B)` (the `d` it divides by),
/// for callers that want both from one pass.
#[inline(always)]
fn hue_code_and_chroma(r: u8, g: u8, b: u8) -> (u8, i16) {
    let (r, g, b) = (i16::from(r), i16::from(g), i16::from(b));
    let mx = r.max(g).max(b);
    let d = mx - r.min(g).min(b);
    // MATLAB's branch order (r, then g, then b) at ties; branch-free once vectorised.
    let n = if mx == r {
        g - b
    } else if mx == g {
        2 * d + b - r
    } else {
        4 * d + r - g
    };
    let n = if n < 0 { n + 6 * d } else { n };
    let q = (170.0 * f32::from(n) + 1.0) / f32::from(4 * d.max(1)) + ROUND_MAGIC;
    (q.to_bits() as u8, d)
}

/// Fills `out` (packed, `width·height` bytes, resized if needed) with the 8-bit hue code of every
/// pixel of `frame`. Gray frames give all zeros (MATLAB: H = 0 where S = 0). The frame layout is
/// checked first, so no read goes outside `frame.data`.
pub fn hue_plane(frame: &FrameView, out: &mut Vec<u8>) -> Result<(), FrameError> {
    frame.validate()?;
    let w = frame.width as usize;
    out.resize(w * frame.height as usize, 0);
    for (y, dst) in out.chunks_exact_mut(w).enumerate() {
        hue_row(frame, y, dst);
    }
    Ok(())
}

/// Hue codes of row `y` of a frame that passed [`FrameView::validate`], into `dst`
/// (`width` bytes). A row outside the frame or a short `dst` leaves `dst` (or its tail) untouched
/// rather than reading out of bounds.
///
/// Compiled twice, for the x86-64 baseline (SSE2) and for AVX2, and dispatched at run time
/// ([`multiversion`]): with SSSE3's byte shuffles and 8-lane `f32` division the compiler
/// deinterleaves 3-byte pixels in registers, which SSE2 cannot (half the baseline's ~16
/// instructions per pixel go to picking the channels apart). The arithmetic is the same
/// integer and IEEE `f32` operations in both versions (Rust never fuses a multiply and an add
/// on its own), so the codes are bit-identical on every CPU.
#[multiversion::multiversion(targets("x86_64+avx2"))]
pub fn hue_row(frame: &FrameView, y: usize, dst: &mut [u8]) {
    hue_row_portable(frame, y, dst)
}

/// The body of [`hue_row`], inlined into each of its versions; called directly it is the
/// baseline build (the tests check both against the reference).
#[inline(always)]
fn hue_row_portable(frame: &FrameView, y: usize, dst: &mut [u8]) {
    let w = frame.width as usize;
    let bpp = frame.format.bytes_per_pixel();
    let start = y.saturating_mul(frame.stride_bytes);
    let Some(row) = frame.data.get(start..start.saturating_add(w * bpp)) else {
        return;
    };
    // One loop per layout with the channel offsets as constants: the compiler vectorises a
    // fixed-stride, fixed-offset loop, not one with run-time offsets.
    match frame.format {
        PixelFormat::Gray8 => dst.iter_mut().take(w).for_each(|o| *o = 0),
        PixelFormat::Rgb8 => codes_of_row::<3, 0, 2>(row, dst),
        PixelFormat::Bgr8 => codes_of_row::<3, 2, 0>(row, dst),
        PixelFormat::Rgba8 => codes_of_row::<4, 0, 2>(row, dst),
        PixelFormat::Bgra8 => codes_of_row::<4, 2, 0>(row, dst),
    }
}

/// [`hue_code_of_rgb`] of every `BPP`-byte pixel of `row` (R at byte `RO`, G at 1, B at `BO`).
#[inline(always)]
fn codes_of_row<const BPP: usize, const RO: usize, const BO: usize>(row: &[u8], dst: &mut [u8]) {
    for (px, o) in row.chunks_exact(BPP).zip(dst.iter_mut()) {
        *o = hue_code_of_rgb(px[RO], px[1], px[BO]);
    }
}

/// [`hue_row`] and [`ChromaCount::add_row`] of the same row in one pass over its pixels: on a
/// sampled row (`y` a multiple of `step`) the hue loop also writes each pixel's chroma flag
/// (its `max − min` is the `d` the hue divides by) and the samples read theirs from that, instead
/// of a second pass over the row's bytes. Same codes and counts as the two calls (tested);
/// baseline and AVX2 versions, dispatched at run time.
#[multiversion::multiversion(targets("x86_64+avx2"))]
pub fn hue_row_counting(
    frame: &FrameView,
    y: usize,
    dst: &mut [u8],
    min_chroma: u8,
    step: usize,
    count: &mut ChromaCount,
) {
    hue_row_counting_portable(frame, y, dst, min_chroma, step, count)
}

/// The body of [`hue_row_counting`] (see [`hue_row_portable`]).
#[inline(always)]
fn hue_row_counting_portable(
    frame: &FrameView,
    y: usize,
    dst: &mut [u8],
    min_chroma: u8,
    step: usize,
    count: &mut ChromaCount,
) {
    let w = frame.width as usize;
    let step = step.max(1);
    let bpp = frame.format.bytes_per_pixel();
    let start = y.saturating_mul(frame.stride_bytes);
    if !y.is_multiple_of(step) || frame.format == PixelFormat::Gray8 {
        // No samples on this row.
        hue_row_portable(frame, y, dst);
        return;
    }
    let row = frame.data.get(start..start.saturating_add(w * bpp));
    let (Some(row), true) = (row, dst.len() >= w) else {
        // A row outside the data or a short `dst` (whose untouched tail the samples may not
        // read): the two calls.
        hue_row_portable(frame, y, dst);
        count.add_row(frame, y, min_chroma, step);
        return;
    };
    match frame.format {
        PixelFormat::Gray8 => {}
        PixelFormat::Rgb8 => codes_and_samples::<3, 0, 2>(row, dst, min_chroma, step, count),
        PixelFormat::Bgr8 => codes_and_samples::<3, 2, 0>(row, dst, min_chroma, step, count),
        PixelFormat::Rgba8 => codes_and_samples::<4, 0, 2>(row, dst, min_chroma, step, count),
        PixelFormat::Bgra8 => codes_and_samples::<4, 2, 0>(row, dst, min_chroma, step, count),
    }
}

/// [`codes_of_row`] of a whole row (`dst.len() >= row.len() / BPP`) that also counts the chroma
/// samples at pixels 0, `step`, 2·`step`... (those of [`ChromaCount::add_samples`]), block by
/// block through a small flag buffer.
#[inline(always)]
fn codes_and_samples<const BPP: usize, const RO: usize, const BO: usize>(
    row: &[u8],
    dst: &mut [u8],
    min_chroma: u8,
    step: usize,
    count: &mut ChromaCount,
) {
    const BLOCK: usize = 256;
    let mut flags = [0u8; BLOCK];
    let min_chroma = i16::from(min_chroma);
    // The first sample of the current block, counted from the block's start.
    let mut first = 0;
    let (mut sampled, mut chromatic) = (0u64, 0u64);
    for (pixels, out) in row.chunks(BLOCK * BPP).zip(dst.chunks_mut(BLOCK)) {
        for ((px, o), f) in pixels.chunks_exact(BPP).zip(out.iter_mut()).zip(&mut flags) {
            let (code, chroma) = hue_code_and_chroma(px[RO], px[1], px[BO]);
            *o = code;
            *f = u8::from(chroma >= min_chroma);
        }
        let m = pixels.len() / BPP;
        if first < m {
            let samples = &flags[first..m];
            let n = samples.len().div_ceil(step);
            sampled += n as u64;
            chromatic += if step == 4 {
                // The pipeline's step: every 4th byte, a loop the compiler vectorises.
                let whole = samples.chunks_exact(4);
                let tail = whole.remainder().first().copied().unwrap_or(0);
                whole.map(|c| u32::from(c[0])).sum::<u32>() + u32::from(tail)
            } else {
                samples
                    .iter()
                    .step_by(step)
                    .map(|&f| u32::from(f))
                    .sum::<u32>()
            } as u64;
            first += n * step;
        }
        first -= m;
    }
    count.sampled += sampled;
    count.chromatic += chromatic;
}

/// Share of pixels, sampled every `step` rows and columns, whose chroma `max(R,G,B) − min(R,G,B)`
/// is at least `min_chroma`: hue means nothing on grey, white or black pixels, so a frame with
/// almost none (blinded by the sun, lens covered, night) has no track to find whatever Otsu
/// splits. 1.0 for frames without colour (gray formats: their hue is constant anyway, which
/// the pipeline reports as a uniform image) and for an empty sample.
pub fn chromatic_fraction(frame: &FrameView, min_chroma: u8, step: usize) -> f64 {
    let mut count = ChromaCount::default();
    for y in 0..frame.height as usize {
        count.add_row(frame, y, min_chroma, step);
    }
    count.fraction()
}

/// The counts behind [`chromatic_fraction`], fed one row at a time so that a caller that visits
/// every row anyway (the pipeline's hue pass) can add each while it is in cache.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ChromaCount {
    /// Pixels sampled so far.
    pub sampled: u64,
    /// Of those, pixels with chroma ≥ `min_chroma`.
    pub chromatic: u64,
}

impl ChromaCount {
    /// Adds the samples of row `y` of `frame` (if `y` is a multiple of `step`; gray frames and
    /// rows outside the data add nothing).
    pub fn add_row(&mut self, frame: &FrameView, y: usize, min_chroma: u8, step: usize) {
        let step = step.max(1);
        if !y.is_multiple_of(step) {
            return;
        }
        match frame.format {
            PixelFormat::Gray8 => {}
            // max − min does not depend on the channel order.
            PixelFormat::Rgb8 | PixelFormat::Bgr8 => {
                self.add_samples::<3>(frame, y, min_chroma, step)
            }
            PixelFormat::Rgba8 | PixelFormat::Bgra8 => {
                self.add_samples::<4>(frame, y, min_chroma, step)
            }
        }
    }

    /// `chromatic / sampled`, 1.0 for an empty sample.
    pub fn fraction(&self) -> f64 {
        if self.sampled == 0 {
            1.0
        } else {
            self.chromatic as f64 / self.sampled as f64
        }
    }

    /// Samples of row `y` for `BPP`-byte pixels with the colour in the first three bytes. The
    /// chroma test runs at every byte position of the row (max − min of bytes p, p + 1, p + 2: a
    /// plain vectorised loop over three shifted slices), and the samples, at p = x·BPP, read their
    /// flag from that: cheaper than picking out every `step`-th pixel (a scalar gather, ≈25
    /// instructions per sample).
    fn add_samples<const BPP: usize>(
        &mut self,
        frame: &FrameView,
        y: usize,
        min_chroma: u8,
        step: usize,
    ) {
        const BLOCK: usize = 512;
        let w = frame.width as usize;
        let start = y.saturating_mul(frame.stride_bytes);
        let Some(row) = frame.data.get(start..start.saturating_add(w * BPP)) else {
            return;
        };
        let mut flags = [0u8; BLOCK];
        // Positions 0..len − 2 have all three bytes; the last sample is at (w − 1)·BPP < that.
        let len = row.len().saturating_sub(2);
        let mut next = 0;
        let mut p0 = 0;
        while p0 < len {
            let m = (len - p0).min(BLOCK);
            let (a, b, c) = (&row[p0..p0 + m], &row[p0 + 1..p0 + m + 1], &row[p0 + 2..]);
            chroma_flags(a, b, c, min_chroma, &mut flags[..m]);
            while next < p0 + m {
                self.chromatic += u64::from(flags[next - p0]);
                self.sampled += 1;
                next += step * BPP;
            }
            p0 += m;
        }
    }
}

/// `flags[p] = (max − min of a[p], b[p], c[p]) ≥ min_chroma` over the shortest of the slices;
/// baseline and AVX2 versions, dispatched at run time.
#[multiversion::multiversion(targets("x86_64+avx2"))]
fn chroma_flags(a: &[u8], b: &[u8], c: &[u8], min_chroma: u8, flags: &mut [u8]) {
    chroma_flags_portable(a, b, c, min_chroma, flags)
}

/// The body of [`chroma_flags`] (see [`hue_row_portable`]).
#[inline(always)]
fn chroma_flags_portable(a: &[u8], b: &[u8], c: &[u8], min_chroma: u8, flags: &mut [u8]) {
    for (((f, &a), &b), &c) in flags.iter_mut().zip(a).zip(b).zip(c) {
        let chroma = a.max(b).max(c) - a.min(b).min(c);
        *f = u8::from(chroma >= min_chroma);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn primary_and_secondary_colours() {
        assert_eq!(hue_of_rgb(255, 0, 0), 0.0);
        assert!((hue_of_rgb(255, 255, 0) - 1.0 / 6.0).abs() < 1e-15);
        assert!((hue_of_rgb(0, 255, 0) - 1.0 / 3.0).abs() < 1e-15);
        assert!((hue_of_rgb(0, 0, 255) - 2.0 / 3.0).abs() < 1e-15);
        assert!((hue_of_rgb(255, 0, 255) - 5.0 / 6.0).abs() < 1e-15);
        assert_eq!(hue_of_rgb(77, 77, 77), 0.0);
        // Hand value: (200, 100, 50): max r, delta 150, h6 = (100-50)/150 = 1/3, H = 1/18.
        assert!((hue_of_rgb(200, 100, 50) - 1.0 / 18.0).abs() < 1e-15);
        // Just below red on the magenta side wraps to just under 1.
        assert!(hue_of_rgb(255, 0, 1) > 0.99);
        assert_eq!(hue_code_of_rgb(200, 100, 50), 14); // 255/18 = 14.17
        assert_eq!(hue_code_of_rgb(0, 0, 255), 170);
        assert_eq!(hue_code_of_rgb(255, 0, 1), 255);
    }

    /// Independent exact reference: the sector from which channel is the largest (MATLAB: r
    /// wins ties, then g), N = 6·d·H in 64-bit integers, and `round(255 N / 6d)` halves up as
    /// `floor((510 N + 6d) / 12d)` by integer division.
    fn code_by_integer_division(r: u8, g: u8, b: u8) -> u8 {
        let c = [i64::from(r), i64::from(g), i64::from(b)];
        let top = (0..3).fold(0, |k, i| if c[i] > c[k] { i } else { k });
        let d = c[top] - c.iter().copied().min().unwrap_or(0);
        if d == 0 {
            return 0;
        }
        // Sector start 0, 2d, 4d for r, g, b on top, plus the signed difference of the others.
        let offset = 2 * d * top as i64 + c[(top + 1) % 3] - c[(top + 2) % 3];
        let n = offset.rem_euclid(6 * d);
        ((510 * n + 6 * d) / (12 * d)) as u8
    }

    #[test]
    fn row_code_is_exact_for_all_2_pow_24_colours() {
        // The shipped path (`hue_row`, vectorised) over every colour, 65536 per row: equal to
        // exact integer division everywhere, and within half a code of the f64 reference
        // (equal to its rounding where 255·H is not within 1e-9 of a half).
        let mut rgb = vec![0u8; 65536 * 3];
        let mut out = vec![0u8; 65536];
        for r in 0..=255u8 {
            for (i, px) in rgb.chunks_exact_mut(3).enumerate() {
                px.copy_from_slice(&[r, (i >> 8) as u8, i as u8]);
            }
            let frame = FrameView {
                stamp_us: 0,
                width: 65536,
                height: 1,
                stride_bytes: 65536 * 3,
                format: PixelFormat::Rgb8,
                data: &rgb,
            };
            hue_row(&frame, 0, &mut out);
            // The baseline build of the same code (the dispatched one is AVX2 on AVX2 CPUs).
            let mut portable = vec![0u8; 65536];
            hue_row_portable(&frame, 0, &mut portable);
            assert_eq!(out, portable, "r = {r}");
            for (i, &code) in out.iter().enumerate() {
                let (g, b) = ((i >> 8) as u8, i as u8);
                assert_eq!(code, code_by_integer_division(r, g, b), "{r},{g},{b}");
                let reference = 255.0 * hue_of_rgb(r, g, b);
                assert!(
                    (f64::from(code) - reference).abs() <= 0.5 + 1e-9,
                    "{r},{g},{b}"
                );
                if (reference - reference.floor() - 0.5).abs() > 1e-9 {
                    assert_eq!(f64::from(code), reference.round(), "{r},{g},{b}");
                }
            }
        }
        // The scalar entry point agrees with the row.
        for (r, g, b) in [
            (200, 100, 50),
            (0, 0, 255),
            (255, 0, 1),
            (9, 9, 9),
            (3, 250, 251),
        ] {
            assert_eq!(hue_code_of_rgb(r, g, b), code_by_integer_division(r, g, b));
        }
    }

    /// Both builds of the chroma flags equal the definition on every byte triple class.
    #[test]
    fn chroma_flags_builds_agree_with_the_definition() {
        let mut state = 0x1234_5678_u32;
        let mut bytes = |n: usize| -> Vec<u8> {
            (0..n)
                .map(|_| {
                    state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                    (state >> 24) as u8
                })
                .collect()
        };
        for n in [0usize, 1, 15, 16, 17, 31, 33, 512, 1001] {
            let (a, b, c) = (bytes(n), bytes(n), bytes(n));
            for min_chroma in [0u8, 1, 24, 200, 255] {
                let want: Vec<u8> = (0..n)
                    .map(|i| {
                        let (x, y, z) = (a[i], b[i], c[i]);
                        u8::from(x.max(y).max(z) - x.min(y).min(z) >= min_chroma)
                    })
                    .collect();
                let (mut f1, mut f2) = (vec![9u8; n], vec![9u8; n]);
                chroma_flags(&a, &b, &c, min_chroma, &mut f1);
                chroma_flags_portable(&a, &b, &c, min_chroma, &mut f2);
                assert_eq!(f1, want, "n = {n}, min = {min_chroma}");
                assert_eq!(f2, want, "n = {n}, min = {min_chroma}");
            }
        }
    }

    /// `n` bytes `map(x)` of a xorshift sequence from `seed`.
    fn xorshift_bytes(n: usize, seed: u64, map: impl Fn(u64) -> u8) -> Vec<u8> {
        let mut x = seed;
        (0..n)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                map(x)
            })
            .collect()
    }

    /// Frames over `data` in every colour layout (and gray with `gray`) for each `(w, h, pad)`:
    /// rows `w·bpp + pad` bytes apart, the last row without its padding.
    fn every_layout<'a>(
        data: &'a [u8],
        sizes: &[(usize, usize, usize)],
        gray: bool,
    ) -> Vec<FrameView<'a>> {
        let formats = [
            PixelFormat::Gray8,
            PixelFormat::Rgb8,
            PixelFormat::Bgr8,
            PixelFormat::Rgba8,
            PixelFormat::Bgra8,
        ];
        let mut out = Vec::new();
        for &format in &formats[usize::from(!gray)..] {
            let bpp = format.bytes_per_pixel();
            for &(w, h, pad) in sizes {
                let stride = w * bpp + pad;
                out.push(FrameView {
                    stamp_us: 0,
                    width: w as u32,
                    height: h as u32,
                    stride_bytes: stride,
                    format,
                    data: &data[..stride * (h - 1) + w * bpp],
                });
            }
        }
        out
    }

    type CountingRow = fn(&FrameView, usize, &mut [u8], u8, usize, &mut ChromaCount);

    /// The fused hue + chroma row against the two separate calls, both builds, every layout.
    #[test]
    fn hue_row_counting_equals_hue_row_and_add_row() {
        // Mostly low-chroma pixels so that both flag values occur.
        let data = xorshift_bytes(40_000, 0x9e37_79b9_7f4a_7c15, |x| {
            if x.is_multiple_of(3) {
                x as u8
            } else {
                100 + (x as u8 % 40)
            }
        });
        let sizes = [
            (23, 7, 0),
            (1, 3, 2),
            (256, 2, 0),
            (257, 3, 5),
            (640, 4, 0),
            (700, 2, 1),
        ];
        for f in every_layout(&data, &sizes, true) {
            let (w, h, format) = (f.width as usize, f.height as usize, f.format);
            for step in [0usize, 1, 3, 4, 300] {
                for min_chroma in [0u8, 24, 200, 255] {
                    for y in 0..h + 1 {
                        // y = h is outside the data; a short dst takes the two calls.
                        for dst_len in [w, w.saturating_sub(1)] {
                            let (mut want, mut want_count) =
                                (vec![7u8; dst_len], ChromaCount::default());
                            hue_row(&f, y, &mut want);
                            want_count.add_row(&f, y, min_chroma, step);
                            let builds: [CountingRow; 2] =
                                [hue_row_counting, hue_row_counting_portable];
                            for build in builds {
                                let (mut got, mut count) =
                                    (vec![7u8; dst_len], ChromaCount::default());
                                build(&f, y, &mut got, min_chroma, step, &mut count);
                                assert_eq!(
                                    (&got, count),
                                    (&want, want_count),
                                    "{format:?} {w}x{h} y {y} step {step} min {min_chroma} dst {dst_len}"
                                );
                            }
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn plane_handles_formats_and_strides() {
        // 2x2 with a padded stride of 8: red, green / blue, gray.
        let mut rgb = vec![9u8; 16];
        rgb[0..6].copy_from_slice(&[255, 0, 0, 0, 255, 0]);
        rgb[8..14].copy_from_slice(&[0, 0, 255, 10, 10, 10]);
        let f = |format, stride, data: &'static [u8]| FrameView {
            stamp_us: 0,
            width: 2,
            height: 2,
            stride_bytes: stride,
            format,
            data,
        };
        let rgb: &'static [u8] = rgb.leak();
        let mut out = Vec::new();
        hue_plane(&f(PixelFormat::Rgb8, 8, rgb), &mut out).unwrap();
        assert_eq!(out, vec![0, 85, 170, 0]);
        hue_plane(&f(PixelFormat::Bgr8, 8, rgb), &mut out).unwrap();
        assert_eq!(out, vec![170, 85, 0, 0]);
        hue_plane(&f(PixelFormat::Gray8, 8, rgb), &mut out).unwrap();
        assert_eq!(out, vec![0; 4]);
        assert!(hue_plane(&f(PixelFormat::Rgb8, 8, &rgb[..13]), &mut out).is_err());
        assert!(hue_plane(&f(PixelFormat::Rgba8, 7, rgb), &mut out).is_err());
    }

    #[test]
    fn chromatic_fraction_tells_a_washed_out_frame_from_a_coloured_one() {
        use crate::vision::frame::PixelFormat;
        let (w, h) = (8usize, 4usize);
        // Left half blue (chroma 160), right half near-white (chroma 6).
        let data: Vec<u8> = (0..w * h)
            .flat_map(|i| {
                if i % w < w / 2 {
                    [40, 90, 200]
                } else {
                    [250, 255, 249]
                }
            })
            .collect();
        let f = FrameView {
            width: w as u32,
            height: h as u32,
            stride_bytes: w * 3,
            format: PixelFormat::Rgb8,
            stamp_us: 0,
            data: &data,
        };
        assert_eq!(chromatic_fraction(&f, 24, 1), 0.5);
        assert_eq!(chromatic_fraction(&f, 200, 1), 0.0);
        assert_eq!(chromatic_fraction(&f, 0, 2), 1.0);
    }

    #[test]
    fn chromatic_fraction_matches_a_direct_count_on_every_layout() {
        let data = xorshift_bytes(4000, 0x2545_f491_4f6c_dd1d, |x| x as u8);
        let sizes = [(23, 17, 0), (5, 9, 3), (1, 1, 0), (300, 3, 1)];
        for f in every_layout(&data, &sizes, false) {
            let (w, h) = (f.width as usize, f.height as usize);
            let (bpp, stride) = (f.format.bytes_per_pixel(), f.stride_bytes);
            for step in 1..=5 {
                for min_chroma in [0u8, 40, 128, 255] {
                    let (mut n, mut c) = (0u32, 0u32);
                    for y in (0..h).step_by(step) {
                        for xx in (0..w).step_by(step) {
                            let p = &data[y * stride + xx * bpp..][..3];
                            let hi = p.iter().max().unwrap();
                            let lo = p.iter().min().unwrap();
                            n += 1;
                            c += u32::from(hi - lo >= min_chroma);
                        }
                    }
                    let want = f64::from(c) / f64::from(n);
                    assert_eq!(chromatic_fraction(&f, min_chroma, step), want);
                }
            }
        }
    }
}
