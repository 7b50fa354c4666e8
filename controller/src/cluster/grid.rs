//! A uniform grid over a point set as a cell list: a dense table of cell heads plus one "next"
//! link per point, built in O(n) (no sort, no hash map). Used by the exact density-peak
//! clustering.
//!
//! The grid is built for a search radius `r`: its cells are at least `r` wide (plus a margin for
//! rounding), so any two points within `r` of each other lie in the same or in adjacent cells. When
//! cells of side `r` would be too many for the table ([`MAX_CELLS`]), the cells grow; that only
//! makes neighbourhoods larger, never incomplete.

use crate::math::{Point2, Real};

/// The distance every clustering stage uses: `sqrt(dx² + dy²)` (symmetric bit for bit).
#[inline]
pub fn dist(a: &Point2, b: &Point2) -> Real {
    dist_sq(a, b).sqrt()
}

/// Squared distance, computed exactly as inside [`dist`].
#[inline]
pub fn dist_sq(a: &Point2, b: &Point2) -> Real {
    let dx = a.x - b.x;
    let dy = a.y - b.y;
    dx * dx + dy * dy
}

/// Bounding box `(min_x, min_y, max_x, max_y)` of finite points; zeros for an empty set.
pub fn bounds(points: &[Point2]) -> (Real, Real, Real, Real) {
    if points.is_empty() {
        return (0.0, 0.0, 0.0, 0.0);
    }
    points.iter().fold(
        (Real::MAX, Real::MAX, Real::MIN, Real::MIN),
        |(a, b, c, d), p| (a.min(p.x), b.min(p.y), c.max(p.x), d.max(p.y)),
    )
}

/// `⌊offset · scale⌋` clamped into `0..=last` (NaN: 0), as `(offset · scale) as usize` then
/// `.min(last)` gives it, but through `i64`, which x86-64 converts in one instruction (`as usize`
/// takes several). Used for grid cells and for the d_c selection's buckets.
#[inline]
pub fn index_of(offset: Real, scale: Real, last: usize) -> usize {
    ((offset * scale) as i64).clamp(0, last as i64) as usize
}

/// Most cells the head table holds (256 KiB of `u32`); larger grids get wider cells.
pub const MAX_CELLS: usize = 1 << 16;

/// End of a cell's chain.
const NONE: u32 = u32::MAX;

/// Points bucketed into square cells; see the module doc.
#[derive(Debug, Clone, Default)]
pub struct CellGrid {
    radius: Real,
    cell: Real,
    inv_cell: Real,
    min_x: Real,
    min_y: Real,
    cols: usize,
    rows: usize,
    /// First point of each cell, `NONE` if empty. Between builds every entry is `NONE` (a build
    /// resets only the cells the previous build used).
    head: Vec<u32>,
    /// Next point in the same cell, `NONE` at the end.
    next: Vec<u32>,
    /// Cell of each point.
    cell_of: Vec<u32>,
    /// Row of each point's cell (kept so the pair loops need no division by `cols`).
    row_of: Vec<u32>,
}

impl CellGrid {
    /// The radius the grid was last built for.
    pub fn radius(&self) -> Real {
        self.radius
    }

    /// Rebuilds the grid over `points` (bounding box `bbox`, as [`bounds`] gives it) so that
    /// every pair within `radius` (> 0) lies in the same or in adjacent cells. Reuses the buffers.
    pub fn build(&mut self, points: &[Point2], bbox: (Real, Real, Real, Real), radius: Real) {
        for &c in &self.cell_of {
            self.head[c as usize] = NONE;
        }
        let (x0, y0, x1, y1) = bbox;
        let magnitude = x0.abs().max(x1.abs()).max(y0.abs()).max(y1.abs());
        // The margin covers the rounding of `(x − min) / cell`: two points within `radius` then
        // never land two cells apart.
        let mut cell = radius * (1.0 + 1e-9) + 8.0 * Real::EPSILON * magnitude;
        if cell.is_nan() || cell <= 0.0 {
            cell = 1.0;
        }
        let (w, h) = (x1 - x0, y1 - y0);
        let dims = |cell: Real| ((w / cell).floor() + 1.0, (h / cell).floor() + 1.0);
        // Bounded: every doubling halves both dimensions (and non-finite input stops at once).
        for _ in 0..2100 {
            let (c, r) = dims(cell);
            if c * r <= MAX_CELLS as Real || !(c * r).is_finite() {
                break;
            }
            cell *= 2.0;
        }
        let (c, r) = dims(cell);
        self.cols = (c as usize).clamp(1, MAX_CELLS);
        self.rows = (r as usize).clamp(1, MAX_CELLS / self.cols);
        self.radius = radius;
        self.cell = cell;
        self.inv_cell = 1.0 / cell;
        self.min_x = x0;
        self.min_y = y0;
        let cells = self.cols * self.rows;
        if self.head.len() < cells {
            self.head.resize(cells, NONE);
        }
        self.next.clear();
        self.next.resize(points.len(), NONE);
        self.cell_of.clear();
        // Inserting in reverse keeps each chain in ascending point order.
        self.cell_of.resize(points.len(), 0);
        self.row_of.clear();
        self.row_of.resize(points.len(), 0);
        for (i, p) in points.iter().enumerate().rev() {
            let (row, col) = self.cell_row_col(p);
            let c = row * self.cols + col;
            self.cell_of[i] = c as u32;
            self.row_of[i] = row as u32;
            self.next[i] = self.head[c];
            self.head[c] = i as u32;
        }
    }

    /// Row and column of `p`'s cell (coordinates clamp into the grid, NaN goes to 0). `p − min` is
    /// never negative for the points the grid was built on, so truncation is the floor.
    #[inline]
    fn cell_row_col(&self, p: &Point2) -> (usize, usize) {
        let col = index_of(p.x - self.min_x, self.inv_cell, self.cols - 1);
        let row = index_of(p.y - self.min_y, self.inv_cell, self.rows - 1);
        (row, col)
    }

    /// Calls `f(i, j)` (`i ≠ j`) once for every unordered pair of points in the same or in
    /// adjacent cells (a superset of the pairs within the radius), point by point in index order
    /// of `i`, until `f` returns `false`. Returns `false` if stopped early.
    #[inline]
    pub fn for_each_candidate_pair(&self, mut f: impl FnMut(u32, u32) -> bool) -> bool {
        let (cols, rows) = (self.cols, self.rows);
        let (head, next) = (&self.head[..], &self.next[..]);
        for i in 0..next.len() {
            let (c, row) = (self.cell_of[i] as usize, self.row_of[i] as usize);
            let col = c - row * cols;
            // Same cell (the points after i in its chain), then the four "forward" neighbours:
            // east, and the three cells of the next row. Every pair of adjacent cells has exactly
            // one of them forward of the other.
            let mut starts = [NONE; 5];
            starts[0] = next[i];
            if col + 1 < cols {
                starts[1] = head[c + 1];
            }
            if row + 1 < rows {
                let below = c + cols;
                if col > 0 {
                    starts[2] = head[below - 1];
                }
                starts[3] = head[below];
                if col + 1 < cols {
                    starts[4] = head[below + 1];
                }
            }
            for mut j in starts {
                while j != NONE {
                    if !f(i as u32, j) {
                        return false;
                    }
                    j = next[j as usize];
                }
            }
        }
        true
    }

    /// Calls `f(j)` for every point `j` in the 3×3 cells around point `i`'s cell (including `i`
    /// itself).
    pub fn for_each_near(&self, i: u32, mut f: impl FnMut(u32)) {
        let (c, row) = (
            self.cell_of[i as usize] as usize,
            self.row_of[i as usize] as usize,
        );
        let col = c - row * self.cols;
        let (c0, c1) = (col.saturating_sub(1), (col + 1).min(self.cols - 1));
        for r in row.saturating_sub(1)..=(row + 1).min(self.rows - 1) {
            for cell in r * self.cols + c0..=r * self.cols + c1 {
                let mut j = self.head[cell];
                while j != NONE {
                    f(j);
                    j = self.next[j as usize];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Every pair within the radius is offered exactly once, whatever the cell count.
        #[test]
        fn candidate_pairs_cover_the_radius_once(
            pts in prop::collection::vec((-3.0..3.0f64, -3.0..3.0f64), 0..120),
            radius in 1e-6..4.0f64,
            tiny in proptest::bool::ANY,
        ) {
            let mut pts: Vec<Point2> = pts.into_iter().map(|(x, y)| Point2::new(x, y)).collect();
            if tiny {
                // A far-away, spread-out set with a tiny radius: the cells must grow.
                pts.push(Point2::new(1e6, -1e6));
            }
            let mut g = CellGrid::default();
            g.build(&pts, bounds(&pts), radius);
            let mut seen = std::collections::BTreeMap::new();
            g.for_each_candidate_pair(|i, j| {
                *seen.entry((i.min(j), i.max(j))).or_insert(0) += 1;
                true
            });
            prop_assert!(seen.values().all(|&c| c == 1));
            for i in 0..pts.len() {
                for j in i + 1..pts.len() {
                    if dist(&pts[i], &pts[j]) <= radius {
                        prop_assert!(seen.contains_key(&(i as u32, j as u32)), "{i} {j}");
                    }
                }
            }
            // A rebuild over other points leaves no stale chains.
            let half = &pts[..pts.len() / 2];
            g.build(half, bounds(half), radius * 2.0);
            g.for_each_candidate_pair(|i, j| {
                assert!((i as usize) < half.len() && (j as usize) < half.len());
                true
            });
        }
    }
}
