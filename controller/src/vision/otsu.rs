//! Otsu's threshold (Eq. 24) on a 256-bin histogram, reported like MATLAB `graythresh`, and the
//! binarisation that follows it.

use super::OtsuTieRule;

/// 256-bin histogram of 8-bit values.
pub fn histogram(src: &[u8], hist: &mut [u32; 256]) {
    let mut parts = HistogramParts::default();
    parts.add(src);
    parts.finish(hist);
}

/// A 256-bin histogram built slice by slice (the pipeline adds each mean-filtered row as soon as
/// it is computed, while it is in cache). Four partial histograms break the store-to-load
/// dependency on runs of equal values; 16 values per iteration keep the loop overhead small
/// (≈2.2 instructions per value).
#[derive(Debug, Clone)]
pub struct HistogramParts {
    parts: [[u32; 256]; 4],
}

impl Default for HistogramParts {
    fn default() -> HistogramParts {
        HistogramParts {
            parts: [[0; 256]; 4],
        }
    }
}

impl HistogramParts {
    /// Counts the values of `src`.
    pub fn add(&mut self, src: &[u8]) {
        let parts = &mut self.parts;
        let mut chunks = src.chunks_exact(16);
        for c in &mut chunks {
            for q in c.chunks_exact(4) {
                parts[0][q[0] as usize] += 1;
                parts[1][q[1] as usize] += 1;
                parts[2][q[2] as usize] += 1;
                parts[3][q[3] as usize] += 1;
            }
        }
        for &v in chunks.remainder() {
            parts[0][v as usize] += 1;
        }
    }

    /// The histogram of everything added so far.
    pub fn finish(&self, hist: &mut [u32; 256]) {
        let p = &self.parts;
        for (i, h) in hist.iter_mut().enumerate() {
            *h = p[0][i] + p[1][i] + p[2][i] + p[3][i];
        }
    }
}

/// Pairs per table of [`PairHistogram`]: every `(a, b)` of two bytes.
const PAIRS: usize = 1 << 16;

/// A 256-bin histogram built slice by slice from *pairs* of adjacent values: each pair `(a, b)`
/// is one count in a 65536-bin table at `a + 256·b` (one 16-bit load and one increment per two
/// values, ≈1.1 instructions per value against [`HistogramParts`]' ≈2.2), and
/// [`PairHistogram::finish`] folds the table into the 256 bins by its row and column sums. Pairs
/// alternate between two tables so that a run of equal pairs (a flat patch of the image) does not
/// make one long chain of dependent increments. Only the square `[lo, hi]²` of the smallest and
/// largest value added can hold counts; `finish` reads and clears just that, so the tables are all
/// zeros again afterwards and nothing else is ever cleared. 512 KB, allocated once (the pipeline
/// keeps one).
#[derive(Debug, Clone)]
pub struct PairHistogram {
    /// Two tables of [`PAIRS`] counts: pairs (0, 1) of every 4 values in the first, (2, 3) in
    /// the second.
    pairs: Vec<u32>,
    /// Values left over at the end of a slice (fewer than 4).
    single: [u32; 256],
    /// Smallest and largest value added since the last `finish`, lane by lane (`lo > hi`:
    /// none); reduced to one value only by `finish`.
    range: MinMax,
}

impl Default for PairHistogram {
    fn default() -> PairHistogram {
        PairHistogram {
            pairs: vec![0; 2 * PAIRS],
            single: [0; 256],
            range: MinMax::default(),
        }
    }
}

impl PairHistogram {
    /// Counts the values of `src`.
    pub fn add(&mut self, src: &[u8]) {
        self.range.add(src);
        let Some((t0, t1)) = self.tables() else {
            return;
        };
        // The pair at byte i as one 16-bit load (built from two byte loads, the compiler
        // computes the row and column of the index apart: 5 instructions instead of 2).
        let word = |c: &[u8], i: usize| -> usize {
            let b: [u8; 2] = c[i..i + 2].try_into().unwrap_or_default();
            usize::from(u16::from_le_bytes(b))
        };
        let mut chunks = src.chunks_exact(32);
        for c in &mut chunks {
            for k in 0..8 {
                t0[word(c, 4 * k)] += 1;
                t1[word(c, 4 * k + 2)] += 1;
            }
        }
        let mut quads = chunks.remainder().chunks_exact(4);
        for q in &mut quads {
            t0[word(q, 0)] += 1;
            t1[word(q, 2)] += 1;
        }
        for &v in quads.remainder() {
            self.single[usize::from(v)] += 1;
        }
    }

    /// The two tables as fixed-size arrays (a 16-bit index needs no bounds check).
    fn tables(&mut self) -> Option<(&mut [u32; PAIRS], &mut [u32; PAIRS])> {
        let (t0, t1) = self.pairs.split_at_mut(PAIRS);
        Some((t0.try_into().ok()?, t1.try_into().ok()?))
    }

    /// The histogram of everything added since the last `finish` (or since creation); the
    /// counts are cleared.
    pub fn finish(&mut self, hist: &mut [u32; 256]) {
        *hist = self.single;
        self.single = [0; 256];
        let (lo, hi) = self.range.get();
        let (lo, hi) = (usize::from(lo), usize::from(hi));
        self.range = MinMax::default();
        let Some((t0, t1)) = self.tables() else {
            return;
        };
        fold_pairs(t0, t1, lo, hi, hist);
    }
}

/// Adds the row and column sums of the square `[lo, hi]²` of both pair tables to `hist` and
/// clears the square. Pair (a, b) sits in row b, column a: row sums count the b's, column sums
/// the a's. Baseline and AVX2 versions (8 counts per instruction), dispatched at run time.
#[multiversion::multiversion(targets("x86_64+avx2"))]
fn fold_pairs(
    t0: &mut [u32; PAIRS],
    t1: &mut [u32; PAIRS],
    lo: usize,
    hi: usize,
    hist: &mut [u32; 256],
) {
    fold_pairs_portable(t0, t1, lo, hi, hist)
}

/// The body of [`fold_pairs`], inlined into each of its versions; called directly it is the
/// baseline build (the tests run both).
#[inline(always)]
fn fold_pairs_portable(
    t0: &mut [u32; PAIRS],
    t1: &mut [u32; PAIRS],
    lo: usize,
    hi: usize,
    hist: &mut [u32; 256],
) {
    let (lo, hi) = (lo.min(255), hi.min(255));
    if lo > hi {
        return;
    }
    let mut columns = [0u32; 256];
    let cols = &mut columns[lo..=hi];
    for b in lo..=hi {
        let r0 = &mut t0[b * 256 + lo..=b * 256 + hi];
        let r1 = &mut t1[b * 256 + lo..=b * 256 + hi];
        let mut row = 0u32;
        for ((c, p), q) in cols.iter_mut().zip(r0).zip(r1) {
            let n = *p + *q;
            row += n;
            *c += n;
            (*p, *q) = (0, 0);
        }
        hist[b] += row;
    }
    for (h, &c) in hist[lo..=hi].iter_mut().zip(cols.iter()) {
        *h += c;
    }
}

/// Running smallest and largest value in 32 lanes (one vectorised pass per slice; lanes are
/// reduced only when asked).
#[derive(Debug, Clone, Copy)]
struct MinMax {
    lo: [u8; 32],
    hi: [u8; 32],
}

impl Default for MinMax {
    fn default() -> MinMax {
        MinMax {
            lo: [u8::MAX; 32],
            hi: [0; 32],
        }
    }
}

impl MinMax {
    fn add(&mut self, src: &[u8]) {
        min_max_lanes(&mut self.lo, &mut self.hi, src);
    }

    /// `(smallest, largest)` so far, `(255, 0)` if nothing was added.
    fn get(&self) -> (u8, u8) {
        (
            self.lo.iter().fold(u8::MAX, |a, &b| a.min(b)),
            self.hi.iter().fold(0, |a, &b| a.max(b)),
        )
    }
}

/// Lane `i` of `lo` / `hi` takes the smallest / largest of itself and the values at `i` mod 32
/// of `src`. Baseline and AVX2 versions (32 lanes in one register), dispatched at run time.
#[multiversion::multiversion(targets("x86_64+avx2"))]
fn min_max_lanes(lo: &mut [u8; 32], hi: &mut [u8; 32], src: &[u8]) {
    min_max_lanes_portable(lo, hi, src)
}

/// The body of [`min_max_lanes`] (see [`fold_pairs_portable`]).
#[inline(always)]
fn min_max_lanes_portable(lo: &mut [u8; 32], hi: &mut [u8; 32], src: &[u8]) {
    let mut chunks = src.chunks_exact(32);
    for c in &mut chunks {
        for ((l, h), &v) in lo.iter_mut().zip(hi.iter_mut()).zip(c) {
            *l = (*l).min(v);
            *h = (*h).max(v);
        }
    }
    for ((l, h), &v) in lo.iter_mut().zip(hi.iter_mut()).zip(chunks.remainder()) {
        *l = (*l).min(v);
        *h = (*h).max(v);
    }
}

/// Result of [`otsu_threshold`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OtsuLevel {
    /// The threshold index on the 0..=255 scale (the mean of tied maxima can be a half).
    pub index: f64,
    /// `index / 255`, in [0, 1], like `graythresh`.
    pub level: f64,
    /// Values `> cut` form the upper class (`cut = floor(index)`).
    pub cut: u8,
    /// False when the histogram has fewer than two occupied bins (no split exists; MATLAB
    /// returns level 0 there, and so do we).
    pub valid: bool,
}

/// Eq. (24): the t maximising the between-class variance w0(t)(u0(t) − u)² + w1(t)(u1(t) − u)²,
/// i.e. `(u_T·ω(t) − μ(t))² / (ω(t)(1 − ω(t)))` as `graythresh` writes it, with class 0 = bins
/// `0..=t`. Computed from integer cumulative sums (exact) and one f64 division per bin, so tied
/// thresholds (e.g. across empty bins) compare exactly equal. Ties follow `tie`.
pub fn otsu_threshold(hist: &[u32; 256], tie: OtsuTieRule) -> OtsuLevel {
    let total: u64 = hist.iter().map(|&c| u64::from(c)).sum();
    let sum_all: u64 = hist
        .iter()
        .enumerate()
        .map(|(i, &c)| i as u64 * u64::from(c))
        .sum();
    let (mut w, mut s) = (0u64, 0u64);
    let mut best = f64::NEG_INFINITY;
    let (mut first, mut idx_sum, mut n_tied) = (0usize, 0usize, 0usize);
    for (t, &c) in hist.iter().enumerate() {
        w += u64::from(c);
        s += t as u64 * u64::from(c);
        if w == 0 || w == total {
            continue; // ω(1 − ω) = 0: graythresh's NaN, never a maximum
        }
        let diff = i128::from(sum_all) * i128::from(w) - i128::from(s) * i128::from(total);
        let diff = diff as f64;
        let sigma = diff * diff / (w as f64 * (total - w) as f64);
        if sigma > best {
            best = sigma;
            first = t;
            idx_sum = t;
            n_tied = 1;
        } else if sigma == best {
            idx_sum += t;
            n_tied += 1;
        }
    }
    if n_tied == 0 {
        return OtsuLevel {
            index: 0.0,
            level: 0.0,
            cut: 0,
            valid: false,
        };
    }
    let index = match tie {
        OtsuTieRule::First => first as f64,
        OtsuTieRule::Mean => idx_sum as f64 / n_tied as f64,
    };
    OtsuLevel {
        index,
        level: index / 255.0,
        cut: index.floor() as u8,
        valid: true,
    }
}

/// Binarises `src` into `dst` (1 = track, 0 = not): track is `src > cut` when `above`, else
/// `src <= cut` (MATLAB `imbinarize` keeps values strictly above the level).
pub fn binarize(src: &[u8], cut: u8, above: bool, dst: &mut Vec<u8>) {
    dst.resize(src.len(), 0);
    binarize_into(src, cut, above, dst);
}

/// The loops of [`binarize`] over `dst.len().min(src.len())` values; baseline and AVX2 versions
/// (32 values per instruction), dispatched at run time.
#[multiversion::multiversion(targets("x86_64+avx2"))]
fn binarize_into(src: &[u8], cut: u8, above: bool, dst: &mut [u8]) {
    binarize_into_portable(src, cut, above, dst)
}

/// The body of [`binarize_into`] (see [`fold_pairs_portable`]).
#[inline(always)]
fn binarize_into_portable(src: &[u8], cut: u8, above: bool, dst: &mut [u8]) {
    if above {
        for (d, &s) in dst.iter_mut().zip(src) {
            *d = u8::from(s > cut);
        }
    } else {
        for (d, &s) in dst.iter_mut().zip(src) {
            *d = u8::from(s <= cut);
        }
    }
}

/// Mean level of each class of the split at `cut`: `(below_or_at, above)`; a class with no pixels
/// gets the cut itself.
pub fn class_means(hist: &[u32; 256], cut: u8) -> (f64, f64) {
    let (mut n, mut sum) = ([0u64; 2], [0u64; 2]);
    for (i, &c) in hist.iter().enumerate() {
        let k = usize::from(i > usize::from(cut));
        n[k] += u64::from(c);
        sum[k] += u64::from(c) * i as u64;
    }
    let mean = |k: usize| {
        if n[k] == 0 {
            f64::from(cut)
        } else {
            sum[k] as f64 / n[k] as f64
        }
    };
    (mean(0), mean(1))
}

/// `track_polarity = auto`: is the class under the bottom centre of the frame the upper one?
/// Votes over a patch `max(1, h/20)` rows high and `max(1, w/20)` columns wide at the bottom centre
/// (a single pixel could sit on a speck); a tie goes to `above` (the paper's track has the higher
/// H, §4.1).
pub fn bottom_centre_is_above(src: &[u8], w: usize, h: usize, cut: u8) -> bool {
    if w == 0 || h == 0 || src.len() < w * h {
        return true;
    }
    let ph = (h / 20).max(1);
    let pw = (w / 20).max(1);
    let x0 = (w - pw) / 2;
    let (mut above, mut below) = (0usize, 0usize);
    for y in h - ph..h {
        for &v in &src[y * w + x0..y * w + x0 + pw] {
            if v > cut {
                above += 1;
            } else {
                below += 1;
            }
        }
    }
    above >= below
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hist_of(values: &[(usize, u32)]) -> [u32; 256] {
        let mut h = [0u32; 256];
        for &(i, c) in values {
            h[i] = c;
        }
        h
    }

    #[test]
    fn two_values_tie_across_the_gap() {
        // Half the pixels at 50, half at 200: every t in 50..=199 gives the same variance.
        let h = hist_of(&[(50, 10), (200, 10)]);
        let first = otsu_threshold(&h, OtsuTieRule::First);
        assert_eq!(first.index, 50.0);
        let mean = otsu_threshold(&h, OtsuTieRule::Mean);
        assert_eq!(mean.index, 124.5); // (50 + 199) / 2, graythresh's rule
        assert_eq!(mean.cut, 124);
        assert!((mean.level - 124.5 / 255.0).abs() < 1e-15);
    }

    #[test]
    fn hand_computed_three_bins() {
        // Bins 0:2, 1:1, 2:1 (N = 4, sum = 3). t=0: w=2, s=0: (3·2 − 0)² / (2·2) = 9.
        // t=1: w=3, s=1: (9 − 4)² / (3·1) = 25/3 < 9. So t = 0.
        let h = hist_of(&[(0, 2), (1, 1), (2, 1)]);
        let o = otsu_threshold(&h, OtsuTieRule::Mean);
        assert_eq!((o.index, o.cut, o.valid), (0.0, 0, true));
        // Bins 0:1, 1:1, 2:2 mirrors it: t = 1.
        let o = otsu_threshold(&hist_of(&[(0, 1), (1, 1), (2, 2)]), OtsuTieRule::Mean);
        assert_eq!(o.index, 1.0);
    }

    #[test]
    fn degenerate_histograms() {
        let o = otsu_threshold(&hist_of(&[(77, 100)]), OtsuTieRule::Mean);
        assert!(!o.valid);
        assert_eq!(o.level, 0.0);
        assert!(!otsu_threshold(&[0; 256], OtsuTieRule::First).valid);
    }

    #[test]
    fn pair_histogram_equals_a_direct_count_and_clears_itself() {
        let mut pairs = PairHistogram::default();
        let mut state = 0x0bad_cafe_u32;
        let mut next = |spread: u32| {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (state >> 24) % spread
        };
        // Frames of rows of every length class (empty, < 4, odd, multiples of 16 and not),
        // narrow and full value ranges, flat runs (equal pairs) and the extremes 0 and 255.
        for frame in 0..12u32 {
            let mut want = [0u32; 256];
            let base = (frame * 37) % 200;
            for len in [0usize, 1, 3, 4, 5, 15, 16, 17, 33, 640, 641] {
                let row: Vec<u8> = (0..len)
                    .map(|i| match frame % 4 {
                        0 => (base + next(20)) as u8,
                        1 => next(256) as u8,
                        2 => [0u8, 255][(i / 7) % 2],
                        _ => base as u8,
                    })
                    .collect();
                for &v in &row {
                    want[usize::from(v)] += 1;
                }
                pairs.add(&row);
            }
            let mut got = [7u32; 256];
            pairs.finish(&mut got);
            assert_eq!(got, want, "frame {frame}");
            assert!(pairs.pairs.iter().all(|&c| c == 0), "tables cleared");
        }
        // The baseline build of the fold, on tables filled by hand: pair (a, b) counts one a
        // and one b; the square is cleared, counts outside it are left alone.
        let mut t0 = vec![0u32; PAIRS];
        let mut t1 = vec![0u32; PAIRS];
        t0[3 + 256 * 5] = 2; // (3, 5) twice
        t1[5 + 256 * 5] = 1; // (5, 5) once
        t1[4 + 256 * 3] = 7; // (4, 3) seven times
        t0[9 + 256 * 9] = 4; // outside the square [3, 5]²
        let (a, b): (&mut [u32; PAIRS], &mut [u32; PAIRS]) = (
            t0.as_mut_slice().try_into().unwrap(),
            t1.as_mut_slice().try_into().unwrap(),
        );
        let mut h = [0u32; 256];
        fold_pairs_portable(a, b, 3, 5, &mut h);
        let mut want = [0u32; 256];
        (want[3], want[4], want[5]) = (2 + 7, 7, 2 + 2);
        assert_eq!(h, want);
        assert_eq!(t0.iter().sum::<u32>() + t1.iter().sum::<u32>(), 4);
        // Nothing added: all zeros.
        let mut got = [7u32; 256];
        pairs.finish(&mut got);
        assert_eq!(got, [0; 256]);
    }

    #[test]
    fn min_max_of_every_length() {
        for len in 0..100usize {
            let v: Vec<u8> = (0..len)
                .map(|i| ((i * 97 + len * 13) % 251) as u8)
                .collect();
            let want = (
                v.iter().copied().min().unwrap_or(u8::MAX),
                v.iter().copied().max().unwrap_or(0),
            );
            let mut m = MinMax::default();
            m.add(&v);
            assert_eq!(m.get(), want, "len {len}");
            // The baseline build.
            let mut m = MinMax::default();
            min_max_lanes_portable(&mut m.lo, &mut m.hi, &v);
            assert_eq!(m.get(), want, "len {len} baseline");
            // Split in two slices at every length class.
            let mut m = MinMax::default();
            m.add(&v[..len / 3]);
            m.add(&v[len / 3..]);
            assert_eq!(m.get(), want, "len {len} in two");
        }
    }

    #[test]
    fn histogram_and_binarize() {
        let src: Vec<u8> = (0..1001u32).map(|i| (i % 7) as u8).collect();
        // Against a direct count (the 16-wide loop plus its remainder).
        let mut h = [0u32; 256];
        let odd: Vec<u8> = (0..1037u32)
            .map(|i| (i.wrapping_mul(2_654_435_761) >> 24) as u8)
            .collect();
        histogram(&odd, &mut h);
        for (v, &c) in h.iter().enumerate() {
            assert_eq!(
                c as usize,
                odd.iter().filter(|&&x| usize::from(x) == v).count()
            );
        }
        let mut h = [0u32; 256];
        histogram(&src, &mut h);
        assert_eq!(h[0], 143);
        assert_eq!(h[6], 143);
        assert_eq!(h.iter().sum::<u32>(), 1001);
        let mut d = Vec::new();
        binarize(&[1, 5, 6, 9], 5, true, &mut d);
        assert_eq!(d, vec![0, 0, 1, 1]);
        binarize(&[1, 5, 6, 9], 5, false, &mut d);
        assert_eq!(d, vec![1, 1, 0, 0]);
        // The baseline build against the definition, every cut, both polarities, odd lengths.
        let all: Vec<u8> = (0..=255u8).chain(0..=70).collect();
        for cut in 0..=255u8 {
            for above in [true, false] {
                let want: Vec<u8> = all.iter().map(|&v| u8::from((v > cut) == above)).collect();
                let mut got = vec![9u8; all.len()];
                binarize_into_portable(&all, cut, above, &mut got);
                assert_eq!(got, want, "cut {cut} above {above}");
                binarize(&all, cut, above, &mut d);
                assert_eq!(d, want, "cut {cut} above {above}");
            }
        }
        // Bottom-centre vote on a 3x2 frame, bottom row 9 9 9 -> above.
        assert!(bottom_centre_is_above(&[0, 0, 0, 9, 9, 9], 3, 2, 5));
        assert!(!bottom_centre_is_above(&[9, 9, 9, 0, 0, 0], 3, 2, 5));
    }
}
