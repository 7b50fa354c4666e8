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
//! * `d_c`: a grid with cells of side `r` counts the pairs with `d ≤ r` (3×3 neighbourhoods,
//!   stopping early past a cap). A search on `r` (×4 / ÷4 steps, then geometric bisection) finds
//!   an `r` whose count lies in `[k+1, 2(k+1)+n]`; the distances of those pairs are collected and
//!   the rank-`k` one selected. Every pair shorter than it is within `r`, so the result is the
//!   exact rank-`k` distance. Cost: O(n log n) per probe (sort of cell keys) plus the pairs within
//!   the probe radius; the final collection holds O(k + n) distances instead of n²/2.
//! * ρ: one grid with cells of side `d_c`.
//! * δ: the nearest earlier point within the 3×3 cells of a grid of side `c`, accepted only if
//!   its distance is `≤ c` (then no unvisited point can be nearer, and all ties were visited).
//!   Points that find none retry on grids of side `4c, 16c, ...` until the cell covers the whole
//!   set, which always succeeds. Only density peaks climb far, so this is near-linear on scans.

use super::ClusterConfig;
use super::grid::{CellGrid, bounds, dist};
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

/// The bounding-box diagonal and the smallest grid cell used on it (which keeps cell coordinates
/// far from i64 overflow for any input).
fn extent_and_min_cell(points: &[Point2]) -> (Real, Real) {
    let (x0, y0, x1, y1) = bounds(points);
    let extent = ((x1 - x0).powi(2) + (y1 - y0).powi(2)).sqrt();
    (extent, if extent > 0.0 { extent * 1e-9 } else { 1.0 })
}

/// Reusable exact density-peak clustering (buffers kept between scans).
#[derive(Debug, Clone, Default)]
pub struct DensityPeaks {
    result: DpcResult,
    grid: CellGrid,
    tiers: Vec<CellGrid>,
    pairs: Vec<Real>,
    pos: Vec<u32>,
    pending: Vec<u32>,
    counts: Vec<usize>,
    renumber: Vec<Option<u32>>,
}

/// Below this many points the O(n²) scans are as fast as the grids.
const SMALL: usize = 48;

impl DensityPeaks {
    /// The last result.
    pub fn result(&self) -> &DpcResult {
        &self.result
    }

    /// Clusters `points` (finite, in scan order) by the definition in the module doc.
    pub fn run(&mut self, points: &[Point2], cfg: &ClusterConfig) -> &DpcResult {
        let n = points.len();
        let (extent, min_cell) = extent_and_min_cell(points);
        self.result.dc_m = self.cutoff(points, cfg.dc_quantile, extent, min_cell);
        let dc = self.result.dc_m;

        // Eq. (9)-(10): ρ with the cut-off kernel (strict <).
        let rho = &mut self.result.rho;
        rho.clear();
        rho.resize(n, 0);
        if dc > 0.0 {
            self.grid.build(points, dc.max(min_cell));
            let g = &self.grid;
            let sp = g.sorted_points();
            for c in 0..g.cell_count() {
                let spans = g.neighbour_spans(c);
                let (s0, e0) = g.cell_span(c);
                for a in s0..e0 {
                    let p = &sp[a];
                    let mut cnt = 0u32;
                    for &(lo, hi) in &spans {
                        for (b, q) in sp[lo..hi].iter().enumerate() {
                            if lo + b != a && dist(p, q) < dc {
                                cnt += 1;
                            }
                        }
                    }
                    rho[g.id(a) as usize] = cnt;
                }
            }
        }
        density_order(&self.result.rho, &mut self.result.order);
        self.pos.clear();
        self.pos.resize(n, 0);
        for (k, &i) in self.result.order.iter().enumerate() {
            self.pos[i as usize] = k as u32;
        }

        // Eq. (11): δ and the nearest earlier point.
        self.result.delta_m.clear();
        self.result.delta_m.resize(n, 0.0);
        self.result.parent.clear();
        self.result.parent.resize(n, None);
        if let Some(&first) = self.result.order.first() {
            let f = &points[first as usize];
            self.result.delta_m[first as usize] =
                points.iter().map(|q| dist(f, q)).fold(0.0, Real::max);
        }
        let mut tier_cell = dc.max(min_cell);
        let mut tiers_built = 0usize;
        let mut pending = std::mem::take(&mut self.pending);
        pending.clear();
        if n <= SMALL || dc <= 0.0 {
            pending.extend(self.result.order.iter().skip(1));
        } else {
            // Tier 0 on the ρ grid (cells of side d_c), swept cell by cell.
            let g = &self.grid;
            let sp = g.sorted_points();
            let res = &mut self.result;
            for c in 0..g.cell_count() {
                let spans = g.neighbour_spans(c);
                let (s0, e0) = g.cell_span(c);
                for a in s0..e0 {
                    let i = g.id(a) as usize;
                    let my = self.pos[i];
                    if my == 0 {
                        continue;
                    }
                    let p = &sp[a];
                    let mut best: Option<(Real, u32)> = None;
                    for &(lo, hi) in &spans {
                        for (b, q) in sp[lo..hi].iter().enumerate() {
                            let pj = self.pos[g.id(lo + b) as usize];
                            if pj < my {
                                let d = dist(p, q);
                                if d <= tier_cell && best.is_none_or(|bb| (d, pj) < bb) {
                                    best = Some((d, pj));
                                }
                            }
                        }
                    }
                    match best {
                        Some((d, pj)) => {
                            res.delta_m[i] = d;
                            res.parent[i] = Some(res.order[pj as usize]);
                        }
                        None => pending.push(i as u32),
                    }
                }
            }
            tier_cell *= 4.0;
        }
        if n > SMALL && !pending.is_empty() {
            loop {
                if tiers_built == self.tiers.len() {
                    self.tiers.push(CellGrid::default());
                }
                self.tiers[tiers_built].build(points, tier_cell);
                let grid = &self.tiers[tiers_built];
                tiers_built += 1;
                let last = tier_cell >= extent;
                let pos = &self.pos;
                let res = &mut self.result;
                pending.retain(|&i| {
                    let p = &points[i as usize];
                    let my = pos[i as usize];
                    let mut best: Option<(Real, u32)> = None;
                    grid.for_each_near(p, |j| {
                        let pj = pos[j as usize];
                        if pj < my {
                            let d = dist(p, &points[j as usize]);
                            if d <= tier_cell && best.is_none_or(|(bd, bp)| (d, pj) < (bd, bp)) {
                                best = Some((d, pj));
                            }
                        }
                        true
                    });
                    match best {
                        Some((d, pj)) => {
                            res.delta_m[i as usize] = d;
                            res.parent[i as usize] = Some(res.order[pj as usize]);
                            false
                        }
                        None => true,
                    }
                });
                if pending.is_empty() || last {
                    break;
                }
                tier_cell *= 4.0;
            }
        }
        // Whatever is left (small sets, or none if the tiers finished): scan earlier points.
        for &i in &pending {
            let p = &points[i as usize];
            let my = self.pos[i as usize] as usize;
            let mut best: Option<(Real, usize)> = None;
            for (k, &j) in self.result.order[..my].iter().enumerate() {
                let d = dist(p, &points[j as usize]);
                if best.is_none_or(|(bd, _)| d < bd) {
                    best = Some((d, k));
                }
            }
            if let Some((d, k)) = best {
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
        let (extent, min_cell) = extent_and_min_cell(points);
        self.cutoff(points, quantile, extent, min_cell)
    }

    /// Exact d_c without the all-pairs list (see the module doc).
    fn cutoff(&mut self, points: &[Point2], q: Real, extent: Real, min_cell: Real) -> Real {
        let n = points.len();
        let pairs = n * n.saturating_sub(1) / 2;
        if pairs == 0 {
            return 0.0;
        }
        let k = dc_rank(pairs, q);
        self.pairs.clear();
        if n <= SMALL {
            for (i, p) in points.iter().enumerate() {
                for b in &points[i + 1..] {
                    self.pairs.push(dist(p, b));
                }
            }
        } else {
            let need = k + 1;
            let cap = 2 * need + n;
            let (x0, y0, x1, y1) = bounds(points);
            let area = (x1 - x0) * (y1 - y0);
            let mut r = (q * area / std::f64::consts::PI)
                .sqrt()
                .max(q * extent)
                .max(min_cell);
            let (mut lo, mut hi): (Option<Real>, Option<Real>) = (None, None);
            let mut chosen = None;
            for _ in 0..64 {
                let c = self.count_within(points, r, cap, min_cell);
                if c < need {
                    lo = Some(r);
                } else if c > cap {
                    hi = Some(r);
                } else {
                    chosen = Some(r);
                    break;
                }
                let next = match (lo, hi) {
                    (Some(l), Some(h)) => (l * h).sqrt(),
                    (Some(l), None) => l * 4.0,
                    (None, Some(h)) => h / 4.0,
                    (None, None) => extent,
                };
                if next == r || next <= min_cell * 0.5 {
                    break;
                }
                r = next;
            }
            let r = chosen.or(hi).unwrap_or(extent.max(min_cell));
            if self.grid.cell() != r.max(min_cell) {
                self.grid.build(points, r.max(min_cell));
            }
            let g = &self.grid;
            let sp = g.sorted_points();
            for c in 0..g.cell_count() {
                let spans = g.neighbour_spans(c);
                let (s0, e0) = g.cell_span(c);
                for a in s0..e0 {
                    let p = &sp[a];
                    for &(lo, hi) in &spans {
                        // Each unordered pair once: the partner later in entry order.
                        for q in &sp[lo.max(a + 1)..hi.max(a + 1)] {
                            let d = dist(p, q);
                            if d <= r {
                                self.pairs.push(d);
                            }
                        }
                    }
                }
            }
        }
        if self.pairs.len() <= k {
            // Cannot happen (the collection covers every pair within r and there are >= k+1);
            // answer the largest collected distance rather than panic.
            return self.pairs.iter().copied().fold(0.0, Real::max);
        }
        let (_, kth, _) = self.pairs.select_nth_unstable_by(k, Real::total_cmp);
        *kth
    }

    /// Number of unordered pairs with `d ≤ r`, stopping once it exceeds `cap`.
    fn count_within(&mut self, points: &[Point2], r: Real, cap: usize, min_cell: Real) -> usize {
        self.grid.build(points, r.max(min_cell));
        let g = &self.grid;
        let sp = g.sorted_points();
        let mut ordered = 0usize;
        let limit = 2 * cap + 2;
        for c in 0..g.cell_count() {
            let spans = g.neighbour_spans(c);
            let (s0, e0) = g.cell_span(c);
            for a in s0..e0 {
                let p = &sp[a];
                for &(lo, hi) in &spans {
                    for (b, q) in sp[lo..hi].iter().enumerate() {
                        if lo + b != a && dist(p, q) <= r {
                            ordered += 1;
                        }
                    }
                }
                if ordered > limit {
                    return ordered / 2;
                }
            }
        }
        ordered / 2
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
