//! The obstacle danger circle of §3.2.

use super::Diameter;
use crate::math::{Point2, Real};

/// A cluster's danger zone: a circle, robot frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DangerCircle {
    /// Centre (m).
    pub center: Point2,
    /// Radius (m); at least `diameter_m / 2`.
    pub radius_m: Real,
    /// The cluster's d_max (m).
    pub diameter_m: Real,
}

/// §3.2: "the circle with the maximum diameter of the convex polygon d_max is taken as the danger
/// range". We centre it on the midpoint of the diameter pair, with radius `d_max/2`, enlarged
/// (only if needed) to reach the farthest hull vertex, so the circle always contains every point
/// of the cluster.
///
/// Departure from the paper: the paper centres the circle on the density-peak cluster centre.
/// A LiDAR sees only the near side of an obstacle, so that peak lies on its front surface and a
/// circle of diameter d_max around it leaves the far half of the obstacle outside; for a tube the
/// midpoint of the widest chord is the tube's axis, and the circle is the tube itself.
pub fn danger_circle(hull: &[Point2], diameter: &Diameter) -> DangerCircle {
    let center = nalgebra::center(&diameter.a, &diameter.b);
    let reach = hull
        .iter()
        .map(|v| (v - center).norm())
        .fold(0.0, Real::max);
    DangerCircle {
        center,
        radius_m: (0.5 * diameter.length_m).max(reach),
        diameter_m: diameter.length_m,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{graham_scan, rotating_calipers_diameter};

    #[test]
    fn half_tube_gives_the_tube() {
        // The visible half of a 20 cm tube centred at (2, 0), seen from the origin.
        let pts: Vec<Point2> = (0..=30)
            .map(|k| {
                let a = std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * k as f64 / 30.0;
                Point2::new(2.0 + 0.1 * a.cos(), 0.1 * a.sin())
            })
            .collect();
        let hull = graham_scan(&pts);
        let c = danger_circle(&hull, &rotating_calipers_diameter(&hull).unwrap());
        assert!((c.diameter_m - 0.2).abs() < 1e-12);
        assert!((c.radius_m - 0.1).abs() < 1e-12);
        assert!((c.center - Point2::new(2.0, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn equilateral_triangle_is_covered() {
        // Circle on the longest side would miss the apex (height 0.866 > 0.5).
        let hull = graham_scan(&[
            Point2::new(0.0, 0.0),
            Point2::new(1.0, 0.0),
            Point2::new(0.5, 3f64.sqrt() / 2.0),
        ]);
        let d = rotating_calipers_diameter(&hull).unwrap();
        let c = danger_circle(&hull, &d);
        assert!((c.diameter_m - 1.0).abs() < 1e-12);
        for v in &hull {
            assert!((v - c.center).norm() <= c.radius_m + 1e-12);
        }
        // Single point: radius 0 at the point.
        let one = [Point2::new(3.0, 4.0)];
        let c1 = danger_circle(&one, &rotating_calipers_diameter(&one).unwrap());
        assert_eq!((c1.center, c1.radius_m), (one[0], 0.0));
    }
}
