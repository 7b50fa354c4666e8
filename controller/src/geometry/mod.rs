//! Computational geometry of obstacle clusters, paper §3.2: Graham-scan convex hull (Table 1),
//! rotating-calipers diameter (Table 2), and the danger circle built from them.

pub mod convex_hull;
pub mod danger;
pub mod diameter;

pub use convex_hull::graham_scan;
pub use danger::{DangerCircle, danger_circle};
pub use diameter::{Diameter, rotating_calipers_diameter};

use crate::math::{Point2, Real};

/// Twice the signed area of the triangle `(a, b, c)`: > 0 for a left (CCW) turn.
#[inline]
pub fn cross(a: &Point2, b: &Point2, c: &Point2) -> Real {
    (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x)
}

/// Relative tolerance of [`turn`]: triples whose turn has |sin| below this are collinear.
pub const COLLINEAR_SIN: Real = 1e-10;

/// The turn `a → b → c`: `cross(a, b, c)`, or 0 when it is within [`COLLINEAR_SIN`] of a straight
/// line (so rounding cannot make three collinear points look like a sliver triangle).
#[inline]
pub fn turn(a: &Point2, b: &Point2, c: &Point2) -> Real {
    let x = cross(a, b, c);
    if x.abs() <= COLLINEAR_SIN * (b - a).norm() * (c - a).norm() {
        0.0
    } else {
        x
    }
}
