//! Rectangular mean filter (Eq. 23): g(x, y) = (1/M) Σ_{S} f over a square `win`×`win` window,
//! border replicate, on the 8-bit hue codes, result rounded half up to 8 bits.
//!
//! Departure from the paper: the paper (MATLAB `imfilter`) pads with zeros by default, which pulls
//! the hue towards red (0) along the frame border; the issue asks for replicate, which does not.
//! Cost is O(1) per pixel whatever the window: running column sums, then a running row sum.
//!
//! Change (speed, same result), 2026-12-13: windows up to [`U16_MAX_WIN`] (the auto window is 3
//! at 640×480, 9 at 1600×1300) now keep the column sums in `u16`, sum the `win` shifted column
//! rows directly and divide by multiply-high ([`DivU16`]), all loops the compiler turns into
//! 8-lane SSE2 code; before, the sums were `u32` and the division a table lookup per pixel
//! (≈15 instructions per pixel at window 3; now ≈3). The rounding is unchanged (half up), checked
//! against integer division for every sum in the tests.

/// Reusable scratch of [`mean_filter`].
#[derive(Debug, Clone, Default)]
pub struct MeanScratch {
    col: Vec<u32>,
    padded: Vec<u32>,
    /// `lut[s] = round(s / area)` for window sums `s`, rebuilt when the window changes.
    lut: Vec<u8>,
    lut_area: u64,
    sums: Vec<u32>,
    col16: Vec<u16>,
    padded16: Vec<u16>,
    sums16: Vec<u16>,
    /// The division constants of the last `u16`-path window, `(win, div)`.
    div16: Option<(usize, Option<DivU16>)>,
}

/// Largest window whose sums fit `u16` (255·15² + 112 < 2^16), the fast path.
pub const U16_MAX_WIN: usize = 15;

/// `round(s / area)` (halves up) for window sums `s <= 255·area` in `u16` lanes:
/// `floor((s + (area − 1)/2) / area)` as `((x · magic) >> 16) >> shift`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct DivU16 {
    bias: u16,
    magic: u16,
    shift: u32,
}

impl DivU16 {
    /// The constants for an odd `area <= 225`, checked exhaustively over every sum; `None` if
    /// no 16-bit multiplier is exact (area 1, which needs none: window 1 takes the general path;
    /// every odd window from 3 to 15 has one, see tests).
    fn new(area: u32) -> Option<DivU16> {
        let bias = (area - 1) / 2;
        let max_x = 255 * area + bias;
        (0..16u32).find_map(|shift| {
            let magic = (1u64 << (16 + shift)).div_ceil(u64::from(area));
            let magic = u16::try_from(magic).ok()?;
            let d = DivU16 {
                bias: bias as u16,
                magic,
                shift,
            };
            (0..=max_x)
                .all(|x| d.div_biased(x as u16) == x / area)
                .then_some(d)
        })
    }

    /// The window-3 constants (area 9), as [`DivU16::new`] finds them (see tests); a constant
    /// lets the compiler drop the shift.
    const AREA_9: DivU16 = DivU16 {
        bias: 4,
        magic: 7282,
        shift: 0,
    };

    #[inline(always)]
    fn div_biased(self, x: u16) -> u32 {
        // The shift on the 16-bit high half keeps the whole loop in 16-bit lanes.
        u32::from((((u32::from(x) * u32::from(self.magic)) >> 16) as u16) >> self.shift)
    }

    #[inline(always)]
    fn round(self, s: u16) -> u8 {
        self.div_biased(s + self.bias) as u8
    }
}

/// Largest window whose division table is built (255·63² + 1 entries = 1 MB); larger windows
/// divide by multiply-shift instead.
const LUT_MAX_WIN: usize = 63;

/// `floor(x / d)` by multiply-shift, exact for `x < 512·d` and `d <= 2·255²` (the range the
/// mean filter uses; see tests). `magic = ceil(2^48 / d)`.
#[inline(always)]
fn div_magic(x: u32, magic: u64) -> u32 {
    ((u64::from(x) * magic) >> 48) as u32
}

/// Rows of the image being filtered, handed out on demand.
trait RowSource {
    fn row(&mut self, y: usize) -> &[u8];
    /// Rows `a` and `b` at once (both produced first).
    fn rows2(&mut self, a: usize, b: usize) -> (&[u8], &[u8]);
}

struct Full<'a> {
    src: &'a [u8],
    w: usize,
}

impl RowSource for Full<'_> {
    fn row(&mut self, y: usize) -> &[u8] {
        &self.src[y * self.w..(y + 1) * self.w]
    }
    fn rows2(&mut self, a: usize, b: usize) -> (&[u8], &[u8]) {
        let w = self.w;
        (&self.src[a * w..(a + 1) * w], &self.src[b * w..(b + 1) * w])
    }
}

/// Produces rows of `buf` with `fill` the first time they are asked for (rows are asked for in
/// increasing order of their last index), so a producing stage runs just ahead of the filter and
/// its rows are read back while still in cache.
struct Streaming<'a, F: FnMut(usize, &mut [u8])> {
    buf: &'a mut [u8],
    w: usize,
    produced: usize,
    fill: F,
}

impl<F: FnMut(usize, &mut [u8])> RowSource for Streaming<'_, F> {
    fn row(&mut self, y: usize) -> &[u8] {
        while self.produced <= y {
            let p = self.produced;
            (self.fill)(p, &mut self.buf[p * self.w..(p + 1) * self.w]);
            self.produced += 1;
        }
        &self.buf[y * self.w..(y + 1) * self.w]
    }
    fn rows2(&mut self, a: usize, b: usize) -> (&[u8], &[u8]) {
        self.row(a.max(b));
        let w = self.w;
        (&self.buf[a * w..(a + 1) * w], &self.buf[b * w..(b + 1) * w])
    }
}

/// Eq. (23): the mean of `src` (packed `w`×`h`) over a `win`×`win` window (odd), border
/// replicate, into `dst` (resized to `w·h`). `win = 1` copies. Nothing is read outside `src`;
/// a `src` shorter than `w·h` leaves `dst` empty.
pub fn mean_filter(
    src: &[u8],
    w: usize,
    h: usize,
    win: usize,
    dst: &mut Vec<u8>,
    scratch: &mut MeanScratch,
) {
    if src.len() < w * h || w == 0 || h == 0 {
        dst.clear();
        return;
    }
    mean_core(&mut Full { src, w }, w, h, win, dst, scratch, &mut |_| {});
}

/// [`mean_filter`] of the image that `fill(y, row)` writes row by row into `src` (resized to
/// `w·h`): each row is produced just before the filter first needs it. The result equals filling
/// all of `src` first and then calling [`mean_filter`]; the gain is that the rows are still in
/// cache when the filter reads them. Likewise `filtered(row)` is called with each output row, in
/// order, as soon as it is complete (the pipeline builds Otsu's histogram there).
#[allow(clippy::too_many_arguments)]
pub fn mean_filter_streaming(
    src: &mut Vec<u8>,
    w: usize,
    h: usize,
    win: usize,
    dst: &mut Vec<u8>,
    scratch: &mut MeanScratch,
    fill: impl FnMut(usize, &mut [u8]),
    mut filtered: impl FnMut(&[u8]),
) {
    src.resize(w * h, 0);
    if w == 0 || h == 0 {
        dst.clear();
        return;
    }
    let mut source = Streaming {
        buf: &mut src[..],
        w,
        produced: 0,
        fill,
    };
    mean_core(&mut source, w, h, win, dst, scratch, &mut filtered);
    // Rows the window never reached (only when h == 1 and so on) are produced too.
    source.row(h - 1);
}

/// Column sums of the window around row 0 (rows −r..=r, clamped: replicate) into `col`, and
/// `padded` reset to `w + 2r` zeros.
fn init_columns<S: RowSource, T: Copy + Default + From<u8> + std::ops::AddAssign>(
    src: &mut S,
    w: usize,
    h: usize,
    r: usize,
    col: &mut Vec<T>,
    padded: &mut Vec<T>,
) {
    padded.clear();
    padded.resize(w + 2 * r, T::default());
    col.clear();
    col.resize(w, T::default());
    for dy in -(r as isize)..=(r as isize) {
        for (c, &p) in col
            .iter_mut()
            .zip(src.row(dy.clamp(0, h as isize - 1) as usize))
        {
            *c += T::from(p);
        }
    }
}

fn mean_core<S: RowSource, K: FnMut(&[u8])>(
    src: &mut S,
    w: usize,
    h: usize,
    win: usize,
    dst: &mut Vec<u8>,
    scratch: &mut MeanScratch,
    sink: &mut K,
) {
    let n = w * h;
    dst.resize(n, 0);
    let win = win.max(1) | 1;
    let div = match scratch.div16 {
        Some((w16, d)) if w16 == win => d,
        _ if win <= U16_MAX_WIN => {
            let d = DivU16::new((win * win) as u32);
            scratch.div16 = Some((win, d));
            d
        }
        _ => None,
    };
    if let Some(div) = div {
        mean_core_u16(src, w, h, win, div, dst, scratch, sink);
        return;
    }
    let r = win / 2;
    let area = (win * win) as u64;
    let magic = (1u64 << 48).div_ceil(2 * area);
    let half = area as u32;
    let use_lut = win <= LUT_MAX_WIN;
    if use_lut && scratch.lut_area != area {
        scratch.lut.clear();
        scratch
            .lut
            .extend((0..=255 * area).map(|s| div_magic((2 * s + area) as u32, magic) as u8));
        scratch.lut_area = area;
    }
    let (col, padded) = (&mut scratch.col, &mut scratch.padded);
    init_columns(src, w, h, r, col, padded);
    let clamp = |y: isize| y.clamp(0, h as isize - 1) as usize;
    for y in 0..h {
        if y > 0 {
            for (c, &a) in col.iter_mut().zip(src.row(clamp(y as isize + r as isize))) {
                *c += u32::from(a);
            }
            for (c, &s) in col
                .iter_mut()
                .zip(src.row(clamp(y as isize - r as isize - 1)))
            {
                *c -= u32::from(s);
            }
        }
        padded[..r].fill(col[0]);
        padded[r..r + w].copy_from_slice(col);
        padded[r + w..].fill(col[w - 1]);
        let out = &mut dst[y * w..(y + 1) * w];
        if use_lut && win <= 5 {
            // Small windows: direct sums, no serial running sum (the compiler vectorises them).
            let lut = &scratch.lut[..];
            let sums = &mut scratch.sums;
            sums.clear();
            sums.extend_from_slice(&padded[..w]);
            for k in 1..win {
                for (s, &p) in sums.iter_mut().zip(&padded[k..k + w]) {
                    *s += p;
                }
            }
            for (o, &s) in out.iter_mut().zip(sums.iter()) {
                *o = lut[s as usize];
            }
        } else if use_lut {
            let lut = &scratch.lut[..];
            let mut acc: u32 = padded[..win].iter().sum();
            out[0] = lut[acc as usize];
            for (x, o) in out.iter_mut().enumerate().skip(1) {
                acc = acc + padded[x + win - 1] - padded[x - 1];
                *o = lut[acc as usize];
            }
        } else {
            let mut acc: u32 = padded[..win].iter().sum();
            out[0] = div_magic(2 * acc + half, magic) as u8;
            for (x, o) in out.iter_mut().enumerate().skip(1) {
                acc = acc + padded[x + win - 1] - padded[x - 1];
                *o = div_magic(2 * acc + half, magic) as u8;
            }
        }
        sink(out);
    }
}

/// The `u16` fast path of [`mean_core`] (`win <= U16_MAX_WIN`): running column sums over
/// `win` rows (border rows replicated), the row padded by replication, `win` shifted adds, one
/// multiply-high division. Every loop runs on whole `u16` slices so the compiler vectorises it;
/// compiled for the baseline and for AVX2 (16 lanes of `u16`), dispatched at run time, with the
/// same integer results (see [`super::hue::hue_row`]).
#[allow(clippy::too_many_arguments)]
#[multiversion::multiversion(targets("x86_64+avx2"))]
fn mean_core_u16<S: RowSource, K: FnMut(&[u8])>(
    src: &mut S,
    w: usize,
    h: usize,
    win: usize,
    div: DivU16,
    dst: &mut [u8],
    scratch: &mut MeanScratch,
    sink: &mut K,
) {
    mean_core_u16_portable(src, w, h, win, div, dst, scratch, sink)
}

/// The body of [`mean_core_u16`], inlined into each of its versions; called directly it is the
/// baseline build (the tests run both).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn mean_core_u16_portable<S: RowSource, K: FnMut(&[u8])>(
    src: &mut S,
    w: usize,
    h: usize,
    win: usize,
    div: DivU16,
    dst: &mut [u8],
    scratch: &mut MeanScratch,
    sink: &mut K,
) {
    let r = win / 2;
    let (col, padded) = (&mut scratch.col16, &mut scratch.padded16);
    init_columns(src, w, h, r, col, padded);
    let clamp = |y: isize| y.clamp(0, h as isize - 1) as usize;
    let sums = &mut scratch.sums16;
    sums.clear();
    sums.resize(w, 0);
    for y in 0..h {
        if y > 0 {
            // Slide the window down one row: add the row entering, remove the one leaving.
            let (add, sub) = src.rows2(
                clamp(y as isize + r as isize),
                clamp(y as isize - r as isize - 1),
            );
            for ((c, &a), &s) in col.iter_mut().zip(add).zip(sub) {
                *c = *c + u16::from(a) - u16::from(s);
            }
        }
        let out = &mut dst[y * w..(y + 1) * w];
        if win == 3 {
            mean_row_3(col, out);
        } else {
            padded[..r].fill(col[0]);
            padded[r..r + w].copy_from_slice(col);
            padded[r + w..].fill(col[w - 1]);
            sums.copy_from_slice(&padded[..w]);
            for k in 1..win {
                for (s, &p) in sums.iter_mut().zip(&padded[k..k + w]) {
                    *s += p;
                }
            }
            for (o, &s) in out.iter_mut().zip(sums.iter()) {
                *o = div.round(s);
            }
        }
        sink(out);
    }
}

/// One output row of the 3×3 mean from its column sums: `c[x − 1] + c[x] + c[x + 1]`
/// (replicated at the ends) divided in the same loop, no padded copy. Inlined into each
/// version of [`mean_core_u16`].
#[inline(always)]
fn mean_row_3(col: &[u16], out: &mut [u8]) {
    let div = DivU16::AREA_9;
    let w = col.len();
    if w < 2 {
        if let (Some(o), Some(&c)) = (out.first_mut(), col.first()) {
            *o = div.round(3 * c);
        }
        return;
    }
    out[0] = div.round(2 * col[0] + col[1]);
    out[w - 1] = div.round(col[w - 2] + 2 * col[w - 1]);
    let n = w - 2;
    let (left, mid, right) = (&col[..n], &col[1..n + 1], &col[2..n + 2]);
    for (((o, &a), &b), &c) in out[1..n + 1].iter_mut().zip(left).zip(mid).zip(right) {
        *o = div.round(a + b + c);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(src: &[u8], w: usize, h: usize, win: usize) -> Vec<u8> {
        let r = (win / 2) as isize;
        let mut out = vec![0; w * h];
        for y in 0..h as isize {
            for x in 0..w as isize {
                let mut s = 0u64;
                for dy in -r..=r {
                    for dx in -r..=r {
                        let yy = (y + dy).clamp(0, h as isize - 1) as usize;
                        let xx = (x + dx).clamp(0, w as isize - 1) as usize;
                        s += u64::from(src[yy * w + xx]);
                    }
                }
                let a = (win * win) as u64;
                out[y as usize * w + x as usize] = ((2 * s + a) / (2 * a)) as u8;
            }
        }
        out
    }

    #[test]
    fn division_by_multiply_is_exact_over_the_used_range() {
        for win in (1..=255usize).step_by(2) {
            let area = (win * win) as u64;
            let magic = (1u64 << 48).div_ceil(2 * area);
            let max_sum = 255 * area;
            let step = (max_sum / 4000).max(1);
            let mut s = 0;
            while s <= max_sum {
                let x = (2 * s + area) as u32;
                assert_eq!(u64::from(div_magic(x, magic)), (2 * s + area) / (2 * area));
                s += step;
            }
            let x = (2 * max_sum + area) as u32;
            assert_eq!(u64::from(div_magic(x, magic)), 255);
        }
    }

    #[test]
    fn u16_division_is_exact_for_every_fast_window() {
        assert!(DivU16::new(1).is_none());
        assert_eq!(DivU16::new(9), Some(DivU16::AREA_9));
        for win in (3..=U16_MAX_WIN as u32).step_by(2) {
            let area = win * win;
            let d = DivU16::new(area).expect("a 16-bit multiplier exists");
            for s in 0..=255 * area {
                assert_eq!(
                    u32::from(d.round(s as u16)),
                    (2 * s + area) / (2 * area),
                    "win {win} s {s}"
                );
            }
        }
    }

    #[test]
    fn hand_value_3x3() {
        // 3x3 with a single 9 in the middle: every output of the 3x3 mean sees it once
        // (replicate keeps the corners' windows inside), 9/9 = 1.
        let src = [0, 0, 0, 0, 9, 0, 0, 0, 0];
        let mut dst = Vec::new();
        mean_filter(&src, 3, 3, 3, &mut dst, &mut MeanScratch::default());
        assert_eq!(dst, vec![1; 9]);
        // Replicate: a 1x1 image stays itself for any window.
        mean_filter(&[200], 1, 1, 31, &mut dst, &mut MeanScratch::default());
        assert_eq!(dst, vec![200]);
        // Rounding half up: mean of [1, 2] (window 3 on a 2x1 row: 1,1,2 and 1,2,2) -> 4/3, 5/3.
        mean_filter(&[1, 2], 2, 1, 3, &mut dst, &mut MeanScratch::default());
        assert_eq!(dst, vec![1, 2]);
    }

    #[test]
    fn matches_naive_on_odd_sizes() {
        let mut scratch = MeanScratch::default();
        let mut dst = Vec::new();
        for &(w, h, win) in &[
            (7, 5, 3),
            (13, 1, 5),
            (1, 9, 7),
            (17, 11, 9),
            (5, 4, 11),
            (9, 70, 65),
            (70, 9, 15),
            (33, 20, 13),
            (40, 30, 17),
            (64, 3, 1),
            (1, 4, 3),
            (2, 5, 3),
            (3, 1, 3),
            (67, 13, 3),
        ] {
            let src: Vec<u8> = (0..w * h).map(|i| ((i * 37 + i / 3) % 256) as u8).collect();
            mean_filter(&src, w, h, win, &mut dst, &mut scratch);
            assert_eq!(dst, naive(&src, w, h, win), "{w}x{h} win {win}");
            // The baseline build of the u16 path (the dispatched one is AVX2 on AVX2 CPUs).
            if let Some(div) = (win <= U16_MAX_WIN)
                .then(|| DivU16::new((win * win) as u32))
                .flatten()
            {
                let mut out = vec![0u8; w * h];
                let mut full = Full { src: &src, w };
                mean_core_u16_portable(
                    &mut full,
                    w,
                    h,
                    win,
                    div,
                    &mut out,
                    &mut scratch,
                    &mut |_| {},
                );
                assert_eq!(out, dst, "baseline u16 build {w}x{h} win {win}");
            }
            let (mut filled, mut dst2) = (Vec::new(), Vec::new());
            let mut rows_out = Vec::new();
            mean_filter_streaming(
                &mut filled,
                w,
                h,
                win,
                &mut dst2,
                &mut scratch,
                |y, row| row.copy_from_slice(&src[y * w..(y + 1) * w]),
                |row| rows_out.extend_from_slice(row),
            );
            assert_eq!(
                (&filled, &dst2, &rows_out),
                (&src, &dst, &dst),
                "streaming {w}x{h} win {win}"
            );
        }
        mean_filter(&[1, 2, 3], 2, 2, 3, &mut dst, &mut scratch);
        assert!(dst.is_empty());
    }
}
