//! Exact, fast density-peak clustering (Rodriguez & Laio 2014 as the paper's Eq. 9-11 state it).
//!
//! The definition (see [`reference::dpc_brute_force`](super::reference::dpc_brute_force), which
//! computes it literally in O(n²)):
//! * `d_c` is the pairwise distance of rank `round(q·(P−1))` (0-based, ascending) among the
//!   `P = n(n−1)/2` pairs; 0 when there are fewer than two points.
//! * Eq. (9)-(10): `ρ_i = #{j ≠ i : d_ij < d_c}` (the cut-off kernel).
//! * Points are ordered by ρ descending, ties by index ascending (the caller passes points in scan
//!   order, so ties break by scan index).
//! * Eq. (11): `δ_i` = the distance to the nearest point earlier in that order ("denser");
//!   equidistant candidates resolve to the earliest in the order. The first point's δ is its
//!   largest distance to any point (0 alone).
//! * Centres: `ρ ≥ rho_min` and `δ ≥ delta_min_m`. Every other point, in order, takes the label of
//!   its nearest earlier point; a first point that is not a centre, and whatever inherits from
//!   it, is noise (departure: the paper never meets this case; it needs `δ_first < delta_min`,
//!   i.e. a cluster smaller than `delta_min_m` with nothing else in view).
//! * Clusters with fewer than `min_points` points are noise; the others are numbered 0, 1, ... in
//!   the order of their centres.
//!
//! How it stays exact without the O(n²) matrix:
//! * One pair list: a cell-list grid ([`CellGrid`], O(n) build, no sort) offers every pair in
//!   the same or adjacent cells of side `≥ r`; those with `d ≤ r` are kept. A search on `r`
//!   (starting at the previous set's d_c × 1.1, else an area estimate; growing by up to ×4 and
//!   shrinking ÷4, then geometric bisection) finds an `r` with between `k+1` and `4(k+1)+2n` such pairs. Every pair
//!   shorter than the rank-`k` distance is then in the list, so selecting rank `k` in it
//!   (bucket counts, then `select_nth_unstable` in one bucket: O(list)) gives the exact d_c.
//!   Only the speed depends on the previous set; the result does not.
//! * ρ: every pair with `d < d_c ≤ r` is in the list: one pass over it.
//! * Order: counting sort on ρ (ρ ≤ n − 1), which is stable, so ties stay by index.
//! * δ: one more pass over the list gives each point its nearest earlier point within `r`
//!   (lexicographic `(d, position)`, so ties go to the earliest); no farther point can be nearer.
//!   Points with none (density peaks, mostly) retry on grids of radius `4r, 16r, ...`, accepting
//!   only within the grid's radius, until it covers the whole set; when the earlier points of
//!   those left are few in all (`SCAN_FACTOR`), they scan them directly.

use super::ClusterConfig;
use super::grid::{CellGrid, bounds, dist, dist_sq, index_of};
use crate::math::{Point2, Real};

/// The clustering of one point set (all vectors indexed by point index unless stated).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DpcResult {
    /// Cut-off distance d_c (m).
    pub dc_m: Real,
    /// Local density ρ (Eq. 9).
    pub rho: Vec<u32>,
    /// δ (Eq. 11), m.
    pub delta_m: Vec<Real>,
    /// Point indices by ρ descending, index ascending.
    pub order: Vec<u32>,
    /// Nearest earlier point in `order` (the point δ measures to); `None` for the first.
    pub parent: Vec<Option<u32>>,
    /// Final cluster label; `None` = noise.
    pub labels: Vec<Option<u32>>,
    /// For each final label, the index of its centre (density peak).
    pub centres: Vec<u32>,
}

/// (distance, position) as an integer that orders as the pair does (lexicographically), for a
/// finite distance ≥ +0 (or +∞).
#[inline]
fn best_key(d: Real, position: u32) -> u128 {
    ((d.to_bits() as u128) << 32) | position as u128
}

/// Rank (0-based, ascending) of d_c among `pairs` pairwise distances: `round(q·(P−1))`.
pub fn dc_rank(pairs: usize, quantile: Real) -> usize {
    if pairs == 0 {
        return 0;
    }
    ((quantile * (pairs - 1) as Real).round().max(0.0) as usize).min(pairs - 1)
}

/// Order by ρ descending, ties by index ascending.
pub fn density_order(rho: &[u32], order: &mut Vec<u32>) {
    order.clear();
    order.extend(0..rho.len() as u32);
    order.sort_unstable_by_key(|&i| (std::cmp::Reverse(rho[i as usize]), i));
}

/// The first of the points `qs` nearest to `p` and its distance: the first `k` whose
/// `dist(p, qs[k])` is the smallest, as a scan keeping the first strict minimum finds it.
///
/// Without a square root per point: the smallest squared distance is found first (correctly
/// rounded `√` is monotone, so its root is the smallest distance `d*`), then the first point
/// whose distance is `d*`, taking roots only of squared distances within a relative 1e-14 of
/// the smallest (any square with root `d*` is within (1 + 2⁻⁵³)⁴ of it). A NaN distance (only
/// from non-finite points) falls back to the plain scan.
fn nearest_first(p: &Point2, qs: &[Point2]) -> Option<(Real, usize)> {
    // Four independent minima (the minimum does not depend on the order it is taken in), so
    // the loop is not one long dependency chain.
    let (mut lanes, mut nan) = ([Real::INFINITY; 4], false);
    let mut chunks = qs.chunks_exact(4);
    for c in chunks.by_ref() {
        for (m, q) in lanes.iter_mut().zip(c) {
            let sq = dist_sq(p, q);
            nan |= sq.is_nan();
            *m = if sq < *m { sq } else { *m };
        }
    }
    for (m, q) in lanes.iter_mut().zip(chunks.remainder()) {
        let sq = dist_sq(p, q);
        nan |= sq.is_nan();
        *m = if sq < *m { sq } else { *m };
    }
    let lo = |a: Real, b: Real| if b < a { b } else { a };
    let min_sq = lo(lo(lanes[0], lanes[1]), lo(lanes[2], lanes[3]));
    if nan {
        let mut best: Option<(Real, usize)> = None;
        for (k, q) in qs.iter().enumerate() {
            let d = dist(p, q);
            if best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, k));
            }
        }
        return best;
    }
    let d_min = min_sq.sqrt();
    let bound = if min_sq.is_normal() {
        min_sq * (1.0 + 1e-14)
    } else {
        Real::INFINITY
    };
    qs.iter()
        .position(|q| {
            let sq = dist_sq(p, q);
            sq <= bound && sq.sqrt() == d_min
        })
        .map(|k| (d_min, k))
}

/// Centres, label propagation and the `min_points` filter, on a result whose `rho`, `delta_m`,
/// `order` and `parent` are filled in. `counts` and `renumber` are scratch.
pub fn assign_labels(
    cfg: &ClusterConfig,
    res: &mut DpcResult,
    counts: &mut Vec<usize>,
    renumber: &mut Vec<Option<u32>>,
) {
    let n = res.rho.len();
    res.labels.clear();
    res.labels.resize(n, None);
    res.centres.clear();
    let mut provisional_centres = 0u32;
    counts.clear();
    for &i in &res.order {
        let i = i as usize;
        let centre = res.rho[i] >= cfg.rho_min && res.delta_m[i] >= cfg.delta_min_m;
        res.labels[i] = if centre {
            provisional_centres += 1;
            counts.push(0);
            Some(provisional_centres - 1)
        } else {
            res.parent[i].and_then(|p| res.labels[p as usize])
        };
        if let Some(l) = res.labels[i] {
            counts[l as usize] += 1;
        }
    }
    // Renumber the clusters that are big enough, in the order of their centres.
    renumber.clear();
    renumber.resize(counts.len(), None);
    let mut next = 0u32;
    for &i in &res.order {
        let i = i as usize;
        let centre = res.rho[i] >= cfg.rho_min && res.delta_m[i] >= cfg.delta_min_m;
        if let (true, Some(l)) = (centre, res.labels[i])
            && counts[l as usize] >= cfg.min_points
        {
            renumber[l as usize] = Some(next);
            res.centres.push(i as u32);
            next += 1;
        }
    }
    for l in res.labels.iter_mut() {
        *l = l.and_then(|v| renumber[v as usize]);
    }
}

/// The bounding box and its diagonal.
fn bbox_and_extent(points: &[Point2]) -> ((Real, Real, Real, Real), Real) {
    let b = bounds(points);
    let (x0, y0, x1, y1) = b;
    (b, ((x1 - x0).powi(2) + (y1 - y0).powi(2)).sqrt())
}

/// One candidate pair within the collection radius: (distance, i, j), `i < j`.
type Pair = (Real, u32, u32);

/// Reusable exact density-peak clustering (buffers kept between scans).
#[derive(Debug, Clone, Default)]
pub struct DensityPeaks {
    result: DpcResult,
    grid: CellGrid,
    /// Every pair within the collection radius (after the d_c selection, in no useful order).
    pairs: Vec<Pair>,
    /// The distances of the bucket that holds d_c.
    in_bucket: Vec<Real>,
    /// Position of each point in `result.order`.
    pos: Vec<u32>,
    /// Nearest earlier point found so far per point: (distance, its position in the order) as
    /// a [`best_key`].
    best: Vec<u128>,
    pending: Vec<u32>,
    /// The points in density order (for the direct scans).
    ordered: Vec<Point2>,
    rho_counts: Vec<u32>,
    counts: Vec<usize>,
    renumber: Vec<Option<u32>>,
    /// The previous set's d_c: where the next radius search starts (only speed depends on it).
    dc_hint: Real,
    /// Wider grids the last run built for δ (for tests of both δ paths).
    tier_grids: usize,
}

/// When the points left after the pair list have fewer earlier points in all than this many
/// times the set's size, δ scans those earlier points directly instead of building wider grids
/// (a grid build and its neighbourhoods cost about that much).
const SCAN_FACTOR: usize = 16;

impl DensityPeaks {
    /// The last result.
    pub fn result(&self) -> &DpcResult {
        &self.result
    }

    /// Clusters `points` (finite, in scan order) by the definition in the module doc.
    pub fn run(&mut self, points: &[Point2], cfg: &ClusterConfig) -> &DpcResult {
        let n = points.len();
        let (bbox, extent) = bbox_and_extent(points);
        let radius = self.collect_pairs(points, cfg.dc_quantile, bbox, extent);
        let dc = self.select_cutoff(points.len(), cfg.dc_quantile, radius);
        self.result.dc_m = dc;
        if dc > 0.0 {
            self.dc_hint = dc;
        }

        // Eq. (9)-(10): ρ with the cut-off kernel (strict <); every pair with d < d_c ≤ radius is
        // in the list.
        let rho = &mut self.result.rho;
        rho.clear();
        rho.resize(n, 0);
        // Counted without a branch: about one pair in five is at d_c or beyond, at random.
        for &(d, i, j) in &self.pairs {
            let within = (d < dc) as u32;
            rho[i as usize] += within;
            rho[j as usize] += within;
        }
        density_order_counting(rho, &mut self.rho_counts, &mut self.result.order);
        self.pos.clear();
        self.pos.resize(n, 0);
        for (k, &i) in self.result.order.iter().enumerate() {
            self.pos[i as usize] = k as u32;
        }

        // Eq. (11): δ and the nearest earlier point. The list holds every pair within `radius`,
        // so a point with an earlier one within it finds its nearest (ties: earliest in order).
        // Each point's best (d, earlier position) as one integer, `d`'s bits above the position:
        // distances are finite and ≥ 0, whose bits order as they do, so the integer minimum is
        // the lexicographic one, and it needs no data-dependent branch.
        self.best.clear();
        self.best.resize(n, best_key(Real::INFINITY, u32::MAX));
        {
            let (pos, best) = (&self.pos, &mut self.best);
            for &(d, i, j) in &self.pairs {
                let (pi, pj) = (pos[i as usize], pos[j as usize]);
                let (later, earlier) = if pj < pi { (i, pj) } else { (j, pi) };
                let b = &mut best[later as usize];
                *b = (*b).min(best_key(d, earlier));
            }
        }
        self.result.delta_m.clear();
        self.result.delta_m.resize(n, 0.0);
        self.result.parent.clear();
        self.result.parent.resize(n, None);
        let mut pending = std::mem::take(&mut self.pending);
        pending.clear();
        for (k, &i) in self.result.order.iter().enumerate() {
            let key = self.best[i as usize];
            let (d, pj) = (Real::from_bits((key >> 32) as u64), key as u32);
            if k == 0 {
                let f = &points[i as usize];
                self.result.delta_m[i as usize] =
                    points.iter().map(|q| dist(f, q)).fold(0.0, Real::max);
            } else if pj != u32::MAX {
                self.result.delta_m[i as usize] = d;
                self.result.parent[i as usize] = Some(self.result.order[pj as usize]);
            } else {
                pending.push(i);
            }
        }
        // The rest (density peaks, mostly) search wider grids, radius ×4 each time, accepting a
        // nearest earlier point only within the grid's radius (then none farther out can be
        // nearer); the last grid's radius covers the whole set.
        let mut tier = radius * 4.0;
        self.tier_grids = 0;
        while pending
            .iter()
            .map(|&i| self.pos[i as usize] as usize)
            .sum::<usize>()
            > SCAN_FACTOR * n
            && tier.is_finite()
        {
            let last = tier >= extent;
            self.grid.build(points, bbox, tier);
            self.tier_grids += 1;
            let (grid, pos, res) = (&self.grid, &self.pos, &mut self.result);
            pending.retain(|&i| {
                let p = &points[i as usize];
                let my = pos[i as usize];
                let mut best: (Real, u32) = (Real::INFINITY, u32::MAX);
                grid.for_each_near(i, |j| {
                    let pj = pos[j as usize];
                    if pj < my {
                        let d = dist(p, &points[j as usize]);
                        if d <= tier && (d, pj) < best {
                            best = (d, pj);
                        }
                    }
                });
                if best.1 == u32::MAX {
                    return true;
                }
                res.delta_m[i as usize] = best.0;
                res.parent[i as usize] = Some(res.order[best.1 as usize]);
                false
            });
            if last {
                break;
            }
            tier *= 4.0;
        }
        // Whatever is left: scan the earlier points (gathered in order once).
        self.ordered.clear();
        if !pending.is_empty() {
            let res = &self.result;
            self.ordered
                .extend(res.order.iter().map(|&j| points[j as usize]));
        }
        for &i in &pending {
            let p = &points[i as usize];
            let my = self.pos[i as usize] as usize;
            if let Some((d, k)) = nearest_first(p, &self.ordered[..my]) {
                self.result.delta_m[i as usize] = d;
                self.result.parent[i as usize] = Some(self.result.order[k]);
            }
        }
        self.pending = pending;
        assign_labels(cfg, &mut self.result, &mut self.counts, &mut self.renumber);
        &self.result
    }

    /// d_c alone (the exact quantile search of the module doc), for benchmarks and tools.
    pub fn cutoff_distance(&mut self, points: &[Point2], quantile: Real) -> Real {
        let (bbox, extent) = bbox_and_extent(points);
        let radius = self.collect_pairs(points, quantile, bbox, extent);
        self.select_cutoff(points.len(), quantile, radius)
    }

    /// Fills `pairs` with every pair within some radius `r` such that at least `k + 1` pairs
    /// (k = the d_c rank) are that close, and not many more; returns `r` (0 with < 2 points).
    fn collect_pairs(
        &mut self,
        points: &[Point2],
        q: Real,
        bbox: (Real, Real, Real, Real),
        extent: Real,
    ) -> Real {
        let n = points.len();
        self.pairs.clear();
        let total = n * n.saturating_sub(1) / 2;
        if total == 0 {
            return 0.0;
        }
        let need = dc_rank(total, q) + 1;
        let cap = 4 * need + 2 * n;
        // Past every distance of the set (the diagonal, with room for rounding).
        let everything = extent * 2.0 + 1.0;
        let (x0, y0, x1, y1) = bbox;
        let area = (x1 - x0) * (y1 - y0);
        let mut r = if self.dc_hint > 0.0 && self.dc_hint < everything {
            self.dc_hint * HINT_MARGIN
        } else {
            (q * area / std::f64::consts::PI)
                .sqrt()
                .max(q * extent)
                .max(extent * 1e-9)
        };
        let (mut lo, mut hi): (Option<Real>, Option<Real>) = (None, None);
        // Growth after a probe with too few pairs: by the square root of the shortfall (pairs
        // grow at least linearly with the radius), with a margin, between ×1.1 and ×4.
        let mut grow = 4.0;
        for _ in 0..64 {
            if !(r > 0.0 && r < everything) {
                break;
            }
            match self.pairs_within(points, bbox, r, cap) {
                Some(c) if c >= need => return r,
                Some(c) => {
                    lo = Some(r);
                    grow = ((need as Real / c.max(1) as Real).sqrt() * 1.1).clamp(1.1, 4.0);
                }
                None => hi = Some(r),
            }
            let next = match (lo, hi) {
                (Some(l), Some(h)) => (l * h).sqrt(),
                (Some(l), None) => l * grow,
                (None, Some(h)) => h / 4.0,
                (None, None) => everything,
            };
            if next == r {
                break;
            }
            r = next;
        }
        // The search did not settle (e.g. masses of equal distances): a radius that is known to
        // hold enough pairs, however many.
        let r = hi.unwrap_or(everything);
        self.pairs_within(points, bbox, r, usize::MAX);
        r
    }

    /// Collects the pairs within `r` into `pairs`; `None` (list incomplete) once more than `cap`.
    fn pairs_within(
        &mut self,
        points: &[Point2],
        bbox: (Real, Real, Real, Real),
        r: Real,
        cap: usize,
    ) -> Option<usize> {
        self.pairs.clear();
        self.grid.build(points, bbox, r);
        let pairs = &mut self.pairs;
        // Most candidates are farther than r: reject them on the squared distance, without the
        // square root. `sq > r2_above` implies `√sq > r` (correctly rounded √, and r2_above is at
        // least (r·(1 + 2⁻⁵²))² while r² is a normal number), so exactly the same pairs pass.
        let r2 = r * r;
        let r2_above = if r2.is_normal() {
            r2 * (1.0 + 1e-14)
        } else {
            Real::INFINITY
        };
        // Likewise `sq <= r2_below` implies `√sq < r` (r2_below is below r²·(1 − 9·10⁻¹⁵)): most
        // pairs are taken on the squared distance alone, so no branch waits for the root.
        let r2_below = if r2.is_normal() {
            r2 * (1.0 - 1e-14)
        } else {
            0.0
        };
        let complete = self.grid.for_each_candidate_pair(|i, j| {
            let sq = dist_sq(&points[i as usize], &points[j as usize]);
            if sq <= r2_above {
                let d = sq.sqrt(); // = dist(points[i], points[j])
                if sq <= r2_below || d <= r {
                    pairs.push((d, i.min(j), i.max(j)));
                }
            }
            pairs.len() <= cap
        });
        complete.then_some(self.pairs.len())
    }

    /// The rank-k distance among the collected pairs (all within `radius`).
    ///
    /// Exact selection in two passes: the distances are counted into [`BUCKETS`] buckets of
    /// `[0, radius]` (bucket = `⌊d·B/radius⌋`, monotone in `d`), the bucket holding rank `k` is
    /// found from the counts, and only its distances are gathered and selected.
    fn select_cutoff(&mut self, n: usize, q: Real, radius: Real) -> Real {
        let total = n * n.saturating_sub(1) / 2;
        if total == 0 {
            return 0.0;
        }
        let k = dc_rank(total, q);
        if self.pairs.len() <= k {
            // Cannot happen (the list covers every pair within its radius and holds >= k+1);
            // answer the largest collected distance rather than panic.
            return self.pairs.iter().map(|p| p.0).fold(0.0, Real::max);
        }
        let scale = BUCKETS as Real / radius;
        let bucket = |d: Real| index_of(d, scale, BUCKETS - 1);
        let mut counts = [0usize; BUCKETS];
        for p in &self.pairs {
            counts[bucket(p.0)] += 1;
        }
        let (mut b, mut below) = (0, 0);
        while below + counts[b] <= k {
            below += counts[b];
            b += 1;
        }
        self.in_bucket.clear();
        self.in_bucket
            .extend(self.pairs.iter().map(|p| p.0).filter(|&d| bucket(d) == b));
        *self
            .in_bucket
            .select_nth_unstable_by(k - below, Real::total_cmp)
            .1
    }
}

/// The radius search starts at the previous set's d_c times this.
const HINT_MARGIN: Real = 1.1;

/// Buckets of the d_c selection.
const BUCKETS: usize = 128;

/// [`density_order`] by counting sort (ρ ≤ n − 1): ρ descending, index ascending.
fn density_order_counting(rho: &[u32], counts: &mut Vec<u32>, order: &mut Vec<u32>) {
    let max = rho.iter().copied().max().unwrap_or(0) as usize;
    counts.clear();
    counts.resize(max + 2, 0);
    // counts[max − ρ + 1] += 1, then prefix sums give each ρ's first slot.
    for &r in rho {
        counts[max - r as usize + 1] += 1;
    }
    for b in 1..counts.len() {
        counts[b] += counts[b - 1];
    }
    order.clear();
    order.resize(rho.len(), 0);
    for (i, &r) in rho.iter().enumerate() {
        let slot = &mut counts[max - r as usize];
        order[*slot as usize] = i as u32;
        *slot += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cluster::reference::dpc_brute_force;
    use proptest::prelude::*;

    fn cfg(rho_min: u32, delta_min_m: f64, min_points: usize) -> ClusterConfig {
        ClusterConfig {
            dc_quantile: 0.02,
            rho_min,
            delta_min_m,
            min_points,
            roi_radius_m: 10.0,
        }
    }

    #[test]
    fn hand_computed_five_points() {
        // Points on a line at x = 0, 1, 2, 10, 11 (index order = scan order).
        // 10 pairs; q = 0.5 -> rank round(0.5·9) = 5 (0-based) of the sorted distances
        // [1,1,1,2,8,9,9,10,10,11] -> d_c = 9.
        let pts: Vec<Point2> = [0.0, 1.0, 2.0, 10.0, 11.0]
            .iter()
            .map(|&x| Point2::new(x, 0.0))
            .collect();
        let c = ClusterConfig {
            dc_quantile: 0.5,
            ..cfg(0, 3.0, 1)
        };
        let mut dpc = DensityPeaks::default();
        let r = dpc.run(&pts, &c).clone();
        assert_eq!(r.dc_m, 9.0);
        // ρ (d < 9): x=0:{1,2} 2; x=1:{0,2} 2; x=2:{0,1} 2 (10 is at 8 -> 3); recount:
        // x=2 -> d to 10 is 8 < 9, to 11 is 9 (not < 9): ρ=3. x=10: {2,11} = 2; x=11: {10} = 1.
        // x=1 -> to 10 is 9 (no): ρ=2. x=0: ρ=2.
        assert_eq!(r.rho, vec![2, 2, 3, 2, 1]);
        // Order: 2 (ρ3), then 0, 1, 3 (ρ2, by index), then 4.
        assert_eq!(r.order, vec![2, 0, 1, 3, 4]);
        // δ: first (x=2): max distance 9. x=0: nearest earlier {2} -> 2. x=1: earlier {2,0}: 1,1
        // tie -> earliest in order = point 2. x=10: earlier {2,0,1}: 8. x=11: 1 (to 10).
        assert_eq!(r.delta_m, vec![2.0, 1.0, 9.0, 8.0, 1.0]);
        assert_eq!(r.parent, vec![Some(2), Some(2), None, Some(2), Some(3)]);
        // Centres δ >= 3: points 2 and 3 -> labels {0,1,2} = 0, {10, 11} = 1.
        assert_eq!(r.labels, vec![Some(0), Some(0), Some(0), Some(1), Some(1)]);
        assert_eq!(r.centres, vec![2, 3]);
        // min_points = 3 drops the pair.
        let r3 = dpc.run(
            &pts,
            &ClusterConfig {
                min_points: 3,
                ..c.clone()
            },
        );
        assert_eq!(r3.labels, vec![Some(0), Some(0), Some(0), None, None]);
        assert_eq!(r3.centres, vec![2]);
        assert_eq!(dpc_brute_force(&pts, &c), {
            let mut d = DensityPeaks::default();
            d.run(&pts, &c).clone()
        });
    }

    #[test]
    fn degenerate_sets_are_defined() {
        let mut dpc = DensityPeaks::default();
        let c = cfg(0, 0.3, 1);
        let r = dpc.run(&[], &c);
        assert!(r.labels.is_empty() && r.centres.is_empty() && r.dc_m == 0.0);
        // One point: d_c = 0, ρ = 0, δ = 0 < 0.3 -> not a centre -> noise.
        let one = [Point2::new(1.0, 1.0)];
        let r = dpc.run(&one, &c);
        assert_eq!(r.labels, vec![None]);
        // With delta_min 0 it is its own cluster.
        let r = dpc.run(&one, &cfg(0, 0.0, 1));
        assert_eq!(r.labels, vec![Some(0)]);
        // Duplicates: all distances 0 -> d_c 0, every ρ 0.
        let dup = vec![Point2::new(2.0, 2.0); 100];
        let r = dpc.run(&dup, &cfg(0, 0.0, 1)).clone();
        assert_eq!(r.dc_m, 0.0);
        assert_eq!(r, dpc_brute_force(&dup, &cfg(0, 0.0, 1)));
    }

    #[test]
    fn large_clustered_set_matches_reference() {
        let pts = crate::lidar::synthetic::clustered_points(1500, 7);
        let c = cfg(0, 0.3, 5);
        let mut dpc = DensityPeaks::default();
        let fast = dpc.run(&pts, &c).clone();
        assert_eq!(fast, dpc_brute_force(&pts, &c));
        assert!(fast.centres.len() >= 10);
    }

    /// Both ways to finish δ (wider grids, direct scan) are exercised and exact.
    #[test]
    fn delta_tiers_and_direct_scans_match_reference() {
        let c = cfg(0, 0.3, 5);
        let (mut with_tiers, mut without) = (0, 0);
        for seed in 0..12u64 {
            // Uniform scatter: many local density peaks far from denser points.
            let mut rng = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
            let mut next = || {
                rng ^= rng << 13;
                rng ^= rng >> 7;
                rng ^= rng << 17;
                (rng >> 11) as f64 / (1u64 << 53) as f64
            };
            let n = 60 + 70 * seed as usize;
            let pts: Vec<Point2> = (0..n)
                .map(|_| Point2::new(next() * 8.0, next() * 3.0))
                .collect();
            // A small quantile leaves many points with no earlier one within the pair radius.
            let c = ClusterConfig {
                dc_quantile: if seed % 2 == 0 { 0.02 } else { 0.001 },
                ..c.clone()
            };
            let mut dpc = DensityPeaks::default();
            assert_eq!(dpc.run(&pts, &c), &dpc_brute_force(&pts, &c));
            if dpc.tier_grids > 0 {
                with_tiers += 1;
            } else {
                without += 1;
            }
        }
        assert!(with_tiers > 0 && without > 0, "{with_tiers} {without}");
    }

    #[test]
    fn counting_order_equals_the_sorted_order() {
        let mut counts = Vec::new();
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for rho in [vec![], vec![0], vec![3, 1, 3, 0, 2, 1, 3], vec![5; 9]] {
            density_order(&rho, &mut a);
            density_order_counting(&rho, &mut counts, &mut b);
            assert_eq!(a, b, "{rho:?}");
        }
    }

    /// The d_c hint carried from one set to the next changes the search, never the result:
    /// one reused instance over a sequence of very different sets equals fresh brute force.
    #[test]
    fn reused_instance_equals_brute_force_on_every_set() {
        let c = cfg(0, 0.3, 5);
        let mut dpc = DensityPeaks::default();
        let sets = [
            crate::lidar::synthetic::clustered_points(400, 3),
            vec![Point2::new(0.5, 0.5); 60],
            (0..300)
                .map(|i| Point2::new(i as f64 * 1e-4, 0.0))
                .collect(),
            crate::lidar::synthetic::clustered_points(90, 4)
                .into_iter()
                .map(|p| Point2::new(p.x * 100.0 + 1e5, p.y * 100.0))
                .collect(),
            vec![Point2::new(1.0, 2.0)],
            vec![],
            crate::lidar::synthetic::clustered_points(700, 5),
        ];
        for pts in sets.iter().chain(sets.iter().rev()) {
            assert_eq!(
                dpc.run(pts, &c),
                &dpc_brute_force(pts, &c),
                "n = {}",
                pts.len()
            );
            assert_eq!(
                dpc.cutoff_distance(pts, 0.02),
                crate::cluster::reference::cutoff_brute_force(pts, 0.02)
            );
        }
    }

    /// A 3200-beam scan of the six tubes and tree rows, with duplicated points: the pipeline's
    /// kind of input.
    #[test]
    fn scan_points_with_duplicates_match_reference() {
        use crate::lidar::synthetic::{scan_circles, six_tubes, tree_rows};
        let mut world = six_tubes();
        world.extend(tree_rows());
        let scan = scan_circles(Point2::origin(), 0.0, &world, 3200, 0.003, 0.002, 11);
        let mut pts: Vec<Point2> = scan
            .ranges_m
            .iter()
            .enumerate()
            .filter(|(_, r)| r.is_finite() && **r <= 3.0)
            .map(|(i, &r)| {
                let a = scan.angle_min_rad + i as f64 * scan.angle_increment_rad;
                Point2::new(r as f64 * a.cos(), r as f64 * a.sin())
            })
            .collect();
        let dup: Vec<Point2> = pts.iter().step_by(7).copied().collect();
        pts.extend(dup);
        let c = ClusterConfig::default();
        let mut dpc = DensityPeaks::default();
        assert_eq!(dpc.run(&pts, &c), &dpc_brute_force(&pts, &c));
    }

    fn point_set() -> impl Strategy<Value = Vec<Point2>> {
        prop_oneof![
            // Continuous random points.
            prop::collection::vec((-5.0..5.0f64, -5.0..5.0f64), 0..160),
            // Lattice points: many exact ties in distance and density.
            prop::collection::vec((-4i32..4, -4i32..4), 0..160).prop_map(|v| v
                .into_iter()
                .map(|(a, b)| (a as f64 * 0.25, b as f64 * 0.25))
                .collect()),
            // Tight blobs far apart.
            prop::collection::vec((0usize..4, -0.05..0.05f64, -0.05..0.05f64), 0..160).prop_map(
                |v| v
                    .into_iter()
                    .map(|(k, a, b)| (k as f64 * 1.5 + a, (k % 2) as f64 + b))
                    .collect()
            ),
        ]
        .prop_map(|v| v.into_iter().map(|(x, y)| Point2::new(x, y)).collect())
    }

    /// The scan `nearest_first` replaces: first strict minimum of `dist`.
    fn nearest_first_scan(p: &Point2, qs: &[Point2]) -> Option<(Real, usize)> {
        let mut best: Option<(Real, usize)> = None;
        for (k, q) in qs.iter().enumerate() {
            let d = dist(p, q);
            if best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, k));
            }
        }
        best
    }

    proptest! {
        /// Same point and same distance bits as the scan, with many exact and near ties (a
        /// lattice, points an ulp apart) and huge or tiny coordinates.
        #[test]
        fn nearest_first_equals_the_scan(
            pts in prop::collection::vec((-4i32..4, -4i32..4, 0u8..4), 0..60),
            px in -4i32..4,
            py in -4i32..4,
            scale in prop_oneof![Just(1.0f64), Just(0.1), Just(1e-160), Just(1e160), Just(3e307)],
        ) {
            let nudge = |v: f64, k: u8| match k {
                1 => f64::from_bits(v.to_bits() + 1),
                2 => v * (1.0 + f64::EPSILON),
                _ => v,
            };
            let qs: Vec<Point2> = pts
                .iter()
                .map(|&(x, y, k)| Point2::new(nudge(x as f64 * scale, k), y as f64 * scale))
                .collect();
            let p = Point2::new(px as f64 * scale, py as f64 * scale);
            let (a, b) = (nearest_first(&p, &qs), nearest_first_scan(&p, &qs));
            prop_assert_eq!(a.map(|(d, k)| (d.to_bits(), k)), b.map(|(d, k)| (d.to_bits(), k)));
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(160))]
        #[test]
        fn fast_equals_brute_force(
            pts in point_set(),
            q in 0.005..0.3f64,
            rho_min in 0u32..4,
            delta_min in 0.0..1.0f64,
            min_points in 1usize..6,
        ) {
            let c = ClusterConfig { dc_quantile: q, rho_min, delta_min_m: delta_min, min_points, roi_radius_m: 10.0 };
            let mut dpc = DensityPeaks::default();
            let fast = dpc.run(&pts, &c).clone();
            prop_assert_eq!(fast, dpc_brute_force(&pts, &c));
        }
    }
}
