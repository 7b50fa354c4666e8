//! Inflation of danger circles and the polar histogram with the binary H(i) of Eq. (12).

use super::PlannerConfig;
use crate::geometry::DangerCircle;
use crate::math::{Point2, Real, wrap_angle_rad};
use std::f64::consts::{FRAC_PI_2, TAU};

/// A danger circle grown by half the robot width plus the safety margin (robot frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InflatedObstacle {
    /// Centre (m).
    pub center: Point2,
    /// Inflated radius (m).
    pub radius_m: Real,
}

/// §3.3.1 step (1): "the radius is expanded ... to half the width of the robot"; we add
/// `safety_margin_m` on top (departure: the paper has no margin, its threshold T plays that role
/// only straight ahead). The robot can then be planned as a point.
pub fn inflate(
    circle: &DangerCircle,
    robot_width_m: Real,
    safety_margin_m: Real,
) -> InflatedObstacle {
    InflatedObstacle {
        center: circle.center,
        radius_m: circle.radius_m + 0.5 * robot_width_m + safety_margin_m,
    }
}

impl InflatedObstacle {
    /// Clearance (m) along the ray from the robot at `angle_rad` to this circle, `None` if the ray
    /// misses it or it lies behind; 0 if the robot is inside and the ray does not point away.
    pub fn ray_clearance(&self, angle_rad: Real) -> Option<Real> {
        self.clearance_at_offset(wrap_angle_rad(angle_rad - self.bearing()).abs())
    }

    /// Bearing of the centre from the robot (rad).
    pub fn bearing(&self) -> Real {
        self.center.y.atan2(self.center.x)
    }

    /// Clearance along a ray `phi` (≥ 0) away from the bearing.
    fn clearance_at_offset(&self, phi: Real) -> Option<Real> {
        RayGeometry::of(self).clearance(phi)
    }
}

/// What the ray clearance of one inflated obstacle depends on, computed once per obstacle (the
/// histogram asks every sector).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct RayGeometry {
    /// Bearing of the centre (rad).
    bearing: Real,
    /// Distance to the centre (m).
    d: Real,
    /// Inflated radius (m).
    r: Real,
    /// Half the angle the circle subtends, `asin(r / d)` (only used when `d > r`).
    half_rad: Real,
}

impl RayGeometry {
    fn of(o: &InflatedObstacle) -> Self {
        let d = o.center.coords.norm();
        let r = o.radius_m;
        RayGeometry {
            bearing: o.bearing(),
            d,
            r,
            half_rad: if d <= r { 0.0 } else { (r / d).asin() },
        }
    }

    /// Clearance along a ray `phi` (≥ 0) away from the bearing.
    fn clearance(&self, phi: Real) -> Option<Real> {
        let (d, r) = (self.d, self.r);
        if d <= r {
            return (phi <= FRAC_PI_2).then_some(0.0);
        }
        if phi > self.half_rad {
            return None;
        }
        let s = d * phi.sin();
        Some((d * phi.cos() - (r * r - s * s).max(0.0).sqrt()).max(0.0))
    }
}

/// One sector of the polar histogram.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sector {
    /// Direction of the sector's centre (rad, robot frame, CCW; sector 0 is straight ahead).
    pub center_rad: Real,
    /// l(i): clearance to the nearest inflated obstacle in the sector (m); `None` = nothing there
    /// (the paper's l(i) = 0).
    pub distance_m: Option<Real>,
    /// H(i) of Eq. (12): true (1) when the sector is impassable.
    pub blocked: bool,
    /// True when nothing lies within the look-ahead in this sector.
    pub clear: bool,
}

/// The 360° polar histogram (Fig. 6b) with its reusable sector buffer.
#[derive(Debug, Clone, Default)]
pub struct PolarHistogram {
    /// Sectors in CCW order from straight ahead.
    pub sectors: Vec<Sector>,
    /// Sector width (rad).
    pub width_rad: Real,
    /// Per-obstacle ray geometry of the last build (scratch).
    geometry: Vec<RayGeometry>,
}

/// Eq. (12): `H(i) = 1` if `l(i) ≤ T` and there is an obstacle in sector `i`, else 0.
/// The paper encodes "no obstacle" as `l(i) = 0`; we use `None`, so that a robot already touching
/// an inflated obstacle (`l = 0`) is blocked rather than free.
pub fn eq12_blocked(distance_m: Option<Real>, threshold_m: Real) -> bool {
    distance_m.is_some_and(|l| l <= threshold_m)
}

impl PolarHistogram {
    /// Builds the histogram of `obstacles` (robot frame): for each sector, the smallest ray
    /// clearance within it (exact for circles: the ray nearest the obstacle's bearing).
    pub fn build(&mut self, cfg: &PlannerConfig, obstacles: &[InflatedObstacle]) {
        let n = cfg.sector_count().max(1);
        let w = TAU / n as Real;
        self.width_rad = w;
        self.sectors.clear();
        self.geometry.clear();
        self.geometry.extend(obstacles.iter().map(RayGeometry::of));
        for i in 0..n {
            let center = wrap_angle_rad(i as Real * w);
            let mut best: Option<Real> = None;
            for g in &self.geometry {
                let off = wrap_angle_rad(g.bearing - center).abs();
                let phi = (off - 0.5 * w).max(0.0);
                if let Some(l) = g.clearance(phi) {
                    best = Some(best.map_or(l, |b: Real| b.min(l)));
                }
            }
            self.sectors.push(Sector {
                center_rad: center,
                distance_m: best,
                blocked: eq12_blocked(best, cfg.threshold_m),
                clear: best.is_none_or(|l| l > cfg.lookahead_m),
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ray_clearance_by_hand() {
        // Circle radius 0.5 at (2, 0): straight ahead the clearance is 1.5.
        let o = InflatedObstacle {
            center: Point2::new(2.0, 0.0),
            radius_m: 0.5,
        };
        assert!((o.ray_clearance(0.0).unwrap() - 1.5).abs() < 1e-12);
        // Tangent ray at asin(0.5/2): clearance √(4 − 0.25).
        let a = (0.25f64).asin();
        assert!((o.ray_clearance(a - 1e-12).unwrap() - 3.75f64.sqrt()).abs() < 1e-5);
        assert!(o.ray_clearance(a + 1e-6).is_none());
        assert!(o.ray_clearance(std::f64::consts::PI).is_none());
        // Inside: 0 towards, nothing away.
        let inside = InflatedObstacle {
            center: Point2::new(0.1, 0.0),
            radius_m: 0.5,
        };
        assert_eq!(inside.ray_clearance(0.3), Some(0.0));
        assert_eq!(inside.ray_clearance(3.0), None);
    }

    #[test]
    fn eq12_by_hand() {
        assert!(!eq12_blocked(None, 0.2));
        assert!(eq12_blocked(Some(0.2), 0.2));
        assert!(eq12_blocked(Some(0.0), 0.2));
        assert!(!eq12_blocked(Some(0.21), 0.2));
    }

    #[test]
    fn histogram_marks_the_sectors_of_an_obstacle() {
        let cfg = PlannerConfig::default();
        // Danger circle r = 0.1 at 1 m straight ahead, inflated by 0.225 + 0.1 -> 0.425.
        let c = DangerCircle {
            center: Point2::new(1.0, 0.0),
            radius_m: 0.1,
            diameter_m: 0.2,
        };
        let o = inflate(&c, 0.45, 0.10);
        assert!((o.radius_m - 0.425).abs() < 1e-12);
        let mut h = PolarHistogram::default();
        h.build(&cfg, &[o]);
        assert_eq!(h.sectors.len(), 72);
        // Sector 0: clearance 0.575 (> T = 0.2 -> H = 0) but within the look-ahead.
        assert!((h.sectors[0].distance_m.unwrap() - 0.575).abs() < 1e-12);
        assert!(!h.sectors[0].blocked && !h.sectors[0].clear);
        // Half-angle asin(0.425) = 25.15°: sectors 1..5 (5°..25°) see it, sector 6 (30°, nearest
        // edge 27.5°) does not.
        assert!(h.sectors[5].distance_m.is_some());
        assert!(h.sectors[6].distance_m.is_none() && h.sectors[6].clear);
        assert!(h.sectors[67].distance_m.is_some()); // −25°
        assert!(h.sectors[36].distance_m.is_none()); // behind
    }
}
