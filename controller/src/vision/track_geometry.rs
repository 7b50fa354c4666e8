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
        let mut x = 0;
        while x < w {
            if row[x] == 0 {
                x += 1;
                continue;
            }
            let start = x;
            while x < w && row[x] != 0 {
                x += 1;
            }
            let end = x - 1;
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

/// Fits y = a + b·x by least squares to ground points: β = atan(b), τ = a·cos β. `None` with
/// fewer than two points or no spread along x.
pub fn fit_track(ground: &[Point2]) -> Option<TrackLine> {
    let n = ground.len();
    if n < 2 {
        return None;
    }
    let nf = n as f64;
    let mx = ground.iter().map(|p| p.x).sum::<f64>() / nf;
    let my = ground.iter().map(|p| p.y).sum::<f64>() / nf;
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for p in ground {
        sxx += (p.x - mx) * (p.x - mx);
        sxy += (p.x - mx) * (p.y - my);
    }
    if sxx <= 1e-12 {
        return None;
    }
    let b = sxy / sxx;
    let a = my - b * mx;
    let beta = b.atan();
    Some(TrackLine {
        lateral_offset_m: a * beta.cos(),
        track_angle_rad: beta,
        points: n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::camera::{Distortion, Intrinsics, Mounting};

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
}
