//! Rotating calipers, the paper's Table 2.

use super::cross;
use crate::math::{Point2, Real};

/// The largest distance across a convex polygon and the pair ("heel point pair") attaining it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Diameter {
    /// d_max (m).
    pub length_m: Real,
    /// One end of the diameter.
    pub a: Point2,
    /// The other end.
    pub b: Point2,
}

/// Maximum diameter d_max of a strictly convex counter-clockwise polygon by rotating calipers
/// (Table 2), O(n): for each edge `(i, i+1)`, the far vertex `j` advances while the triangle
/// `(i, i+1, j+1)` is larger than `(i, i+1, j)` (the distance to the edge is unimodal, Fig. 5c);
/// every `(i, j)` and `(i+1, j)` visited is an antipodal pair. The paper's Table 2 starts from the
/// y-extreme pair with horizontal tangents; starting at vertex 1 and walking all edges visits the
/// same antipodal pairs.
///
/// Input must be what [`graham_scan`](super::graham_scan) returns. Degenerate polygons: none →
/// `None`; one point → length 0; two points → their distance.
pub fn rotating_calipers_diameter(hull: &[Point2]) -> Option<Diameter> {
    let n = hull.len();
    let d = |i: usize, j: usize| (hull[i] - hull[j]).norm();
    match n {
        0 => return None,
        1 => {
            return Some(Diameter {
                length_m: 0.0,
                a: hull[0],
                b: hull[0],
            });
        }
        2 => {
            return Some(Diameter {
                length_m: d(0, 1),
                a: hull[0],
                b: hull[1],
            });
        }
        _ => {}
    }
    let mut best = (0.0, 0, 0);
    let mut j = 1;
    for i in 0..n {
        let i1 = (i + 1) % n;
        // Bounded: at most one full turn per edge even on malformed input.
        for _ in 0..n {
            let next = (j + 1) % n;
            if cross(&hull[i], &hull[i1], &hull[next]) > cross(&hull[i], &hull[i1], &hull[j]) {
                j = next;
            } else {
                break;
            }
        }
        for k in [i, i1] {
            let len = d(k, j);
            if len > best.0 {
                best = (len, k, j);
            }
        }
    }
    Some(Diameter {
        length_m: best.0,
        a: hull[best.1],
        b: hull[best.2],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::graham_scan;
    use proptest::prelude::*;

    fn p(x: f64, y: f64) -> Point2 {
        Point2::new(x, y)
    }

    fn brute(points: &[Point2]) -> f64 {
        let mut best = 0.0f64;
        for a in points {
            for b in points {
                best = best.max((a - b).norm());
            }
        }
        best
    }

    #[test]
    fn hand_computed() {
        // 3-4-5 right triangle: the hypotenuse.
        let t = graham_scan(&[p(0.0, 0.0), p(4.0, 0.0), p(0.0, 3.0)]);
        assert_eq!(rotating_calipers_diameter(&t).unwrap().length_m, 5.0);
        // Rectangle 2 × 1: the diagonal √5.
        let r = graham_scan(&[p(0.0, 0.0), p(2.0, 0.0), p(2.0, 1.0), p(0.0, 1.0)]);
        assert!((rotating_calipers_diameter(&r).unwrap().length_m - 5f64.sqrt()).abs() < 1e-15);
        // Regular hexagon of circumradius 1: 2 (parallel edges everywhere).
        let h: Vec<Point2> = (0..6)
            .map(|k| {
                let a = k as f64 * std::f64::consts::PI / 3.0;
                p(a.cos(), a.sin())
            })
            .collect();
        let hd = rotating_calipers_diameter(&graham_scan(&h)).unwrap();
        assert!((hd.length_m - 2.0).abs() < 1e-12);
        assert!(((hd.a - hd.b).norm() - hd.length_m).abs() < 1e-15);
    }

    #[test]
    fn degenerate() {
        assert!(rotating_calipers_diameter(&[]).is_none());
        assert_eq!(
            rotating_calipers_diameter(&[p(1.0, 1.0)]).unwrap().length_m,
            0.0
        );
        let two = graham_scan(&[p(0.0, 0.0), p(1.0, 1.0), p(2.0, 2.0)]);
        assert!((rotating_calipers_diameter(&two).unwrap().length_m - 8f64.sqrt()).abs() < 1e-15);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(512))]
        #[test]
        fn equals_brute_force(pts in prop_oneof![
            prop::collection::vec((-10.0..10.0f64, -10.0..10.0f64), 1..120),
            prop::collection::vec((-3i32..3, -3i32..3), 1..60)
                .prop_map(|v| v.into_iter().map(|(a, b)| (a as f64, b as f64)).collect()),
            prop::collection::vec(-5.0..5.0f64, 1..40)
                .prop_map(|v| v.into_iter().map(|t| (t, 0.5 * t + 1.0)).collect()),
            prop::collection::vec(0.0..std::f64::consts::TAU, 1..100)
                .prop_map(|v| v.into_iter().map(|a| (a.cos(), a.sin())).collect()),
        ]) {
            let pts: Vec<Point2> = pts.into_iter().map(|(x, y)| p(x, y)).collect();
            let hull = graham_scan(&pts);
            let d = rotating_calipers_diameter(&hull).unwrap();
            let b = brute(&pts);
            prop_assert!((d.length_m - b).abs() <= 1e-9 * b.max(1.0), "{} vs {}", d.length_m, b);
        }
    }
}
