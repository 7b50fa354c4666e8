//! The improved median filter of Eq. (5), spatial: along the beams of one scan.
//!
//! Departure from common practice: ROS `laser_filters` medians are temporal (per beam, across
//! scans). The paper's Eq. (5) works on the neighbours `x_{i-s} .. x_{i+s}` of one scan, and only
//! replaces a range that is an extreme of its window; everything else is kept untouched, so edges
//! of obstacles are not smeared.

use super::ScanView;
use std::f64::consts::TAU;

/// True when a scan of `beam_count` beams spaced `angle_increment_rad` covers a whole turn, so
/// that windows wrap around from the last beam to the first. rplidar_ros publishes
/// `increment = 2π/(N−1)`, so a full turn is `N·increment ≥ 2π − increment/2`.
pub fn covers_full_turn(beam_count: usize, angle_increment_rad: f64) -> bool {
    beam_count >= 2 && beam_count as f64 * angle_increment_rad >= TAU - 0.5 * angle_increment_rad
}

/// Reusable state of the improved median filter (window and index buffers, no per-scan
/// allocation once warm).
#[derive(Debug, Clone, Default)]
pub struct MedianFilter {
    window: Vec<f32>,
    /// Indices of the valid beams of the last scan, ascending (the same before and after the
    /// filter: a valid range is replaced only by a median of valid ranges).
    valid: Vec<u32>,
    /// Sort buffer of windows wider than five beams.
    scratch: Vec<f32>,
}

impl MedianFilter {
    /// Indices of the valid beams of the last scan given to [`MedianFilter::apply`], ascending.
    pub fn valid_beams(&self) -> &[u32] {
        &self.valid
    }

    /// Eq. (5): writes the filtered ranges of `scan` into `out` (same length as the scan).
    ///
    /// With half-window `s`: a valid range that equals the minimum or the maximum of the valid
    /// ranges in its window `i−s ..= i+s` is replaced by the window's median; any other valid
    /// range is kept. Invalid returns (0, NaN, ±inf, outside `[range_min, range_max]`) are copied
    /// unchanged and never counted in a window. Windows read the *unfiltered* ranges (the filter is
    /// not recursive). A scan covering 360° ([`covers_full_turn`]) wraps; otherwise windows are
    /// clipped at both ends; a window never holds a beam twice. Even counts take the lower median
    /// (element `(k−1)/2` of the `k` sorted values). A range that is its window's only valid value
    /// is its own median, so it is kept.
    ///
    /// Departure from the paper: Eq. (5) prints the conditions as `x_i > x_max or x_i ≤ x_min`,
    /// which can never hold for `x_i > x_max` since `x_i` is in its own window; we read it as
    /// "x_i is an extreme of its window", which is what the text describes.
    ///
    /// Work is O(beams) for the validity test plus O(valid · s): windows are read straight from
    /// the scan around each valid beam; with the default s = 2, a run of beams whose windows are
    /// all valid (a wall, a trunk) is one vectorised stencil.
    pub fn apply(&mut self, scan: &ScanView<'_>, half_window: usize, out: &mut Vec<f32>) {
        let ranges = scan.ranges_m;
        let n = ranges.len();
        out.clear();
        out.extend_from_slice(ranges);
        self.valid.clear();
        valid_beams_into(scan, &mut self.valid);
        let valid_at = |r: f32| scan.is_valid_range(r);
        if half_window == 0 || n == 0 {
            return;
        }
        let wrap = covers_full_turn(n, scan.angle_increment_rad);
        let m = self.valid.len();
        let s = half_window;
        if wrap && 2 * s + 1 >= n {
            // Every window is the whole scan.
            for v in 0..m {
                self.window.clear();
                self.window
                    .extend(self.valid.iter().map(|&j| ranges[j as usize]));
                let i = self.valid[v] as usize;
                out[i] = improved_median_value(ranges[i], &mut self.window);
            }
            return;
        }
        // Windows straight from the scan. A beam whose 2s + 1 neighbours are all valid (a
        // return on a wall or a trunk: most of them) has the window `ranges[i − s ..= i + s]`;
        // for the default s = 2 a run of such beams is one vectorised stencil. The others gather
        // their valid neighbours in window order (ascending beam, around the seam when the scan
        // wraps; since 2s + 1 < n there, no beam is in a window twice).
        let valid = &self.valid[..];
        let dense = |v: usize| v >= s && v + s < m && valid[v + s] - valid[v - s] == 2 * s as u32;
        let mut v = 0;
        while v < m {
            let i = valid[v] as usize;
            if s == 2 && dense(v) {
                let mut w = v + 1;
                while w < m && dense(w) {
                    w += 1;
                }
                improved_median5_run(&ranges[i - 2..i + (w - v) + 2], &mut out[i..i + (w - v)]);
                v = w;
                continue;
            }
            self.window.clear();
            for k in 0..=2 * s {
                let j = i as i64 + k as i64 - s as i64;
                let j = if wrap {
                    j.rem_euclid(n as i64) as usize
                } else if (0..n as i64).contains(&j) {
                    j as usize
                } else {
                    continue;
                };
                if valid_at(ranges[j]) {
                    self.window.push(ranges[j]);
                }
            }
            out[i] = improved_median_of(ranges[i], &self.window, &mut self.scratch);
            v += 1;
        }
    }
}

/// [`improved_median_of`] for a run of beams whose windows are all five valid neighbours:
/// `dst[k]` from the window `src[k..k + 5]` (so `src.len() == dst.len() + 4`). The same
/// comparisons as the general path — the centre is replaced when it is the window's minimum or
/// maximum, by the lower median from the same min/max network — written over whole slices so it
/// vectorises. Valid ranges are finite and > 0, so min/max have no NaN or signed-zero cases and
/// any lowering gives the same bits.
fn improved_median5_run(src: &[f32], dst: &mut [f32]) {
    let n = dst.len().min(src.len().saturating_sub(4));
    let (a, b, c, d, e) = (
        &src[..n],
        &src[1..n + 1],
        &src[2..n + 2],
        &src[3..n + 3],
        &src[4..n + 4],
    );
    // Plain compares instead of `f32::min`/`max` (whose NaN handling costs extra
    // instructions): equal for NaN-free input, and equal values have equal bits without zeros.
    let min = |a: f32, b: f32| if b < a { b } else { a };
    let max = |a: f32, b: f32| if b > a { b } else { a };
    let m3 = |a: f32, b: f32, c: f32| max(min(a, b), min(max(a, b), c));
    for k in 0..n {
        let (a, b, x, d, e) = (a[k], b[k], c[k], d[k], e[k]);
        let lo = min(min(min(min(a, b), x), d), e);
        let hi = max(max(max(max(a, b), x), d), e);
        let med = m3(e, max(min(a, b), min(x, d)), min(max(a, b), max(x, d)));
        dst[k] = if x == lo || x == hi { med } else { x };
    }
}

/// [`improved_median_value`] of a window of *valid* ranges (positive and finite, so `f32::min`
/// and `max` order them exactly as `total_cmp` does) that stays untouched; windows of up to 5
/// values take their lower median from a min/max network, larger ones are copied into `scratch`
/// and sorted.
fn improved_median_of(x: f32, window: &[f32], scratch: &mut Vec<f32>) -> f32 {
    if !is_extreme(x, window) {
        return x;
    }
    let m3 = |a: f32, b: f32, c: f32| a.min(b).max(a.max(b).min(c));
    match *window {
        [a] => a,
        [a, b] => a.min(b),
        [a, b, c] => m3(a, b, c),
        // Second smallest of four: the smaller of the larger pair minimum and the smaller pair
        // maximum.
        [a, b, c, d] => a.min(b).max(c.min(d)).min(a.max(b).min(c.max(d))),
        [a, b, c, d, e] => m3(e, a.min(b).max(c.min(d)), a.max(b).min(c.max(d))),
        _ => {
            scratch.clear();
            scratch.extend_from_slice(window);
            lower_median(scratch)
        }
    }
}

/// Appends the indices of `scan`'s valid beams, ascending, to `valid`. Built for the baseline
/// and for AVX2 (picked at run time).
#[multiversion::multiversion(targets("x86_64+avx2"))]
fn valid_beams_into(scan: &ScanView<'_>, valid: &mut Vec<u32>) {
    valid_beams_portable(scan, valid);
}

#[inline(always)]
fn valid_beams_portable(scan: &ScanView<'_>, valid: &mut Vec<u32>) {
    let ranges = scan.ranges_m;
    // Branch-free validity of 32 beams at a time (vectorises), packed into one word of bits,
    // then one step per set bit: the many no-return beams of a sparse scan cost a fraction of
    // an instruction each.
    let valid_at = |r: f32| scan.is_valid_range(r);
    let mut words = ranges.chunks_exact(32);
    let mut base = 0u32;
    for word in words.by_ref() {
        let mut flags = [0u8; 32];
        for (f, &r) in flags.iter_mut().zip(word) {
            *f = valid_at(r) as u8;
        }
        let mut bits = 0u32;
        for (k, eight) in flags.chunks_exact(8).enumerate() {
            // Eight 0/1 bytes to eight bits: byte j lands on bit 56 + j of the product.
            let b = u64::from_le_bytes(eight.try_into().unwrap_or_default());
            bits |= ((b.wrapping_mul(0x0102_0408_1020_4080) >> 56) as u32) << (8 * k);
        }
        push_set_bits(valid, base, bits);
        base += 32;
    }
    let mut bits = 0u32;
    for (k, &r) in words.remainder().iter().enumerate() {
        bits |= (valid_at(r) as u32) << k;
    }
    push_set_bits(valid, base, bits);
}

/// Appends `base + k` for each set bit `k` of `bits`, ascending.
fn push_set_bits(out: &mut Vec<u32>, base: u32, mut bits: u32) {
    while bits != 0 {
        out.push(base + bits.trailing_zeros());
        bits &= bits - 1;
    }
}

/// Eq. (5) for one beam: `x` if it is strictly between the window's minimum and maximum, else the
/// window's lower median. `window` holds the valid ranges of the window (including `x`); it is
/// reordered in place (a selection, not a full sort, and only when `x` is an extreme).
pub fn improved_median_value(x: f32, window: &mut [f32]) -> f32 {
    if !window.is_empty() && is_extreme(x, window) {
        lower_median(window)
    } else {
        x
    }
}

/// True when `x` equals the minimum or the maximum of `window`.
fn is_extreme(x: f32, window: &[f32]) -> bool {
    // Plain comparisons: like `f32::min`/`max`, a NaN never becomes the extreme.
    let (mut min, mut max) = (f32::INFINITY, f32::NEG_INFINITY);
    for &v in window {
        if v < min {
            min = v;
        }
        if v > max {
            max = v;
        }
    }
    x == min || x == max
}

/// Element `(k−1)/2` of the `k` values of `window` sorted by `total_cmp` (reorders `window`;
/// `k ≥ 1`).
fn lower_median(window: &mut [f32]) -> f32 {
    let mid = (window.len() - 1) / 2;
    if window.len() <= 8 {
        // Small windows (the default s = 2 gives 5): insertion sort beats the selection.
        for a in 1..window.len() {
            let mut b = a;
            while b > 0 && window[b - 1].total_cmp(&window[b]).is_gt() {
                window.swap(b - 1, b);
                b -= 1;
            }
        }
        window[mid]
    } else {
        *window.select_nth_unstable_by(mid, f32::total_cmp).1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn view(ranges: &[f32], inc: f64) -> ScanView<'_> {
        ScanView {
            stamp_us: 0,
            angle_min_rad: 0.0,
            angle_increment_rad: inc,
            range_min_m: 0.1,
            range_max_m: 10.0,
            ranges_m: ranges,
            intensities: None,
        }
    }

    fn run(ranges: &[f32], inc: f64, s: usize) -> Vec<f32> {
        let mut f = MedianFilter::default();
        let mut out = Vec::new();
        f.apply(&view(ranges, inc), s, &mut out);
        out
    }

    #[test]
    fn spike_is_replaced_and_inner_values_are_kept() {
        // Window s = 1, not a full turn (clipped ends).
        // i=0: {1,1}: min=max=1 -> lower median 1. i=1: {1,1,5}: 1 is the min -> median 1.
        // i=2: {1,5,1}: 5 is the max -> median 1. i=3: {5,1,2}: 1 is the min -> median 2.
        // i=4: {1,2,3}: 2 is strictly inside -> kept. i=5: {2,3}: 3 is the max -> lower median 2.
        let out = run(&[1.0, 1.0, 5.0, 1.0, 2.0, 3.0], 0.01, 1);
        assert_eq!(out, vec![1.0, 1.0, 1.0, 2.0, 2.0, 2.0]);
    }

    #[test]
    fn extremes_take_the_lower_median_and_are_not_recursive() {
        // s = 1, clipped: i=0 window {4, 2}: 4 is the max -> lower median of [2,4] = 2.
        // i=1 window {4,2,3} (unfiltered 4 still counts): 2 is the min -> median 3.
        // i=2 window {2,3,9}: 3 inside -> kept. i=3 window {3,9}: 9 max -> lower median 3.
        let out = run(&[4.0, 2.0, 3.0, 9.0], 0.01, 1);
        assert_eq!(out, vec![2.0, 3.0, 3.0, 3.0]);
    }

    #[test]
    fn invalid_returns_stay_and_are_not_counted() {
        // 0 and NaN are invalid; i=1 window (s=1) {1.0, (0 skipped)} -> lone value, kept;
        // i=3 window {(0), 7, (NaN)} -> lone 7 kept.
        let out = run(&[1.0, 1.0, 0.0, 7.0, f32::NAN, 1.0], 0.01, 1);
        assert_eq!(out[0], 1.0);
        assert_eq!(out[1], 1.0);
        assert_eq!(out[2], 0.0);
        assert_eq!(out[3], 7.0);
        assert!(out[4].is_nan());
        // i=5 window {NaN skipped, 1.0}: kept.
        assert_eq!(out[5], 1.0);
    }

    #[test]
    fn full_turn_wraps_around() {
        // 4 beams of 90° cover 360°: beam 0's window (s=1) is {beam 3, 0, 1} = {8, 1, 2}:
        // 1 is the min -> median 2. Without wrap it would be {1, 2} -> lower median 1.
        let ranges = [1.0, 2.0, 3.0, 8.0];
        let wrapped = run(&ranges, TAU / 4.0, 1);
        assert_eq!(wrapped[0], 2.0);
        // beam 3: window {3, 8, 1}: 8 is the max -> median 3.
        assert_eq!(wrapped[3], 3.0);
        let clipped = run(&ranges, 0.01, 1);
        assert_eq!(clipped[0], 1.0);
        assert_eq!(clipped[3], 3.0);
    }

    #[test]
    fn window_larger_than_scan_counts_each_beam_once() {
        // Full turn, 3 beams, s = 5: every window is the whole scan {1, 2, 6}, median 2.
        let out = run(&[1.0, 2.0, 6.0], TAU / 3.0, 5);
        assert_eq!(out, vec![2.0, 2.0, 2.0]);
    }

    #[test]
    fn zero_window_is_identity() {
        let out = run(&[1.0, 5.0, 1.0], 0.01, 0);
        assert_eq!(out, vec![1.0, 5.0, 1.0]);
    }

    /// The definition, literally: the set of distinct window indices, its valid values sorted.
    fn reference(ranges: &[f32], inc: f64, s: usize) -> Vec<f32> {
        let v = view(ranges, inc);
        let n = ranges.len() as i64;
        let wrap = covers_full_turn(ranges.len(), inc);
        (0..n)
            .map(|i| {
                let x = ranges[i as usize];
                if !v.is_valid_range(x) || s == 0 {
                    return x;
                }
                let mut idx: Vec<i64> = (i - s as i64..=i + s as i64)
                    .filter_map(|j| match (wrap, (0..n).contains(&j)) {
                        (_, true) => Some(j),
                        (true, false) => Some(j.rem_euclid(n)),
                        (false, false) => None,
                    })
                    .collect();
                idx.sort();
                idx.dedup();
                let mut w: Vec<f32> = idx
                    .iter()
                    .map(|&j| ranges[j as usize])
                    .filter(|&r| v.is_valid_range(r))
                    .collect();
                w.sort_by(f32::total_cmp);
                if x == w[0] || x == w[w.len() - 1] {
                    w[(w.len() - 1) / 2]
                } else {
                    x
                }
            })
            .collect()
    }

    proptest::proptest! {
        #[test]
        fn equals_the_definition(
            ranges in proptest::collection::vec(
                proptest::prop_oneof![4 => 0.0f32..12.0, 1 => proptest::strategy::Just(f32::NAN), 1 => proptest::strategy::Just(0.0f32), 1 => proptest::strategy::Just(f32::INFINITY), 1 => proptest::strategy::Just(-1.0f32), 1 => proptest::strategy::Just(f32::NEG_INFINITY), 1 => proptest::strategy::Just(10.0f32), 1 => proptest::strategy::Just(0.1f32)],
                0..200,
            ),
            s in 0usize..7,
            full in proptest::bool::ANY,
        ) {
            let inc = if full && !ranges.is_empty() { TAU / ranges.len() as f64 } else { 0.001 };
            let got = run(&ranges, inc, s);
            let want = reference(&ranges, inc, s);
            proptest::prop_assert_eq!(got.len(), want.len());
            let mut f = MedianFilter::default();
            f.apply(&view(&ranges, inc), s, &mut Vec::new());
            let valid: Vec<u32> = (0..ranges.len() as u32)
                .filter(|&i| view(&ranges, inc).is_valid_range(ranges[i as usize]))
                .collect();
            proptest::prop_assert_eq!(f.valid_beams(), &valid[..]);
            // The baseline build of the validity pass too.
            let mut base_build = Vec::new();
            valid_beams_portable(&view(&ranges, inc), &mut base_build);
            proptest::prop_assert_eq!(&base_build, &valid);
            for (a, b) in got.iter().zip(&want) {
                proptest::prop_assert!(a == b || (a.is_nan() && b.is_nan()), "{got:?} vs {want:?}");
            }
        }
    }

    proptest::proptest! {
        /// Sparse scans like a LiDAR's (runs of returns among many no-returns, also across the
        /// wrap seam): the windows equal the definition.
        #[test]
        fn sparse_scans_equal_the_definition(
            runs in proptest::collection::vec((0usize..400, 1usize..12, 0.5f32..3.0), 0..8),
            n in 20usize..400,
            s in 1usize..5,
            full in proptest::bool::ANY,
        ) {
            let mut ranges = vec![f32::INFINITY; n];
            for (k, &(start, len, r)) in runs.iter().enumerate() {
                for t in 0..len {
                    ranges[(start + t) % n] = r + 0.01 * ((t * 7 + k) % 5) as f32;
                }
            }
            let inc = if full { TAU / n as f64 } else { 0.001 };
            let got = run(&ranges, inc, s);
            let want = reference(&ranges, inc, s);
            proptest::prop_assert_eq!(got, want);
        }
    }

    proptest::proptest! {
        /// Long runs of returns (walls, trunks), the vectorised stencil's case, with exact ties
        /// and runs that cross the wrap seam or touch the scan's ends: bit for bit the
        /// definition.
        #[test]
        fn dense_runs_equal_the_definition(
            runs in proptest::collection::vec(
                (0usize..500, 1usize..90, proptest::collection::vec(proptest::prop_oneof![0.05f32..30.0, proptest::strategy::Strategy::prop_map(1u8..6, |k| k as f32 * 0.25)], 90)),
                0..6,
            ),
            n in proptest::prop_oneof![proptest::strategy::Just(3200usize), 5usize..500],
            s in proptest::prop_oneof![3 => proptest::strategy::Just(2usize), 1 => 1usize..4],
            full in proptest::bool::ANY,
        ) {
            let mut ranges = vec![f32::INFINITY; n];
            for (start, len, values) in &runs {
                for t in 0..*len {
                    ranges[(start + t) % n] = values[t];
                }
            }
            let inc = if full { TAU / n as f64 } else { 0.001 };
            let got = run(&ranges, inc, s);
            let want = reference(&ranges, inc, s);
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            proptest::prop_assert_eq!(bits(&got), bits(&want));
        }
    }

    #[test]
    fn rplidar_convention_is_a_full_turn() {
        assert!(covers_full_turn(3200, TAU / 3199.0));
        assert!(covers_full_turn(360, TAU / 360.0));
        assert!(!covers_full_turn(180, TAU / 360.0));
    }
}
