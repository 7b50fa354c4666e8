//! A uniform grid over a point set, stored as sorted cell keys (no hash map, no dense array), so
//! any cell size works whatever the extent. Used by the exact density-peak clustering.

use crate::math::{Point2, Real};

/// Points bucketed into square cells of side `cell`; neighbourhood queries visit the 3×3 cells
/// around a point, which covers every point within distance `cell` of it.
#[derive(Debug, Clone, Default)]
pub struct CellGrid {
    cell: Real,
    min_x: Real,
    min_y: Real,
    /// (cell key, point index), sorted. Key = row << 32 | column, both offset by 1 so that the
    /// neighbours of row/column 0 do not underflow.
    entries: Vec<(u64, u32)>,
    /// (cell key, first entry, end entry), sorted.
    cells: Vec<(u64, u32, u32)>,
    /// The points in entry order (for cache-friendly sweeps).
    sorted: Vec<Point2>,
}

/// The distance every clustering stage uses: `sqrt(dx² + dy²)` (symmetric bit for bit).
#[inline]
pub fn dist(a: &Point2, b: &Point2) -> Real {
    let dx = a.x - b.x;
    let dy = a.y - b.y;
    (dx * dx + dy * dy).sqrt()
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

/// Cell coordinates stay below this (the caller's smallest cell is 1e-9 of the extent).
const MAX_COORD: Real = (1u64 << 31) as Real;

impl CellGrid {
    /// Side of the cells.
    pub fn cell(&self) -> Real {
        self.cell
    }

    /// Rebuilds the grid over `points` with cells of side `cell` (> 0), reusing the buffers.
    pub fn build(&mut self, points: &[Point2], cell: Real) {
        let (min_x, min_y, _, _) = bounds(points);
        self.cell = cell;
        self.min_x = min_x;
        self.min_y = min_y;
        self.entries.clear();
        for (i, p) in points.iter().enumerate() {
            let (r, c) = self.coords(p);
            self.entries.push((key(r, c), i as u32));
        }
        self.entries.sort_unstable();
        self.sorted.clear();
        self.sorted
            .extend(self.entries.iter().map(|&(_, i)| points[i as usize]));
        self.cells.clear();
        let mut start = 0usize;
        for k in 1..=self.entries.len() {
            if k == self.entries.len() || self.entries[k].0 != self.entries[start].0 {
                self.cells
                    .push((self.entries[start].0, start as u32, k as u32));
                start = k;
            }
        }
    }

    /// Number of non-empty cells.
    pub fn cell_count(&self) -> usize {
        self.cells.len()
    }

    /// Entries `[start, end)` of cell `c`.
    pub fn cell_span(&self, c: usize) -> (usize, usize) {
        (self.cells[c].1 as usize, self.cells[c].2 as usize)
    }

    /// The points in entry order; entry `e` is point `id(e)`.
    pub fn sorted_points(&self) -> &[Point2] {
        &self.sorted
    }

    /// Original index of entry `e`.
    #[inline]
    pub fn id(&self, e: usize) -> u32 {
        self.entries[e].1
    }

    /// The 3×3 neighbourhood of cell `c` as three entry spans, one per row: within a row the
    /// cells of columns `col−1 ..= col+1` are adjacent in the sorted entries.
    pub fn neighbour_spans(&self, c: usize) -> [(usize, usize); 3] {
        let k = self.cells[c].0;
        let (row, col) = (k >> 32, k & 0xFFFF_FFFF);
        let mut out = [(0, 0); 3];
        for (slot, r) in out.iter_mut().zip([row - 1, row, row + 1]) {
            let (lo, hi) = (key(r, col - 1), key(r, col + 1));
            let a = self.cells.partition_point(|&(k, _, _)| k < lo);
            let b = self.cells.partition_point(|&(k, _, _)| k <= hi);
            if a < b {
                *slot = (self.cells[a].1 as usize, self.cells[b - 1].2 as usize);
            }
        }
        out
    }

    /// Row and column of `p`, offset by 1 (NaN and out-of-range inputs clamp, never panic).
    fn coords(&self, p: &Point2) -> (u64, u64) {
        let f = |v: Real| (v / self.cell).floor().clamp(0.0, MAX_COORD) as u64 + 1;
        (f(p.y - self.min_y), f(p.x - self.min_x))
    }

    /// Calls `f(j)` for every point `j` in the 3×3 cells around `p` (including `p` itself if it
    /// is in the grid) until `f` returns `false`. Returns `false` if stopped early.
    #[inline]
    pub fn for_each_near(&self, p: &Point2, mut f: impl FnMut(u32) -> bool) -> bool {
        let (r, c) = self.coords(p);
        for row in r - 1..=r + 1 {
            let (lo, hi) = (key(row, c - 1), key(row, c + 1));
            let first = self.cells.partition_point(|&(k, _, _)| k < lo);
            for &(k, s, e) in &self.cells[first..] {
                if k > hi {
                    break;
                }
                for &(_, j) in &self.entries[s as usize..e as usize] {
                    if !f(j) {
                        return false;
                    }
                }
            }
        }
        true
    }
}

#[inline]
fn key(row: u64, col: u64) -> u64 {
    (row << 32) | col
}
