//! Erosion (Eq. 25) by the flat diamond B = {(i, j): |i| + |j| <= R} (MATLAB `strel('diamond', R)`),
//! pixels outside the frame counting as set (MATLAB `imerode` / OpenCV's default border value).
//!
//! A ⊖ B = {z | B_z ⊆ A} keeps exactly the pixels whose city-block (L1) distance to the nearest
//! *unset* pixel inside the frame exceeds R. That distance is separable, min over rows k of
//! (horizontal distance in row k) + |y − k|, so two 1-D passes along rows and two along columns
//! give it exactly: O(1) per pixel whatever R (the paper's R = 25 would cost 1301 comparisons per
//! pixel done directly). Distances saturate at R + 1, which keeps them in `u16`.

/// Eq. (25): `dst = mask ⊖ diamond(r)`. `mask` is packed `w`×`h`, nonzero = set; `dst` gets 1/0.
/// `dist` is reusable scratch. A `mask` shorter than `w·h` leaves `dst` empty.
pub fn erode_diamond(
    mask: &[u8],
    w: usize,
    h: usize,
    r: u32,
    dst: &mut Vec<u8>,
    dist: &mut Vec<u16>,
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
    let cap: u16 = r.saturating_add(1).min(u32::from(u16::MAX)) as u16;
    dist.resize(n, 0);
    // Rows: distance to the nearest unset pixel in the same row (outside counts as set).
    for (mrow, drow) in mask[..n].chunks_exact(w).zip(dist.chunks_exact_mut(w)) {
        let mut run = cap;
        for (d, &m) in drow.iter_mut().zip(mrow) {
            run = if m != 0 {
                run.saturating_add(1).min(cap)
            } else {
                0
            };
            *d = run;
        }
        let mut run = cap;
        for d in drow.iter_mut().rev() {
            run = if *d != 0 {
                run.saturating_add(1).min(cap)
            } else {
                0
            };
            if run < *d {
                *d = run;
            }
        }
    }
    // Columns: D(y) = min(D(y), D(y ∓ 1) + 1), downwards then upwards, a whole row at a time.
    for y in 1..h {
        let (above, rest) = dist.split_at_mut(y * w);
        let prev = &above[(y - 1) * w..];
        for (d, &p) in rest[..w].iter_mut().zip(prev) {
            *d = (*d).min(p.saturating_add(1));
        }
    }
    for y in (0..h.saturating_sub(1)).rev() {
        let (head, below) = dist.split_at_mut((y + 1) * w);
        let cur = &mut head[y * w..];
        for (d, &b) in cur.iter_mut().zip(&below[..w]) {
            *d = (*d).min(b.saturating_add(1));
        }
    }
    let r16 = cap - 1;
    for (o, &d) in dst.iter_mut().zip(dist.iter()) {
        *o = u8::from(d > r16);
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
        let (mut d, mut s) = (Vec::new(), Vec::new());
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
        let (mut d, mut s) = (Vec::new(), Vec::new());
        for &(w, h) in &[(1usize, 1usize), (9, 7), (13, 4), (1, 11), (20, 17)] {
            let m: Vec<u8> = (0..w * h)
                .map(|i| u8::from((i * 2654435761usize) % 97 > 9))
                .collect();
            for r in [0u32, 1, 2, 3, 5, 30] {
                erode_diamond(&m, w, h, r, &mut d, &mut s);
                assert_eq!(d, naive(&m, w, h, i64::from(r)), "{w}x{h} r={r}");
            }
        }
    }
}
