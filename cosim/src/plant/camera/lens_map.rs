//! The renderer's lens map: for every output (distorted) pixel, the pixel of the undistorted
//! image its ray goes through, rounded to the nearest integer.
//!
//! The exact map inverts the distortion per pixel with the controller's own solver
//! ([`CameraModel::pixel_to_normalized`]: a fixed 20 fixed-point iterations, ~1200 instructions
//! a pixel). [`lens_map`] gives the same integers for a fraction of the cost by continuation
//! down each column: the first three rows of a band are solved exactly; every further pixel
//! starts from the quadratic extrapolation of the three solutions above it and takes one chord
//! (simplified Newton) step on the forward model [`Distortion::distort`], with the inverse
//! Jacobian re-evaluated per row every [`JACOBIAN_EVERY_PX`] columns (continuing down columns
//! rather than along rows leaves no dependency chain between the pixels of a row, so they
//! pipeline). The step's size bounds the error left after
//! it (the chord step contracts the error by a factor far above 2 with so fresh a Jacobian), so
//! a pixel takes the fast result only when each undistorted coordinate is farther than
//! [`ROUNDING_MARGIN_PX`] plus that bound from a half-integer, i.e. when rounding it cannot
//! differ from rounding the exact root; otherwise it is solved exactly (for the paper's lens at
//! 640×480: no pixel beyond the first three rows of each band).
//! Where the exact solver's fixed-point iteration contracts slowly (rate above
//! [`MAX_CONTRACTION`], so that its 20 iterations might not have converged to well within the
//! margin) or the Jacobian is singular, pixels are solved exactly too. The exact solver's
//! result agrees with the root to ~`MAX_CONTRACTION^20` of the distortion, far below the
//! margin; `lens_map_matches_the_exact_per_pixel_inverse` checks equality pixel by pixel for
//! the paper's lens and two stronger ones.

use agrinav_controller::vision::CameraModel;
use agrinav_controller::vision::camera::Distortion;

/// Columns between re-evaluations of the inverse Jacobian used by the chord steps.
const JACOBIAN_EVERY_PX: usize = 8;
/// A chord step larger than this (pixels) sends the pixel to the exact solver.
const MAX_STEP_PX: f64 = 0.05;
/// Undistorted coordinates closer than this to a half-integer are recomputed exactly.
pub const ROUNDING_MARGIN_PX: f64 = 1e-6;
/// Grid nodes where the exact solver's fixed-point iteration contracts slower than this
/// (so that its 20 iterations may not have converged to well within [`ROUNDING_MARGIN_PX`])
/// send their cells to the exact solver: 0.25^20 ≈ 1e-12.
const MAX_CONTRACTION: f64 = 0.25;

/// Source pixel of one output pixel in the undistorted image (`None`: outside the model's valid
/// region).
pub type Source = Option<(i64, i64)>;

/// Source pixel of output pixel (u, v) by the controller's exact per-pixel inverse, unrounded.
fn exact_source(model: &CameraModel, und: &CameraModel, u: f64, v: f64) -> Option<(f64, f64)> {
    model
        .pixel_to_normalized(u, v)
        .map(|(x, y)| und.normalized_to_pixel(x, y))
        .filter(|(uu, vv)| uu.is_finite() && vv.is_finite())
}

fn rounded(p: (f64, f64)) -> (i64, i64) {
    (p.0.round() as i64, p.1.round() as i64)
}

/// The exact lens map (row-major, `None` where the ray leaves the model's valid region).
pub fn lens_map_exact(model: &CameraModel) -> Vec<Option<(i64, i64)>> {
    let und = model.undistorted();
    let (w, h) = (model.width_px as usize, model.height_px as usize);
    let mut out = Vec::with_capacity(w * h);
    for v in 0..h {
        for u in 0..w {
            out.push(exact_source(model, &und, u as f64, v as f64).map(rounded));
        }
    }
    out
}

/// Inverse of the forward model's Jacobian at the normalised point (x, y), or `None` when it is
/// singular or not finite, or when the exact solver's fixed-point iteration contracts slower
/// than [`MAX_CONTRACTION`] there (its iteration matrix at the root is `I − J/radial`, whose
/// infinity norm bounds the rate).
fn inverse_jacobian(d: &Distortion, x: f64, y: f64) -> Option<[f64; 4]> {
    let r2 = x * x + y * y;
    let radial = 1.0 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
    let dradial = d.k1 + r2 * (2.0 * d.k2 + 3.0 * r2 * d.k3);
    let a = radial + 2.0 * x * x * dradial + 2.0 * d.p1 * y + 6.0 * d.p2 * x;
    let b = 2.0 * x * y * dradial + 2.0 * d.p1 * x + 2.0 * d.p2 * y;
    let c = b;
    let e = radial + 2.0 * y * y * dradial + 6.0 * d.p1 * y + 2.0 * d.p2 * x;
    let det = a * e - b * c;
    let inv = [e / det, -b / det, -c / det, a / det];
    let rate = ((1.0 - a / radial).abs() + (b / radial).abs())
        .max((c / radial).abs() + (1.0 - e / radial).abs());
    (det.abs() > 1e-12 && rate <= MAX_CONTRACTION && inv.iter().all(|v| v.is_finite()))
        .then_some(inv)
}

/// The forward model [`Distortion::distort`] evaluated with shared subexpressions (used only
/// for residuals: the accepted result's accuracy is bounded, not assumed).
#[inline]
fn forward(d: &Distortion, x: f64, y: f64) -> (f64, f64) {
    let (xx, yy, xy) = (x * x, y * y, x * y);
    let r2 = xx + yy;
    let radial = 1.0 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
    let xd = x * radial + 2.0 * d.p1 * xy + d.p2 * (r2 + 2.0 * xx);
    let yd = y * radial + d.p1 * (r2 + 2.0 * yy) + 2.0 * d.p2 * xy;
    (xd, yd)
}

/// The integer nearest to `c` (ties to even) for `|c| < 2^51`, without a library call: adding
/// and subtracting 1.5 · 2^52 rounds away the fraction (Rust does not reassociate the two).
#[inline]
fn nearest(c: f64) -> f64 {
    const M: f64 = 6_755_399_441_055_744.0;
    (c + M) - M
}

/// The lens map, equal to [`lens_map_exact`] (see the module doc) at a fraction of its cost,
/// computed in row bands on `threads` threads (rows are independent: the result does not
/// depend on the thread count).
pub fn lens_map(model: &CameraModel, threads: usize) -> Vec<Option<(i64, i64)>> {
    lens_map_counted(model, threads).0
}

/// [`lens_map`] and the number of pixels it solved exactly.
pub fn lens_map_counted(model: &CameraModel, threads: usize) -> (Vec<Option<(i64, i64)>>, usize) {
    if model.distortion.is_zero() {
        // The exact solver does no iteration then.
        let out = lens_map_exact(model);
        let n = out.len();
        return (out, n);
    }
    let (w, h) = (model.width_px as usize, model.height_px as usize);
    if w == 0 || h == 0 {
        return (Vec::new(), 0);
    }
    let n = threads.clamp(1, h);
    let mut out = vec![None; w * h];
    let mut bands: Vec<(usize, &mut [Source])> = Vec::with_capacity(n);
    let mut rest = &mut out[..];
    for k in 0..n {
        let (v0, v1) = (k * h / n, (k + 1) * h / n);
        let (band, tail) = rest.split_at_mut((v1 - v0) * w);
        bands.push((v0, band));
        rest = tail;
    }
    let exact = std::thread::scope(|scope| {
        let mut bands = bands.into_iter();
        let (v0, first) = bands.next().expect("one band");
        let others: Vec<_> = bands
            .map(|(v, band)| scope.spawn(move || lens_map_rows(model, v, band)))
            .collect();
        let mut exact = lens_map_rows(model, v0, first);
        for t in others {
            // A panic in a band would be a bug; propagate it as the serial code would.
            exact += t.join().unwrap_or_else(|e| std::panic::resume_unwind(e));
        }
        exact
    });
    (out, exact)
}

/// The lens map's rows `v0..` into `out` (whole rows); returns the number of pixels solved
/// exactly.
fn lens_map_rows(model: &CameraModel, v0: usize, out: &mut [Source]) -> usize {
    let mut exact = 0;
    let d = model.distortion;
    let und = model.undistorted();
    let k = model.intrinsics;
    let w = model.width_px as usize;
    // Normalised error to undistorted pixels (a bound on the pixel error of a normalised one).
    let px_per_unit = k.fx_px.abs() + k.skew_px.abs() + k.fy_px.abs();
    // Per column: the normalised solutions of the three rows above (newest first) and how many
    // of the latest ones are known (a pixel without a solution resets it). Continuing down the
    // columns keeps the pixels of a row independent of each other (no loop-carried chain).
    let mut hist = vec![[(0.0, 0.0); 3]; w];
    let mut known = vec![0u8; w];
    let mut jinvs = vec![None; w.div_ceil(JACOBIAN_EVERY_PX)];
    for (dv, out) in out.chunks_exact_mut(w).enumerate() {
        let v = v0 + dv;
        // Same expressions as `CameraModel::pixel_to_normalized`.
        let yd = (v as f64 - k.cy_px) / k.fy_px;
        for (b, j) in jinvs.iter_mut().enumerate() {
            let u = b * JACOBIAN_EVERY_PX;
            *j = (known[u] > 0)
                .then(|| inverse_jacobian(&d, hist[u][0].0, hist[u][0].1))
                .flatten();
        }
        for (u, slot) in out.iter_mut().enumerate() {
            let jinv = jinvs[u / JACOBIAN_EVERY_PX];
            let xd = (u as f64 - k.cx_px - k.skew_px * yd) / k.fx_px;
            let fast = match jinv {
                Some(m) if known[u] >= 3 => {
                    // Quadratic extrapolation from the three rows above, then one chord step.
                    let [(x1, y1), (x2, y2), (x3, y3)] = hist[u];
                    let (gx, gy) = (3.0 * (x1 - x2) + x3, 3.0 * (y1 - y2) + y3);
                    let (cx, cy) = forward(&d, gx, gy);
                    let (rx, ry) = (xd - cx, yd - cy);
                    let (sx, sy) = (m[0] * rx + m[1] * ry, m[2] * rx + m[3] * ry);
                    let (x, y) = (gx + sx, gy + sy);
                    // Same expressions as the undistorted model's `normalized_to_pixel`.
                    let uu = k.fx_px * x + k.skew_px * y + k.cx_px;
                    let vv = k.fy_px * y + k.cy_px;
                    // The step's size bounds the remaining error (the chord step contracts
                    // it by far more than 2 where the Jacobian is this fresh).
                    let err_px = (sx.abs() + sy.abs()) * px_per_unit;
                    let margin = ROUNDING_MARGIN_PX + err_px;
                    // Nearest integers, and whether each coordinate is farther than the margin
                    // from a half-integer (so `round` would give the same).
                    let (nu, nv) = (nearest(uu), nearest(vv));
                    let clear = |c: f64, n: f64| c.abs() < 1e15 && 0.5 - (c - n).abs() > margin;
                    (err_px < MAX_STEP_PX && clear(uu, nu) && clear(vv, nv))
                        .then_some(((nu as i64, nv as i64), (x, y)))
                }
                _ => None,
            };
            let (cell, sol) = match fast {
                Some((p, sol)) => (Some(p), Some(sol)),
                None => {
                    exact += 1;
                    match model.pixel_to_normalized(u as f64, v as f64) {
                        Some((x, y)) => {
                            let p = Some(und.normalized_to_pixel(x, y))
                                .filter(|(uu, vv)| uu.is_finite() && vv.is_finite())
                                .map(rounded);
                            (p, Some((x, y)))
                        }
                        None => (None, None),
                    }
                }
            };
            *slot = cell;
            match sol {
                Some(p) => {
                    let h = &mut hist[u];
                    *h = [p, h[0], h[1]];
                    known[u] = known[u].saturating_add(1);
                }
                None => known[u] = 0,
            }
        }
    }
    exact
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::camera::tests::model;
    use agrinav_controller::vision::camera::PAPER_FRAME_SIZE_PX;

    /// The paper's camera at its own frame size (the renderer tests' mounting).
    fn paper() -> CameraModel {
        model(PAPER_FRAME_SIZE_PX.0, PAPER_FRAME_SIZE_PX.1)
    }

    /// The fast map gives exactly the exact per-pixel inverse's integers: the paper's lens at
    /// the default size and at odd sizes, and two stronger lenses (barrel and pincushion with
    /// tangential terms) on a wider field of view.
    #[test]
    fn lens_map_matches_the_exact_per_pixel_inverse() {
        let paper = paper();
        let mut wide = paper;
        wide.intrinsics.fx_px = 1400.0;
        wide.intrinsics.fy_px = 1405.0;
        let mut barrel = wide;
        barrel.distortion = Distortion {
            k1: -0.28,
            k2: 0.08,
            k3: 0.0,
            p1: 0.001,
            p2: -0.0015,
        };
        let mut pincushion = wide;
        pincushion.distortion = Distortion {
            k1: 0.12,
            k2: 0.02,
            k3: 0.01,
            p1: -0.003,
            p2: 0.002,
        };
        for (name, m) in [
            ("paper 640x480", paper.scaled_to(640, 480)),
            ("paper 321x239", paper.scaled_to(321, 239)),
            ("paper 97x33", paper.scaled_to(97, 33)),
            ("barrel 400x300", barrel.scaled_to(400, 300)),
            ("pincushion 333x250", pincushion.scaled_to(333, 250)),
        ] {
            let exact = lens_map_exact(&m);
            for threads in [1, 2, 3] {
                let (fast, solved_exactly) = lens_map_counted(&m, threads);
                // Three rows per band, where rounding is close (more often in small frames, where the
                // map bends more per pixel) and, for the strong lenses, in the corners where the
                // exact solver contracts slowly: the fast path does the rest.
                let share = match (name.starts_with("paper"), m.width_px >= 320) {
                    (true, true) => 50,
                    (false, _) => 10,
                    (true, false) => 5,
                };
                let most = 3 * threads * m.width_px as usize + exact.len() / share;
                assert!(
                    solved_exactly < most,
                    "{name}: {solved_exactly} solved exactly"
                );
                assert_eq!(fast.len(), exact.len(), "{name}");
                let differing = fast.iter().zip(&exact).filter(|(a, b)| a != b).count();
                assert_eq!(
                    differing, 0,
                    "{name}, {threads} threads: {differing} pixels differ"
                );
            }
            assert!(
                exact.iter().all(|p| p.is_some()),
                "{name}: whole frame valid"
            );
        }
    }

    /// With a lens whose valid region ends inside the frame, pixels outside it are `None` in
    /// both maps (the fast map falls back to the exact solver next to invalid nodes).
    #[test]
    fn lens_map_keeps_the_exact_valid_region() {
        let mut m = paper().scaled_to(200, 150);
        m.intrinsics.fx_px = 60.0;
        m.intrinsics.fy_px = 60.0;
        m.distortion = Distortion {
            k1: -0.5,
            k2: 0.0,
            k3: 0.0,
            p1: 0.0,
            p2: 0.0,
        };
        let (fast, exact) = (lens_map(&m, 2), lens_map_exact(&m));
        let invalid = exact.iter().filter(|p| p.is_none()).count();
        assert!(invalid > 0, "test lens must have an invalid region");
        assert_eq!(fast, exact);
    }
}
