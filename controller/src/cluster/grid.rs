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
    /// (row, column, point index), sorted.
    entries: Vec<(i64, i64, u32)>,
    /// (row, column, first entry, end entry), sorted.
    cells: Vec<(i64, i64, u32, u32)>,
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
            let (r, c) = self.key(p);
            self.entries.push((r, c, i as u32));
        }
        self.entries.sort_unstable();
        self.cells.clear();
        let mut start = 0usize;
        for k in 1..=self.entries.len() {
            let boundary = k == self.entries.len()
                || (self.entries[k].0, self.entries[k].1)
                    != (self.entries[start].0, self.entries[start].1);
            if boundary {
                let (r, c, _) = self.entries[start];
                self.cells.push((r, c, start as u32, k as u32));
                start = k;
            }
        }
    }

    fn key(&self, p: &Point2) -> (i64, i64) {
        (
            ((p.y - self.min_y) / self.cell).floor() as i64,
            ((p.x - self.min_x) / self.cell).floor() as i64,
        )
    }

    /// Calls `f(j)` for every point `j` in the 3×3 cells around `p` (including `p` itself if it
    /// is in the grid) until `f` returns `false`. Returns `false` if stopped early.
    pub fn for_each_near(&self, p: &Point2, mut f: impl FnMut(u32) -> bool) -> bool {
        let (r, c) = self.key(p);
        for row in r - 1..=r + 1 {
            let first = self
                .cells
                .partition_point(|&(cr, cc, _, _)| (cr, cc) < (row, c - 1));
            for &(cr, cc, s, e) in &self.cells[first..] {
                if cr != row || cc > c + 1 {
                    break;
                }
                for &(_, _, j) in &self.entries[s as usize..e as usize] {
                    if !f(j) {
                        return false;
                    }
                }
            }
        }
        true
    }
}
