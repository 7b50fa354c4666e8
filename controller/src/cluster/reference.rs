//! The O(n²) definition of density-peak clustering, computed literally: the oracle the fast
//! [`DensityPeaks`](super::DensityPeaks) is tested and benchmarked against. Never used by the
//! pipeline.

use super::ClusterConfig;
use super::dpc::{DpcResult, dc_rank};
use super::grid::dist;
use crate::math::{Point2, Real};

/// d_c by brute force: all `n(n−1)/2` distances materialised and sorted ascending, the one at rank
/// `round(q·(P−1))` taken; 0 with fewer than two points.
pub fn cutoff_brute_force(points: &[Point2], quantile: Real) -> Real {
    let n = points.len();
    let mut all = Vec::with_capacity(n * n.saturating_sub(1) / 2);
    for i in 0..n {
        for j in i + 1..n {
            all.push(dist(&points[i], &points[j]));
        }
    }
    all.sort_by(Real::total_cmp);
    if all.is_empty() {
        0.0
    } else {
        all[dc_rank(all.len(), quantile)]
    }
}

/// Density-peak clustering by brute force: every pairwise distance materialised and sorted, ρ and
/// δ by double loops. Same definition as [`super::dpc`].
pub fn dpc_brute_force(points: &[Point2], cfg: &ClusterConfig) -> DpcResult {
    let n = points.len();
    let dc = cutoff_brute_force(points, cfg.dc_quantile);
    let rho: Vec<u32> = (0..n)
        .map(|i| {
            (0..n)
                .filter(|&j| j != i && dist(&points[i], &points[j]) < dc)
                .count() as u32
        })
        .collect();
    let mut order: Vec<u32> = (0..n as u32).collect();
    order.sort_by(|&a, &b| rho[b as usize].cmp(&rho[a as usize]).then(a.cmp(&b)));
    let mut delta = vec![0.0; n];
    let mut parent = vec![None; n];
    for (k, &i) in order.iter().enumerate() {
        let i = i as usize;
        if k == 0 {
            delta[i] = (0..n)
                .map(|j| dist(&points[i], &points[j]))
                .fold(0.0, Real::max);
            continue;
        }
        let mut best = Real::INFINITY;
        for &j in &order[..k] {
            let d = dist(&points[i], &points[j as usize]);
            if d < best {
                best = d;
                parent[i] = Some(j);
            }
        }
        delta[i] = best;
    }
    // Labels: centres in order get provisional ids; the rest follow their parent.
    let is_centre = |i: usize| rho[i] >= cfg.rho_min && delta[i] >= cfg.delta_min_m;
    let mut provisional: Vec<Option<usize>> = vec![None; n];
    let mut centre_of: Vec<usize> = Vec::new();
    for &i in &order {
        let i = i as usize;
        provisional[i] = if is_centre(i) {
            centre_of.push(i);
            Some(centre_of.len() - 1)
        } else {
            parent[i].and_then(|p| provisional[p as usize])
        };
    }
    let sizes: Vec<usize> = (0..centre_of.len())
        .map(|l| provisional.iter().filter(|&&x| x == Some(l)).count())
        .collect();
    let kept: Vec<usize> = (0..centre_of.len())
        .filter(|&l| sizes[l] >= cfg.min_points)
        .collect();
    let labels = provisional
        .iter()
        .map(|x| x.and_then(|l| kept.iter().position(|&k| k == l).map(|p| p as u32)))
        .collect();
    DpcResult {
        dc_m: dc,
        rho,
        delta_m: delta,
        order,
        parent,
        labels,
        centres: kept.iter().map(|&l| centre_of[l] as u32).collect(),
    }
}
