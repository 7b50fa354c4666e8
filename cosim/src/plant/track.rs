//! The guide track: a centre-line polyline of constant width (the paper's 0.35 m tape, Table 4)
//! with its own colour, and the queries the metrics and the camera renderer ask of it.
//!
//! A track is built either from a list of points or from a chain of straight and circular-arc
//! pieces (arcs are sampled into short chords, each chord tagged as "curved" so that the metrics
//! can tell straights from turns, as Fig. 15 does).

use agrinav_controller::math::wrap_angle_rad;
use serde::{Deserialize, Serialize};

/// Largest angle one chord of a sampled arc may turn (rad): 2°, so the chord deviates from the
/// true arc by at most r·(1 − cos 1°) ≈ 0.15 mm per metre of radius.
pub const ARC_CHORD_MAX_ANGLE_RAD: f64 = 2.0 * std::f64::consts::PI / 180.0;

/// One piece of a track built by [`Track::from_pieces`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum TrackPiece {
    /// Straight ahead for `length_m`.
    Straight {
        /// Length (m, > 0).
        length_m: f64,
    },
    /// A circular arc of `radius_m`, turning by `angle_deg` (positive = left/CCW, negative =
    /// right/CW).
    Arc {
        /// Radius (m, > 0).
        radius_m: f64,
        /// Signed turn angle (degrees, non-zero).
        angle_deg: f64,
    },
}

/// Why a track cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrackError {
    /// Fewer than two distinct points.
    #[error("track needs at least two distinct points, got {0}")]
    TooShort(usize),
    /// A coordinate or piece parameter is NaN/inf or out of range.
    #[error("track {what}: {reason}")]
    Invalid {
        /// Which value.
        what: String,
        /// What is wrong with it.
        reason: String,
    },
}

/// Where a point lies relative to the track centre line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackProjection {
    /// Distance along the centre line from its start to the foot point (m).
    pub station_m: f64,
    /// Signed distance from the centre line, positive to the left of the direction of travel (m).
    pub left_offset_m: f64,
    /// Direction of the centre line at the foot point (rad, world frame, CCW from +x).
    pub heading_rad: f64,
    /// Index of the edge the foot point lies on.
    pub edge: usize,
    /// True when that edge is a straight piece (not a chord of an arc).
    pub on_straight: bool,
    /// Distance along the centre line since the end of the last curved edge before the foot
    /// point (m); `f64::INFINITY` when no curve precedes it.
    pub since_curve_m: f64,
}

/// A guide track: centre line, width and colour.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    points: Vec<[f64; 2]>,
    /// Cumulative length at each point (m).
    stations_m: Vec<f64>,
    /// Per edge: true when the edge is a chord of an arc.
    curved: Vec<bool>,
    /// Per edge: station where the last curved edge before (or at) it ended.
    last_curve_end_m: Vec<f64>,
    /// Tape width (m).
    pub width_m: f64,
    /// Tape colour (sRGB).
    pub rgb: [u8; 3],
}

fn finite2(p: [f64; 2]) -> bool {
    p[0].is_finite() && p[1].is_finite()
}

impl Track {
    /// A track through `points` (m, world frame); every edge counts as straight.
    pub fn from_points(
        points: &[[f64; 2]],
        width_m: f64,
        rgb: [u8; 3],
    ) -> Result<Self, TrackError> {
        Self::build(points.to_vec(), None, width_m, rgb)
    }

    /// A track from `start` (x, y, heading in rad) followed by `pieces`.
    pub fn from_pieces(
        start: [f64; 3],
        pieces: &[TrackPiece],
        width_m: f64,
        rgb: [u8; 3],
    ) -> Result<Self, TrackError> {
        if !start.iter().all(|v| v.is_finite()) {
            return Err(TrackError::Invalid {
                what: "start".into(),
                reason: format!("must be finite, got {start:?}"),
            });
        }
        let (mut x, mut y, mut h) = (start[0], start[1], start[2]);
        let mut points = vec![[x, y]];
        let mut curved = Vec::new();
        for (i, piece) in pieces.iter().enumerate() {
            match *piece {
                TrackPiece::Straight { length_m } => {
                    if !(length_m.is_finite() && length_m > 0.0) {
                        return Err(TrackError::Invalid {
                            what: format!("pieces[{i}].length_m"),
                            reason: format!("must be finite and > 0, got {length_m}"),
                        });
                    }
                    x += length_m * h.cos();
                    y += length_m * h.sin();
                    points.push([x, y]);
                    curved.push(false);
                }
                TrackPiece::Arc {
                    radius_m,
                    angle_deg,
                } => {
                    if !(radius_m.is_finite() && radius_m > 0.0) {
                        return Err(TrackError::Invalid {
                            what: format!("pieces[{i}].radius_m"),
                            reason: format!("must be finite and > 0, got {radius_m}"),
                        });
                    }
                    if !(angle_deg.is_finite() && angle_deg != 0.0 && angle_deg.abs() <= 360.0) {
                        return Err(TrackError::Invalid {
                            what: format!("pieces[{i}].angle_deg"),
                            reason: format!(
                                "must be finite, non-zero, within ±360, got {angle_deg}"
                            ),
                        });
                    }
                    let total = angle_deg.to_radians();
                    let n = (total.abs() / ARC_CHORD_MAX_ANGLE_RAD).ceil().max(1.0) as usize;
                    let sign = total.signum();
                    // Centre of the turn, to the left (sign > 0) or right of the heading.
                    let cx = x - sign * radius_m * h.sin();
                    let cy = y + sign * radius_m * h.cos();
                    let h0 = h;
                    for k in 1..=n {
                        let hk = h0 + total * k as f64 / n as f64;
                        let px = cx + sign * radius_m * hk.sin();
                        let py = cy - sign * radius_m * hk.cos();
                        points.push([px, py]);
                        curved.push(true);
                    }
                    h = h0 + total;
                    let last = points[points.len() - 1];
                    x = last[0];
                    y = last[1];
                }
            }
        }
        Self::build(points, Some(curved), width_m, rgb)
    }

    fn build(
        points: Vec<[f64; 2]>,
        curved: Option<Vec<bool>>,
        width_m: f64,
        rgb: [u8; 3],
    ) -> Result<Self, TrackError> {
        if !(width_m.is_finite() && width_m > 0.0) {
            return Err(TrackError::Invalid {
                what: "width_m".into(),
                reason: format!("must be finite and > 0, got {width_m}"),
            });
        }
        if let Some(i) = points.iter().position(|p| !finite2(*p)) {
            return Err(TrackError::Invalid {
                what: format!("points[{i}]"),
                reason: format!("must be finite, got {:?}", points[i]),
            });
        }
        // Drop repeated points (zero-length edges have no direction).
        let mut pts: Vec<[f64; 2]> = Vec::with_capacity(points.len());
        let mut flags: Vec<bool> = Vec::with_capacity(points.len());
        for (i, p) in points.iter().enumerate() {
            if let Some(q) = pts.last()
                && (p[0] - q[0]).hypot(p[1] - q[1]) < 1e-9
            {
                continue;
            }
            if i > 0 {
                flags.push(curved.as_ref().map(|c| c[i - 1]).unwrap_or(false));
            }
            pts.push(*p);
        }
        if pts.len() < 2 {
            return Err(TrackError::TooShort(pts.len()));
        }
        let mut stations = Vec::with_capacity(pts.len());
        let mut s = 0.0;
        stations.push(0.0);
        for w in pts.windows(2) {
            s += (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
            stations.push(s);
        }
        let mut last_curve_end = Vec::with_capacity(flags.len());
        let mut end = f64::NEG_INFINITY;
        for (e, &c) in flags.iter().enumerate() {
            if c {
                end = stations[e + 1];
            }
            last_curve_end.push(end);
        }
        Ok(Track {
            points: pts,
            stations_m: stations,
            curved: flags,
            last_curve_end_m: last_curve_end,
            width_m,
            rgb,
        })
    }

    /// Centre-line vertices (m).
    pub fn points(&self) -> &[[f64; 2]] {
        &self.points
    }

    /// Number of edges.
    pub fn edge_count(&self) -> usize {
        self.points.len() - 1
    }

    /// True when edge `e` is a chord of an arc.
    pub fn is_curved(&self, e: usize) -> bool {
        self.curved[e]
    }

    /// Total centre-line length (m).
    pub fn length_m(&self) -> f64 {
        *self.stations_m.last().unwrap_or(&0.0)
    }

    /// Start pose of the track: first point and direction of the first edge (x, y, heading).
    pub fn start_pose(&self) -> [f64; 3] {
        let (a, b) = (self.points[0], self.points[1]);
        [a[0], a[1], (b[1] - a[1]).atan2(b[0] - a[0])]
    }

    /// The point at `station_m` along the centre line (clamped to the ends) and the heading there.
    pub fn point_at(&self, station_m: f64) -> [f64; 3] {
        let s = station_m.clamp(0.0, self.length_m());
        let e = match self
            .stations_m
            .binary_search_by(|v| v.partial_cmp(&s).unwrap_or(std::cmp::Ordering::Less))
        {
            Ok(i) => i.min(self.edge_count() - 1),
            Err(i) => (i.max(1) - 1).min(self.edge_count() - 1),
        };
        let (a, b) = (self.points[e], self.points[e + 1]);
        let len = self.stations_m[e + 1] - self.stations_m[e];
        let t = ((s - self.stations_m[e]) / len).clamp(0.0, 1.0);
        [
            a[0] + t * (b[0] - a[0]),
            a[1] + t * (b[1] - a[1]),
            (b[1] - a[1]).atan2(b[0] - a[0]),
        ]
    }

    /// Projects `p` onto the nearest point of the centre line. Ties go to the lowest edge index,
    /// so the answer is deterministic. At a vertex joining two edges, the heading is the one of the
    /// edge whose foot point is nearest.
    pub fn project(&self, p: [f64; 2]) -> TrackProjection {
        self.project_between(p, f64::NEG_INFINITY, f64::INFINITY)
    }

    /// Like [`Track::project`], but only onto edges that overlap stations `[lo_m, hi_m]`: a robot
    /// that strays between two alleys of an orchard stays on the alley it was following instead
    /// of jumping to the nearer one. Falls back to all edges when none overlaps.
    pub fn project_between(&self, p: [f64; 2], lo_m: f64, hi_m: f64) -> TrackProjection {
        let overlaps = |e: usize| self.stations_m[e + 1] >= lo_m && self.stations_m[e] <= hi_m;
        if !(0..self.edge_count()).any(overlaps) {
            return self.project_between(p, f64::NEG_INFINITY, f64::INFINITY);
        }
        let mut best_e = 0usize;
        let mut best_d2 = f64::INFINITY;
        let mut best_t = 0.0;
        for e in (0..self.edge_count()).filter(|&e| overlaps(e)) {
            let (a, b) = (self.points[e], self.points[e + 1]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let len2 = dx * dx + dy * dy;
            let t = (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0);
            let (fx, fy) = (a[0] + t * dx, a[1] + t * dy);
            let d2 = (p[0] - fx).powi(2) + (p[1] - fy).powi(2);
            if d2 < best_d2 {
                best_d2 = d2;
                best_e = e;
                best_t = t;
            }
        }
        let (a, b) = (self.points[best_e], self.points[best_e + 1]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len = dx.hypot(dy);
        let heading = dy.atan2(dx);
        // Signed offset: cross product of the edge direction with (p - a), positive to the left.
        let left = (dx * (p[1] - a[1]) - dy * (p[0] - a[0])) / len;
        let station = self.stations_m[best_e] + best_t * len;
        let curve_end = self.last_curve_end_m[best_e];
        TrackProjection {
            station_m: station,
            left_offset_m: left,
            heading_rad: heading,
            edge: best_e,
            on_straight: !self.curved[best_e],
            since_curve_m: if curve_end.is_finite() {
                (station - curve_end).max(0.0)
            } else {
                f64::INFINITY
            },
        }
    }

    /// Heading deviation of a robot heading from the track direction at `proj` (rad, wrapped).
    pub fn heading_error_rad(proj: &TrackProjection, robot_heading_rad: f64) -> f64 {
        wrap_angle_rad(robot_heading_rad - proj.heading_rad)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BLUE: [u8; 3] = [30, 80, 200];

    #[test]
    fn straight_projection_signs() {
        let t = Track::from_points(&[[0.0, 0.0], [10.0, 0.0]], 0.35, BLUE).unwrap();
        let p = t.project([3.0, 0.2]);
        assert!((p.station_m - 3.0).abs() < 1e-12);
        assert!((p.left_offset_m - 0.2).abs() < 1e-12);
        assert_eq!(p.heading_rad, 0.0);
        assert!(p.on_straight);
        assert_eq!(p.since_curve_m, f64::INFINITY);
        assert!((t.project([3.0, -0.1]).left_offset_m + 0.1).abs() < 1e-12);
    }

    #[test]
    fn arc_pieces_end_where_geometry_says() {
        // 1 m straight, then a right quarter turn of radius 0.5 m, then 1 m straight.
        let t = Track::from_pieces(
            [0.0, 0.0, 0.0],
            &[
                TrackPiece::Straight { length_m: 1.0 },
                TrackPiece::Arc {
                    radius_m: 0.5,
                    angle_deg: -90.0,
                },
                TrackPiece::Straight { length_m: 1.0 },
            ],
            0.35,
            BLUE,
        )
        .unwrap();
        let end = *t.points().last().unwrap();
        assert!((end[0] - 1.5).abs() < 1e-9, "{end:?}");
        assert!((end[1] + 1.5).abs() < 1e-9, "{end:?}");
        // Chord length slightly below the arc length π/4.
        let arc = t.length_m() - 2.0;
        assert!(arc < std::f64::consts::FRAC_PI_4 && arc > std::f64::consts::FRAC_PI_4 - 1e-3);
        // A point on the final straight heading -y; 0.1 m to its left is +x.
        let p = t.project([1.6, -1.0]);
        assert!(p.on_straight);
        assert!((p.heading_rad + std::f64::consts::FRAC_PI_2).abs() < 1e-9);
        assert!((p.left_offset_m - 0.1).abs() < 1e-9);
        assert!((p.since_curve_m - 0.5).abs() < 1e-9, "{p:?}");
        // Inside the turn.
        let q = t.project([1.0 + 0.5 * (0.7f64).sin(), -0.5 + 0.5 * (0.7f64).cos()]);
        assert!(!q.on_straight);
    }

    #[test]
    fn windowed_projection_stays_on_its_alley() {
        // A U: out along y = 0, back along y = 3.
        let t = Track::from_points(
            &[[0.0, 0.0], [10.0, 0.0], [10.0, 3.0], [0.0, 3.0]],
            0.35,
            BLUE,
        )
        .unwrap();
        let p = [5.0, 1.6];
        assert!(t.project(p).station_m > 13.0);
        let near = t.project_between(p, 3.0, 7.0);
        assert!((near.station_m - 5.0).abs() < 1e-12);
        assert!((near.left_offset_m - 1.6).abs() < 1e-12);
        // A window beyond the track falls back to all edges.
        assert_eq!(t.project_between(p, 100.0, 101.0), t.project(p));
    }

    #[test]
    fn point_at_and_start_pose() {
        let t = Track::from_points(&[[0.0, 0.0], [0.0, 2.0], [2.0, 2.0]], 0.35, BLUE).unwrap();
        assert_eq!(t.start_pose(), [0.0, 0.0, std::f64::consts::FRAC_PI_2]);
        let p = t.point_at(3.0);
        assert!((p[0] - 1.0).abs() < 1e-12 && (p[1] - 2.0).abs() < 1e-12 && p[2] == 0.0);
        assert_eq!(t.point_at(99.0)[0], 2.0);
        assert_eq!(t.point_at(-1.0)[1], 0.0);
    }

    #[test]
    fn bad_tracks_are_typed_errors() {
        assert_eq!(
            Track::from_points(&[[1.0, 1.0], [1.0, 1.0]], 0.35, BLUE),
            Err(TrackError::TooShort(1))
        );
        assert!(matches!(
            Track::from_points(&[[0.0, 0.0], [f64::NAN, 1.0]], 0.35, BLUE),
            Err(TrackError::Invalid { .. })
        ));
        assert!(matches!(
            Track::from_points(&[[0.0, 0.0], [1.0, 1.0]], -1.0, BLUE),
            Err(TrackError::Invalid { .. })
        ));
        let e = Track::from_pieces(
            [0.0; 3],
            &[TrackPiece::Arc {
                radius_m: 0.0,
                angle_deg: 90.0,
            }],
            0.35,
            BLUE,
        )
        .unwrap_err();
        assert!(e.to_string().contains("pieces[0].radius_m"), "{e}");
    }
}
