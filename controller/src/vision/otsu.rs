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
        // Bottom-centre vote on a 3x2 frame, bottom row 9 9 9 -> above.
        assert!(bottom_centre_is_above(&[0, 0, 0, 9, 9, 9], 3, 2, 5));
        assert!(!bottom_centre_is_above(&[9, 9, 9, 0, 0, 0], 3, 2, 5));
    }
}
