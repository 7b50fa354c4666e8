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
///
/// Most triples are far from the tolerance either way; those are decided on squares (x² against
/// `COLLINEAR_SIN² |b − a|² |c − a|²`, with a relative margin of 1e-9 against rounding, in a
/// range where nothing over- or underflows), without the two square roots the scan would
/// otherwise wait on. The rest take the definition, so the answer is its bit for bit.
#[inline]
pub fn turn(a: &Point2, b: &Point2, c: &Point2) -> Real {
    let x = cross(a, b, c);
    let (ab, ac) = ((b - a).norm_squared(), (c - a).norm_squared());
    let t2 = COLLINEAR_SIN * COLLINEAR_SIN * ab * ac;
    let x2 = x * x;
    if t2 > 1e-290 && t2 < 1e290 && x2 < 1e300 {
        if x2 > t2 * (1.0 + 1e-9) {
            return x;
        }
        if x2 < t2 * (1.0 - 1e-9) {
            return 0.0;
        }
    }
    turn_by_definition(x, ab, ac)
}

/// [`turn`]'s definition: `x` unless |x| ≤ COLLINEAR_SIN · |b − a| · |c − a|.
#[inline]
fn turn_by_definition(x: Real, ab_sq: Real, ac_sq: Real) -> Real {
    if x.abs() <= COLLINEAR_SIN * ab_sq.sqrt() * ac_sq.sqrt() {
        0.0
    } else {
        x
    }
}

#[cfg(test)]
mod turn_tests {
    use super::*;
    use proptest::prelude::*;

    fn reference(a: &Point2, b: &Point2, c: &Point2) -> Real {
        let x = cross(a, b, c);
        if x.abs() <= COLLINEAR_SIN * (b - a).norm() * (c - a).norm() {
            0.0
        } else {
            x
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(4000))]
        /// Bit for bit the definition: random triples, triples within a hair of the tolerance
        /// (c placed at a chosen sine off the line a→b), and huge and tiny scales.
        #[test]
        fn turn_is_the_definition(
            a in (-10.0..10.0f64, -10.0..10.0f64),
            b in (-10.0..10.0f64, -10.0..10.0f64),
            along in -3.0..3.0f64,
            sine in prop_oneof![Just(0.0), Just(1e-10), Just(-1e-10), -2e-10..2e-10f64, -1.0..1.0f64],
            nudge in -4i64..4,
            scale in prop_oneof![Just(1.0f64), Just(1e-150), Just(1e-160), Just(1e150), Just(1e160), 1e-3..1e3f64],
        ) {
            let (a, b) = (Point2::new(a.0, a.1), Point2::new(b.0, b.1));
            let d = b - a;
            let normal = nalgebra::Vector2::new(-d.y, d.x);
            let mut c = a + d * along + normal * sine * along.abs().max(0.1);
            c.x = f64::from_bits((c.x.to_bits() as i64 + nudge) as u64);
            let (a, b, c) = (a * scale, b * scale, c * scale);
            prop_assert_eq!(turn(&a, &b, &c).to_bits(), reference(&a, &b, &c).to_bits());
        }
    }
}
