//! Erosion (Eq. 25) by the flat diamond B = {(i, j): |i| + |j| <= R} (MATLAB `strel('diamond', R)`),
//! pixels outside the frame counting as set (MATLAB `imerode` / OpenCV's default border value).
//!
//! A ⊖ B = {z | B_z ⊆ A} keeps exactly the pixels whose city-block (L1) distance to the nearest
//! *unset* pixel inside the frame exceeds R. That distance is separable, min over rows k of
//! (horizontal distance in row k) + |y − k|, so two 1-D passes along rows and two along columns
//! give it exactly: O(1) per pixel whatever R (the paper's R = 25 would cost 1301 comparisons per
//! pixel done directly). Distances saturate at R + 1.

/// Reusable scratch of [`erode_diamond`].
#[derive(Debug, Clone, Default)]
pub struct ErosionScratch {
    d8: Vec<u8>,
    d16: Vec<u16>,
    row8: Vec<u8>,
    row16: Vec<u16>,
}

/// Saturating distance counters (`u8` for R < 255, else `u16`).
trait Dist: Copy + Ord + Default {
    /// `v` saturated to the type.
    fn from_u32_sat(v: u32) -> Self;
    /// `self + 1`, saturating.
    fn inc(self) -> Self;
}

impl Dist for u8 {
    fn from_u32_sat(v: u32) -> u8 {
        v.min(u32::from(u8::MAX)) as u8
    }
    fn inc(self) -> u8 {
        self.saturating_add(1)
    }
}

impl Dist for u16 {
    fn from_u32_sat(v: u32) -> u16 {
        v.min(u32::from(u16::MAX)) as u16
    }
    fn inc(self) -> u16 {
        self.saturating_add(1)
    }
}

/// Eq. (25): `dst = mask ⊖ diamond(r)`. `mask` is packed `w`×`h`, nonzero = set; `dst` gets 1/0.
/// A `mask` shorter than `w·h` leaves `dst` empty.
///
/// Memory traffic is two passes over the frame: each row's horizontal distances are finished in a
/// row buffer and folded straight into the downward column pass; the upward pass thresholds as it
/// goes. Distances are `u8` when R < 255 (the usual case), `u16` otherwise (R is capped at 65534).
pub fn erode_diamond(
    mask: &[u8],
    w: usize,
    h: usize,
    r: u32,
    dst: &mut Vec<u8>,
    scratch: &mut ErosionScratch,
) {
    let n = w * h;
    if mask.len() < n || n == 0 {
        dst.clear();
        return;
    }
    dst.resize(n, 0);
    if r == 0 {
        for (d, &m) in dst.iter_mut().zip(mask) {
            *d = u8::from(m != 0);
        }
        return;
    }
    if r < 255 {
        erode_with(&mask[..n], w, h, r, dst, &mut scratch.d8, &mut scratch.row8);
    } else {
        erode_with(
            &mask[..n],
            w,
            h,
            r,
            dst,
            &mut scratch.d16,
            &mut scratch.row16,
        );
    }
}

fn erode_with<T: Dist>(
    mask: &[u8],
    w: usize,
    h: usize,
    r: u32,
    dst: &mut [u8],
    dist: &mut Vec<T>,
    row: &mut Vec<T>,
) {
    let cap = T::from_u32_sat(r.saturating_add(1));
    let rr = T::from_u32_sat(r);
    dist.resize(w * h, T::default());
    // Rows are done four at a time: four independent dependency chains keep the core busy
    // (one chain alone waits on its own add/min latency at every pixel).
    row.resize(4 * w, T::default());
    let mut y = 0;
    while y < h {
        let k = (h - y).min(4);
        horizontal_rows(&mask[y * w..(y + k) * w], w, k, cap, &mut row[..k * w]);
        for (j, g) in row[..k * w].chunks_exact(w).enumerate() {
            // Columns, downwards: D(y) = min(g(y), D(y − 1) + 1).
            let yy = y + j;
            let (done, rest) = dist.split_at_mut(yy * w);
            let out = &mut rest[..w];
            if yy == 0 {
                out.copy_from_slice(g);
            } else {
                let prev = &done[(yy - 1) * w..];
                for ((o, &gv), &p) in out.iter_mut().zip(g).zip(prev) {
                    *o = gv.min(p.inc());
                }
            }
        }
        y += k;
    }
    let row = &mut row[..w];
    // Columns, upwards: D(y) = min(D(y), D(y + 1) + 1), thresholded on the fly.
    let last = (h - 1) * w;
    row.copy_from_slice(&dist[last..]);
    for (o, &d) in dst[last..].iter_mut().zip(row.iter()) {
        *o = u8::from(d > rr);
    }
    for y in (0..h - 1).rev() {
        let cur = &dist[y * w..(y + 1) * w];
        let out = &mut dst[y * w..(y + 1) * w];
        for ((o, b), &d) in out.iter_mut().zip(row.iter_mut()).zip(cur) {
            let v = d.min(b.inc());
            *b = v;
            *o = u8::from(v > rr);
        }
    }
}

/// Horizontal distance to the nearest unset pixel of the same row (outside counts as set),
/// saturating at `cap`, for `k` (1..=4) consecutive rows of `mask` into `out`, interleaved so the
/// rows' dependency chains overlap.
fn horizontal_rows<T: Dist>(mask: &[u8], w: usize, k: usize, cap: T, out: &mut [T]) {
    let step = |run: T, set: bool| {
        if set {
            run.inc().min(cap)
        } else {
            T::default()
        }
    };
    if k == 4 {
        let (m0, rest) = mask.split_at(w);
        let (m1, rest) = rest.split_at(w);
        let (m2, m3) = rest.split_at(w);
        let (o0, rest) = out.split_at_mut(w);
        let (o1, rest) = rest.split_at_mut(w);
        let (o2, o3) = rest.split_at_mut(w);
        let mut r = [cap; 4];
        for x in 0..w {
            r[0] = step(r[0], m0[x] != 0);
            r[1] = step(r[1], m1[x] != 0);
            r[2] = step(r[2], m2[x] != 0);
            r[3] = step(r[3], m3[x] != 0);
            o0[x] = r[0];
            o1[x] = r[1];
            o2[x] = r[2];
            o3[x] = r[3];
        }
        let mut r = [cap; 4];
        for x in (0..w).rev() {
            r[0] = step(r[0], o0[x] != T::default()).min(o0[x]);
            r[1] = step(r[1], o1[x] != T::default()).min(o1[x]);
            r[2] = step(r[2], o2[x] != T::default()).min(o2[x]);
            r[3] = step(r[3], o3[x] != T::default()).min(o3[x]);
            o0[x] = r[0];
            o1[x] = r[1];
            o2[x] = r[2];
            o3[x] = r[3];
        }
        return;
    }
    for (m, o) in mask.chunks_exact(w).zip(out.chunks_exact_mut(w)).take(k) {
        let mut run = cap;
        for (d, &mv) in o.iter_mut().zip(m) {
            run = step(run, mv != 0);
            *d = run;
        }
        let mut run = cap;
        for d in o.iter_mut().rev() {
            run = step(run, *d != T::default()).min(*d);
            *d = run;
        }
    }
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
}
