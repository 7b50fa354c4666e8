//! Geometric track estimate for the heading law (Eq. 15–18): the mask's centre line, projected to
//! the ground with the camera model, fitted with a straight line in the robot frame, gives the
//! track angle β_rows and the lateral offset τ_rows.
//!
//! Conventions (robot frame, REP-103): β_rows is the angle of the track direction from the
//! robot's +x axis, CCW positive (track bending left > 0); τ_rows is the signed perpendicular
//! distance from the robot origin to the track centre line, positive when the line lies to the
//! robot's left. The paper defines both only by its Figure 7; this is our reading.

use super::camera::CameraModel;
use crate::math::Point2;

/// The track's run of set pixels on one image row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackRun {
    /// Image row.
    pub v: f64,
    /// First set column.
    pub start: usize,
    /// Last set column.
    pub end: usize,
}

/// The track's run on each sampled row, walking up from the bottom row: on each row the run
/// containing the previous centre is taken, else the run whose centre is nearest to it (ties to
/// the left), so at a Y junction one branch is followed continuously. The walk starts from the
/// frame's centre column. At most one run per sampled row.
pub fn track_runs(mask: &[u8], w: usize, h: usize, row_step: usize, out: &mut Vec<TrackRun>) {
    out.clear();
    if w == 0 || h == 0 || mask.len() < w * h {
        return;
    }
    let step = row_step.max(1);
    let mut prev = (w as f64 - 1.0) / 2.0;
    let mut y = h - 1;
    loop {
        let row = &mask[y * w..(y + 1) * w];
        let mut best: Option<(f64, TrackRun)> = None; // (distance, run)
        let mut x = next_set(row, 0);
        while x < w {
            let start = x;
            x = next_clear(row, x);
            let end = x - 1;
            x = next_set(row, x);
            let centre = (start + end) as f64 / 2.0;
            let dist = if (start as f64) <= prev && prev <= end as f64 {
                0.0
            } else {
                (centre - prev).abs()
            };
            if best.is_none_or(|(d, _)| dist < d) {
                let run = TrackRun {
                    v: y as f64,
                    start,
                    end,
                };
                best = Some((dist, run));
            }
        }
        if let Some((_, run)) = best {
            out.push(run);
            prev = (run.start + run.end) as f64 / 2.0;
        }
        if y < step {
            break;
        }
        y -= step;
    }
}

/// `0x01` in every byte.
const ONES: u64 = 0x0101_0101_0101_0101;

/// The bytes `row[x..x + 8]` as a little-endian word (byte `x` lowest), if all are in the row.
#[inline(always)]
fn word_at(row: &[u8], x: usize) -> Option<u64> {
    let b: [u8; 8] = row.get(x..x + 8)?.try_into().ok()?;
    Some(u64::from_le_bytes(b))
}

/// The first `i >= x` with `row[i] != 0`, or `row.len()`. Eight bytes per step: a word that is
/// zero has none, else its lowest nonzero byte is the answer (change, 2026-12-13: the byte-by-byte
/// scan cost ≈5 instructions per pixel of every sampled row, 0.16 M per 640×480 frame).
#[inline(always)]
fn next_set(row: &[u8], mut x: usize) -> usize {
    while let Some(v) = word_at(row, x) {
        if v != 0 {
            return x + (v.trailing_zeros() / 8) as usize;
        }
        x += 8;
    }
    while x < row.len() && row[x] == 0 {
        x += 1;
    }
    x
}

/// The first `i >= x` with `row[i] == 0`, or `row.len()`. Eight bytes per step:
/// `(v − 0x01…) & !v & 0x80…` flags the zero bytes of `v`; a borrow can only falsely flag bytes
/// above a real zero byte, so the lowest flag is exactly the first zero byte.
#[inline(always)]
fn next_clear(row: &[u8], mut x: usize) -> usize {
    while let Some(v) = word_at(row, x) {
        let zeros = v.wrapping_sub(ONES) & !v & (ONES << 7);
        if zeros != 0 {
            return x + (zeros.trailing_zeros() / 8) as usize;
        }
        x += 8;
    }
    while x < row.len() && row[x] != 0 {
        x += 1;
    }
    x
}

/// Track line fitted to ground points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackLine {
    /// τ_rows (m): signed distance from the robot origin to the line, + = line on the left.
    pub lateral_offset_m: f64,
    /// β_rows (rad): direction of the line from the robot's +x axis, CCW +, in (−π/2, π/2).
    pub track_angle_rad: f64,
    /// Ground points used.
    pub points: usize,
}

/// Ground points of the track centre line, one per run, into `ground` (cleared first).
///
/// The run's edges are widened back by the erosion radius (`radius_px`; the diamond shrinks the
/// track by that much on each side) and projected to the ground at the pixel boundaries. With both
/// edges inside the frame the centre is their midpoint; with one edge at the frame border (the
/// track runs out of view), the centre is taken `track_width_m / 2` from the visible edge, across
/// the robot's x axis; rows with no visible edge, or whose edges miss the ground, are skipped.
pub fn centre_points(
    runs: &[TrackRun],
    w: usize,
    radius_px: u32,
    track_width_m: f64,
    camera: &CameraModel,
    ground: &mut Vec<Point2>,
) {
    ground.clear();
    let r = f64::from(radius_px);
    for run in runs {
        let at_left = run.start == 0;
        let at_right = run.end + 1 >= w;
        let left = || camera.pixel_to_ground(run.start as f64 - 0.5 - r, run.v);
        let right = || camera.pixel_to_ground(run.end as f64 + 0.5 + r, run.v);
        let c = match (at_left, at_right) {
            (false, false) => left().zip(right()).map(|(a, b)| (a + b.coords) / 2.0),
            (true, false) => right().map(|b| Point2::new(b.x, b.y + track_width_m / 2.0)),
            (false, true) => left().map(|a| Point2::new(a.x, a.y - track_width_m / 2.0)),
            (true, true) => None,
        };
        if let Some(c) = c {
            ground.push(c);
        }
    }
}

/// The near part of the centre line: the leading points (ordered from the bottom row up, as
/// [`centre_points`] gives them) whose x lies within `depth_m` of the first point's.
pub fn near_part(ground: &[Point2], depth_m: f64) -> &[Point2] {
    let Some(first) = ground.first() else {
        return ground;
    };
    let end = ground
        .iter()
        .position(|p| p.x > first.x + depth_m)
        .unwrap_or(ground.len());
    &ground[..end]
}

/// The navigation point C of Fig. 7 (robot frame): the point of the track centre line at
/// distance `lookahead_m` (l_AC) from the robot origin, ahead of it.
///
/// Departure from the paper: Eq. (16)-(17) locate C from a straight-track model (C lies
/// `l_AC − vΔt` along a line of direction β_rows at offset τ_rows). We measure it instead: C is
/// interpolated on the centre-line points `ground` (nearest first), so that on a bend C lies on
/// the bend, where the model's straight line would put it off the track. When the nearest visible
/// point is already farther than `lookahead_m` (the camera does not see that close), C is found
/// by going back from that point along `line`'s direction (the near-part fit, i.e. the paper's
/// straight-track model), or is that point itself when the line never comes that near (the
/// robot is more than l_AC off the track: aiming at the foot of the perpendicular would turn it
/// across the track and the narrow camera view would lose it); when every visible point is
/// nearer, the farthest one is used.
pub fn navigation_point(ground: &[Point2], line: &TrackLine, lookahead_m: f64) -> Option<Point2> {
    let first = *ground.first()?;
    let l2 = lookahead_m * lookahead_m;
    if first.coords.norm_squared() >= l2 {
        // Back from the nearest point along the fitted direction to distance l: the nearer root
        // of |p − s d| = l, s ≥ 0 (continuous with the interpolated C as |p| passes l); p itself
        // when the line never comes that near.
        let (sin_b, cos_b) = line.track_angle_rad.sin_cos();
        let d = crate::math::Vector2::new(cos_b, sin_b);
        let pd = first.coords.dot(&d);
        let disc = pd * pd - first.coords.norm_squared() + l2;
        if disc < 0.0 {
            return Some(first);
        }
        return Some(first - d * (pd - disc.sqrt()).max(0.0));
    }
    for pair in ground.windows(2) {
        let (p0, p1) = (pair[0], pair[1]);
        if p1.coords.norm_squared() < l2 {
            continue;
        }
        // |p0 + t (p1 − p0)| = l with |p0| < l <= |p1|: the root in (0, 1].
        let d = p1 - p0;
        let (a, b, c) = (
            d.norm_squared(),
            2.0 * p0.coords.dot(&d),
            p0.coords.norm_squared() - l2,
        );
        let t = if a > 0.0 {
            ((-b + (b * b - 4.0 * a * c).max(0.0).sqrt()) / (2.0 * a)).clamp(0.0, 1.0)
        } else {
            1.0
        };
        return Some(p0 + d * t);
    }
    ground.last().copied()
}

/// Fits a straight line to ground points by total least squares (the principal axis of their
/// scatter, so a track that runs across the view is fitted as well as one that runs up it):
/// β = direction of the axis, taken forward (x ≥ 0); τ = signed distance from the robot origin,
/// + = line on the left. `None` with fewer than two points or no spread.
pub fn fit_track(ground: &[Point2]) -> Option<TrackLine> {
    let n = ground.len();
    if n < 2 {
        return None;
    }
    let nf = n as f64;
    let mx = ground.iter().map(|p| p.x).sum::<f64>() / nf;
    let my = ground.iter().map(|p| p.y).sum::<f64>() / nf;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in ground {
        let (dx, dy) = (p.x - mx, p.y - my);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    if sxx + syy <= 1e-12 {
        return None;
    }
    // Major axis of the 2x2 scatter matrix: angle ½·atan2(2 sxy, sxx − syy), in (−π/2, π/2].
    let beta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let (sin_b, cos_b) = beta.sin_cos();
    Some(TrackLine {
        lateral_offset_m: my * cos_b - mx * sin_b,
        track_angle_rad: beta,
        points: n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::camera::{Distortion, Intrinsics, Mounting};

    /// The byte-by-byte scans the word-wise ones replace.
    fn next_set_bytewise(row: &[u8], x: usize) -> usize {
        (x..row.len()).find(|&i| row[i] != 0).unwrap_or(row.len())
    }
    fn next_clear_bytewise(row: &[u8], x: usize) -> usize {
        (x..row.len()).find(|&i| row[i] == 0).unwrap_or(row.len())
    }

    #[test]
    fn word_scans_equal_byte_scans() {
        // Rows of every length around the word size, runs of all lengths, nonzero bytes of every
        // kind (0x01, 0x80, 0xff: the borrow trick must not be fooled), from every start.
        let mut state = 0x1357_9bdf_u32;
        for len in 0..40usize {
            for density in [0u32, 30, 128, 220, 256] {
                let row: Vec<u8> = (0..len)
                    .map(|_| {
                        state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                        if (state >> 24) < density {
                            [1u8, 0x80, 0xff, 0x7f, 2][(state % 5) as usize]
                        } else {
                            0
                        }
                    })
                    .collect();
                for x in 0..=len + 1 {
                    let x = x.min(len);
                    assert_eq!(next_set(&row, x), next_set_bytewise(&row, x), "{row:?} {x}");
                    assert_eq!(
                        next_clear(&row, x),
                        next_clear_bytewise(&row, x),
                        "{row:?} {x}"
                    );
                }
            }
        }
    }

    /// `track_runs` by its definition, byte by byte: every run of set bytes of the row, the one
    /// holding the previous centre or else with the nearest centre, the first of equals.
    fn track_runs_bytewise(mask: &[u8], w: usize, h: usize, step: usize) -> Vec<TrackRun> {
        let mut out = Vec::new();
        let mut prev = (w as f64 - 1.0) / 2.0;
        for y in (0..h).rev().step_by(step) {
            let row = &mask[y * w..(y + 1) * w];
            let starts = (0..w).filter(|&x| row[x] != 0 && (x == 0 || row[x - 1] == 0));
            let runs = starts.map(|s| (s, (s..w).take_while(|&x| row[x] != 0).count() + s - 1));
            let dist = |&(s, e): &(usize, usize)| {
                let inside = s as f64 <= prev && prev <= e as f64;
                if inside {
                    0.0
                } else {
                    ((s + e) as f64 / 2.0 - prev).abs()
                }
            };
            if let Some((start, end)) = runs.min_by(|a, b| dist(a).total_cmp(&dist(b))) {
                out.push(TrackRun {
                    v: y as f64,
                    start,
                    end,
                });
                prev = (start + end) as f64 / 2.0;
            }
        }
        out
    }

    #[test]
    fn track_runs_equal_the_bytewise_walk() {
        let mut state = 0x2468_ace0_u32;
        let mut out = Vec::new();
        for &(w, h) in &[
            (1usize, 1usize),
            (7, 5),
            (8, 3),
            (9, 9),
            (64, 20),
            (100, 31),
            (640, 12),
        ] {
            for density in [40u32, 160, 250] {
                // Horizontal runs: a pixel copies its left neighbour most of the time.
                let mut mask = vec![0u8; w * h];
                for i in 0..w * h {
                    state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                    let keep = i % w > 0 && (state >> 28) < 13;
                    mask[i] = if keep {
                        mask[i - 1]
                    } else {
                        u8::from((state >> 24) < density) * [1u8, 0xff, 0x80][(state % 3) as usize]
                    };
                }
                for step in [1usize, 3, 10] {
                    track_runs(&mask, w, h, step, &mut out);
                    assert_eq!(
                        out,
                        track_runs_bytewise(&mask, w, h, step),
                        "{w}x{h} {density} {step}"
                    );
                }
            }
        }
    }

    #[test]
    fn centre_line_follows_the_run_under_the_previous_centre() {
        // 9x3: bottom row run 2..=6 (centre 4); middle row two runs 0..=1 and 5..=8:
        // prev 4 is in neither; centres 0.5 (dist 3.5) and 6.5 (dist 2.5) -> 6.5.
        let mask = [
            0, 0, 0, 0, 0, 0, 1, 1, 1, //
            1, 1, 0, 0, 0, 1, 1, 1, 1, //
            0, 0, 1, 1, 1, 1, 1, 0, 0,
        ];
        let mut out = Vec::new();
        track_runs(&mask, 9, 3, 1, &mut out);
        let got: Vec<(usize, usize)> = out.iter().map(|r| (r.start, r.end)).collect();
        assert_eq!(got, vec![(2, 6), (5, 8), (6, 8)]);
    }

    #[test]
    fn fit_recovers_a_ground_line() {
        let k = Intrinsics {
            fx_px: 400.0,
            fy_px: 400.0,
            cx_px: 319.5,
            cy_px: 239.5,
            skew_px: 0.0,
        };
        let m = Mounting {
            height_m: 0.5,
            pitch_rad: 0.6,
            x_m: 0.1,
            y_m: 0.0,
        };
        let cam = CameraModel::new(640, 480, k, Distortion::default(), m).unwrap();
        // Line y = 0.1 + 0.2 x on the ground.
        let pts: Vec<Point2> = (0..10)
            .map(|i| {
                let x = 0.8 + 0.1 * f64::from(i);
                Point2::new(x, 0.1 + 0.2 * x)
            })
            .collect();
        let line = fit_track(&pts).unwrap();
        let beta = 0.2f64.atan();
        assert!((line.track_angle_rad - beta).abs() < 1e-12);
        assert!((line.lateral_offset_m - 0.1 * beta.cos()).abs() < 1e-12);
        assert!(fit_track(&pts[..1]).is_none());
        // Edges: a run whose boundaries project to y = ±0.1 at x = 1 has its centre at y = 0;
        // with the left edge at the frame border the centre is 0.35/2 left of the right edge.
        let (ul, v) = cam.ground_to_pixel(Point2::new(1.0, 0.1)).unwrap();
        let (ur, _) = cam.ground_to_pixel(Point2::new(1.0, -0.1)).unwrap();
        let run = TrackRun {
            v,
            start: (ul + 0.5) as usize,
            end: (ur - 0.5) as usize,
        };
        let mut g = Vec::new();
        centre_points(&[run], 640, 0, 0.35, &cam, &mut g);
        assert!(g[0].y.abs() < 0.01, "{:?}", g[0]);
        centre_points(&[TrackRun { start: 0, ..run }], 640, 0, 0.35, &cam, &mut g);
        assert!((g[0].y - (0.175 - 0.1)).abs() < 0.01, "{:?}", g[0]);
        centre_points(
            &[TrackRun {
                start: 0,
                end: 639,
                v,
            }],
            640,
            0,
            0.35,
            &cam,
            &mut g,
        );
        assert!(g.is_empty());
    }

    #[test]
    fn total_least_squares_fits_a_track_running_across_the_view() {
        // A line at 80° through (1, 0): y-on-x regression would be ill-conditioned here.
        let b = 80f64.to_radians();
        let pts: Vec<Point2> = (0..8)
            .map(|i| {
                let s = -0.2 + 0.05 * f64::from(i);
                Point2::new(1.0 + s * b.cos(), s * b.sin())
            })
            .collect();
        let line = fit_track(&pts).unwrap();
        assert!((line.track_angle_rad - b).abs() < 1e-9, "{line:?}");
        // Distance from the origin to the line, line on the right (below the origin's left).
        assert!((line.lateral_offset_m + b.sin()).abs() < 1e-9, "{line:?}");
    }

    #[test]
    fn near_part_keeps_the_leading_points_within_the_depth() {
        let pts: Vec<Point2> = (0..10)
            .map(|i| Point2::new(0.7 + 0.1 * f64::from(i), 0.0))
            .collect();
        assert_eq!(near_part(&pts, 0.35).len(), 4);
        assert_eq!(near_part(&pts, 5.0).len(), 10);
        assert!(near_part(&[], 0.5).is_empty());
    }

    #[test]
    fn navigation_point_lies_on_the_centre_line_at_the_look_ahead() {
        // A bend: the centre line is the circle of radius 1 round (0, 1) (left turn), seen from
        // 0.6 m on; C at l = 0.9 must lie on the circle at distance 0.9, not on a fitted line.
        let pts: Vec<Point2> = (0..20)
            .map(|i| {
                let a = 0.6 + 0.05 * f64::from(i); // arc length from the robot
                Point2::new(a.sin(), 1.0 - a.cos())
            })
            .collect();
        let line = fit_track(near_part(&pts, 0.5)).unwrap();
        let c = navigation_point(&pts, &line, 0.9).unwrap();
        assert!((c.coords.norm() - 0.9).abs() < 1e-9, "{c:?}");
        let on_circle = (c.x * c.x + (c.y - 1.0) * (c.y - 1.0)).sqrt();
        assert!(
            (on_circle - 1.0).abs() < 2e-3,
            "{c:?} is {on_circle} from the centre"
        );
        // Nearer than the first visible point: back along the fitted direction, at distance l.
        let straight: Vec<Point2> = (0..10)
            .map(|i| Point2::new(0.7 + 0.1 * f64::from(i), 0.1))
            .collect();
        let line = fit_track(&straight).unwrap();
        let c = navigation_point(&straight, &line, 0.5).unwrap();
        assert!(
            (c.coords.norm() - 0.5).abs() < 1e-9 && (c.y - 0.1).abs() < 1e-9,
            "{c:?}"
        );
        // A line that never comes that near: its nearest visible point.
        let far: Vec<Point2> = straight.iter().map(|p| Point2::new(p.x, 0.8)).collect();
        let line = fit_track(&far).unwrap();
        assert_eq!(navigation_point(&far, &line, 0.5), Some(far[0]));
        // All visible points nearer than l: the farthest.
        assert_eq!(
            navigation_point(&straight, &line, 5.0),
            straight.last().copied()
        );
        assert_eq!(navigation_point(&[], &line, 0.5), None);
    }
}
