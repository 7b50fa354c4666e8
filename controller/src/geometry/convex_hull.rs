//! Graham's scan, the paper's Table 1.

use super::turn;
use crate::math::{Point2, Real};

/// An integer whose order is `f64::total_cmp`'s (the same transform `total_cmp` applies on
/// every comparison, done once).
fn total_order_key(x: Real) -> i64 {
    let bits = x.to_bits() as i64;
    bits ^ (((bits >> 63) as u64) >> 1) as i64
}

/// A stand-in for the polar angle `atan2(dy, dx)` of a direction in the upper half-plane (dy ≥ 0,
/// and dx > 0 when dy = 0: the directions from Graham's pivot, the lowest-then-leftmost point):
/// `1 − dx/(|dx| + dy)`, which grows from 0 at angle 0 to 2 towards π as the angle does (the
/// "diamond angle"). Only the order matters to the scan, and a division is a fraction of an
/// `atan2`'s cost. Non-negative, never −0.
pub fn pseudo_angle(dx: Real, dy: Real) -> Real {
    1.0 - dx / (dx.abs() + dy)
}

/// Convex hull of `points` by Graham's scan (Table 1): strictly convex, counter-clockwise,
/// starting at the lowest point (leftmost among the lowest, as the paper says).
///
/// The other points are sorted by polar angle about that pivot (as [`pseudo_angle`], which orders
/// directions as the angle does without an `atan2`; a total order, so the sort can never see an
/// inconsistent comparator); of points with the same angle only the
/// farthest is kept (Table 1, steps 2-4); the stack then pops while the top two and the next point
/// make a non-left turn, which also drops collinear boundary points, so the result is what
/// rotating calipers need. Turns use [`turn`](super::turn): triples within a sine of 1e-10 of a
/// straight line count as collinear and the farther point is kept, so rounding in the angle sort
/// cannot leave a sliver triangle. A final pass pops any non-left turn at the closing vertex.
///
/// Degenerate input has a defined answer: no points → empty; all points equal → that one point;
/// all collinear → the two extreme points. Duplicates are harmless. Points must be finite.
pub fn graham_scan(points: &[Point2]) -> Vec<Point2> {
    let mut out = Vec::new();
    graham_scan_into(points, &mut Vec::new(), &mut out);
    out
}

/// [`graham_scan`] into caller-owned buffers (`scratch` holds the sort keys), for the hot path.
pub fn graham_scan_into(points: &[Point2], scratch: &mut Vec<(u64, u32)>, out: &mut Vec<Point2>) {
    out.clear();
    scratch.clear();
    let Some(pivot) = points
        .iter()
        .copied()
        .min_by(|a, b| a.y.total_cmp(&b.y).then(a.x.total_cmp(&b.x)))
    else {
        return;
    };
    // Sort keys: the pseudo-angle's bits (it is ≥ +0 and never NaN off the pivot, so its bits
    // order as it does, i.e. as `total_cmp` on it), with the point's index; 16-byte entries
    // sorted on one integer, then each run of equal angles (rare) by the distance key, which
    // gives the order of sorting on (angle, distance) directly.
    for (k, p) in points.iter().enumerate() {
        if *p != pivot {
            let (dx, dy) = (p.x - pivot.x, p.y - pivot.y);
            scratch.push((total_order_key(pseudo_angle(dx, dy)) as u64, k as u32));
        }
    }
    scratch.sort_unstable_by_key(|e| e.0);
    let distance_key = |e: &(u64, u32)| {
        let p = &points[e.1 as usize];
        let (dx, dy) = (p.x - pivot.x, p.y - pivot.y);
        total_order_key(dx * dx + dy * dy)
    };
    let mut a = 0;
    while a < scratch.len() {
        let mut b = a + 1;
        while b < scratch.len() && scratch[b].0 == scratch[a].0 {
            b += 1;
        }
        if b - a > 1 {
            scratch[a..b].sort_unstable_by_key(distance_key);
        }
        a = b;
    }
    out.push(pivot);
    // Same polar angle: keep only the farthest (the last of its run). Equal keys are equal bits,
    // which for these keys is `==`: a key is never NaN (finite points, and |dx| + dy > 0 off the
    // pivot) nor −0.
    let last_of_each_angle = (0..scratch.len())
        .filter(|&k| k + 1 == scratch.len() || scratch[k + 1].0 != scratch[k].0)
        .map(|k| points[scratch[k].1 as usize]);
    scan_sorted(last_of_each_angle, out);
}

/// Graham's stack over the points sorted by angle about `out[0]` (the pivot, already pushed):
/// pops while the top two and the next point make a non-left turn, then closes the polygon.
fn scan_sorted(sorted: impl Iterator<Item = Point2>, out: &mut Vec<Point2>) {
    for p in sorted {
        let mut keep = true;
        while out.len() >= 2 {
            let (ntt, top) = (out[out.len() - 2], out[out.len() - 1]);
            let t = turn(&ntt, &top, &p);
            if t > 0.0 {
                break;
            }
            if t == 0.0 && (p - ntt).norm_squared() <= (top - ntt).norm_squared() {
                // Collinear and not beyond the top: p lies on the edge, drop it.
                keep = false;
                break;
            }
            // A right turn, or collinear beyond the top: the top is not a strict vertex.
            out.pop();
        }
        if keep {
            out.push(p);
        }
    }
    while out.len() >= 3 && turn(&out[out.len() - 2], &out[out.len() - 1], &out[0]) <= 0.0 {
        out.pop();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::cross;
    use proptest::prelude::*;

    fn p(x: f64, y: f64) -> Point2 {
        Point2::new(x, y)
    }

    #[test]
    fn square_with_inner_and_edge_points() {
        let pts = [
            p(0.5, 0.5),
            p(1.0, 1.0),
            p(0.0, 1.0),
            p(0.5, 0.0), // on the bottom edge: dropped
            p(0.0, 0.0),
            p(1.0, 0.0),
            p(1.0, 0.5), // on the right edge: dropped
        ];
        assert_eq!(
            graham_scan(&pts),
            vec![p(0.0, 0.0), p(1.0, 0.0), p(1.0, 1.0), p(0.0, 1.0)]
        );
    }

    #[test]
    fn degenerate_inputs() {
        assert!(graham_scan(&[]).is_empty());
        assert_eq!(graham_scan(&[p(1.0, 2.0)]), vec![p(1.0, 2.0)]);
        assert_eq!(graham_scan(&[p(1.0, 2.0); 5]), vec![p(1.0, 2.0)]);
        assert_eq!(
            graham_scan(&[p(3.0, 3.0), p(1.0, 1.0), p(2.0, 2.0), p(1.0, 1.0)]),
            vec![p(1.0, 1.0), p(3.0, 3.0)]
        );
        // Horizontal line: pivot is the leftmost lowest point.
        assert_eq!(
            graham_scan(&[p(2.0, 0.0), p(0.0, 0.0), p(1.0, 0.0)]),
            vec![p(0.0, 0.0), p(2.0, 0.0)]
        );
    }

    fn parry_hull(points: &[Point2]) -> Vec<Point2> {
        let v: Vec<parry2d::math::Vector> = points
            .iter()
            .map(|q| parry2d::math::Vector::new(q.x as f32, q.y as f32))
            .collect();
        parry2d::transformation::convex_hull(&v)
            .into_iter()
            .map(|q| p(q.x as f64, q.y as f64))
            .collect()
    }

    /// Distance from `q` to the boundary of the polygon `poly` (CCW).
    fn dist_to_boundary(q: &Point2, poly: &[Point2]) -> f64 {
        let n = poly.len();
        (0..n)
            .map(|i| {
                let (a, b) = (poly[i], poly[(i + 1) % n]);
                let ab = b - a;
                let t = if ab.norm_squared() > 0.0 {
                    ((q - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                (q - (a + ab * t)).norm()
            })
            .fold(f64::INFINITY, f64::min)
    }

    fn point_sets() -> impl Strategy<Value = Vec<Point2>> {
        prop_oneof![
            prop::collection::vec((-10.0..10.0f64, -10.0..10.0f64), 3..80),
            // Lattice: duplicates and collinear runs.
            prop::collection::vec((-3i32..3, -3i32..3), 3..80)
                .prop_map(|v| v.into_iter().map(|(a, b)| (a as f64, b as f64)).collect()),
            // Points on a circle's arc (like a tube seen by the LiDAR).
            prop::collection::vec(0.0..std::f64::consts::PI, 3..80).prop_map(|v| v
                .into_iter()
                .map(|a| (2.0 + 0.1 * a.cos(), 1.0 + 0.1 * a.sin()))
                .collect()),
        ]
        .prop_map(|v| v.into_iter().map(|(x, y)| p(x, y)).collect())
    }

    fn any_f64() -> impl Strategy<Value = f64> {
        prop_oneof![
            prop::num::f64::ANY,
            Just(0.0),
            Just(-0.0),
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
            Just(f64::NAN),
            Just(-f64::NAN),
            -4.0..4.0f64,
        ]
    }

    proptest! {
        /// The sort keys compare exactly as `total_cmp` does, so the angle sort makes the same
        /// comparisons and the same permutation as sorting by `total_cmp` directly.
        #[test]
        fn total_order_key_orders_as_total_cmp(a in any_f64(), b in any_f64()) {
            prop_assert_eq!(total_order_key(a).cmp(&total_order_key(b)), a.total_cmp(&b));
        }

        /// The pseudo-angle orders pivot directions as `atan2` does wherever the two angles are
        /// apart by more than rounding, and sits in [0, 2).
        #[test]
        fn pseudo_angle_orders_as_atan2(
            a in (-1e3..1e3f64, 0.0..1e3f64),
            b in (-1e3..1e3f64, 0.0..1e3f64),
            scale in prop_oneof![Just(1.0), 1e-6..1e6f64],
        ) {
            let valid = |(dx, dy): (f64, f64)| dy > 0.0 || dx > 0.0;
            prop_assume!(valid(a) && valid(b));
            let (a, b) = ((a.0 * scale, a.1 * scale), (b.0 * scale, b.1 * scale));
            let (pa, pb) = (pseudo_angle(a.0, a.1), pseudo_angle(b.0, b.1));
            prop_assert!((0.0..2.0).contains(&pa) && pa.to_bits() >> 63 == 0, "{pa}");
            let (ta, tb) = (a.1.atan2(a.0), b.1.atan2(b.0));
            if (ta - tb).abs() > 1e-12 {
                prop_assert_eq!(pa < pb, ta < tb, "{:?} {:?}", a, b);
            }
        }
    }

    /// The scan as it was with one sort on (angle key, distance key) tuples (the same stack
    /// after it): the keyed sort plus run fix-up must give the same hull, bit for bit.
    fn graham_tuple_sort(points: &[Point2]) -> Vec<Point2> {
        let Some(pivot) = points
            .iter()
            .copied()
            .min_by(|a, b| a.y.total_cmp(&b.y).then(a.x.total_cmp(&b.x)))
        else {
            return vec![];
        };
        let mut scratch: Vec<(i64, i64, Point2)> = points
            .iter()
            .filter(|p| **p != pivot)
            .map(|p| {
                let (dx, dy) = (p.x - pivot.x, p.y - pivot.y);
                (
                    total_order_key(pseudo_angle(dx, dy)),
                    total_order_key(dx * dx + dy * dy),
                    *p,
                )
            })
            .collect();
        scratch.sort_unstable_by_key(|a| (a.0, a.1));
        let mut out = vec![pivot];
        let last_of_each_angle = (0..scratch.len())
            .filter(|&k| k + 1 == scratch.len() || scratch[k + 1].0 != scratch[k].0)
            .map(|k| scratch[k].2);
        scan_sorted(last_of_each_angle, &mut out);
        out
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(400))]
        #[test]
        fn keyed_sort_equals_the_tuple_sort(pts in point_sets()) {
            let bits = |v: &[Point2]| v.iter().map(|p| (p.x.to_bits(), p.y.to_bits())).collect::<Vec<_>>();
            prop_assert_eq!(bits(&graham_scan(&pts)), bits(&graham_tuple_sort(&pts)));
        }
    }

    /// Directions swept through the upper half-plane in 10⁵ steps get strictly growing keys.
    #[test]
    fn pseudo_angle_grows_with_the_angle() {
        let mut last = -1.0;
        for k in 0..100_000 {
            let t = k as f64 * std::f64::consts::PI / 100_000.0;
            let q = pseudo_angle(t.cos(), t.sin());
            assert!(q > last, "{k}: {q} after {last}");
            last = q;
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]
        /// Against parry2d's hull (f32, so with a tolerance): every parry vertex lies on our
        /// boundary and every one of ours on parry's; ours is strictly convex and CCW and
        /// contains every input point.
        #[test]
        fn matches_parry2d(pts in point_sets()) {
            let ours = graham_scan(&pts);
            let span = pts.iter().map(|q| q.coords.norm()).fold(1.0, f64::max);
            let tol = 1e-5 * span;
            let n = ours.len();
            if n >= 3 {
                for i in 0..n {
                    prop_assert!(cross(&ours[i], &ours[(i + 1) % n], &ours[(i + 2) % n]) > 0.0);
                }
                for q in &pts {
                    for i in 0..n {
                        prop_assert!(cross(&ours[i], &ours[(i + 1) % n], q) >= -1e-9 * span * span);
                    }
                }
                let theirs = parry_hull(&pts);
                // parry keeps some collinear points as vertices, so compare boundaries.
                for t in &theirs {
                    prop_assert!(dist_to_boundary(t, &ours) < tol, "parry vertex {t:?} off {ours:?}");
                }
                for o in &ours {
                    prop_assert!(dist_to_boundary(o, &theirs) < tol, "{o:?} off parry's hull {theirs:?}");
                }
            } else {
                // Collinear or coincident: every input point lies on the segment (or is the point).
                for q in &pts {
                    prop_assert!(dist_to_boundary(q, &ours) < 1e-9 * span);
                }
            }
        }
    }
}
