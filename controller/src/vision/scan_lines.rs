//! Scan lines (Eq. 26): seed points on the vertical centre line, horizontal scans to the left and
//! right edges of the track; PCLeft and PCRight are the mean pixel counts over the lines.

use serde::Serialize;

/// One scan line's result.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct ScanLine {
    /// Image row of the seed (0 = top).
    pub row: u32,
    /// pcl_i: track pixels from the centre line to the left track edge (or the frame edge).
    pub pcl: u32,
    /// pcr_i: track pixels from the centre line to the right track edge (or the frame edge).
    pub pcr: u32,
}

/// Columns the left and right scans start at: `ceil(w/2) − 1` and `floor(w/2)`. For an odd width
/// both are the centre column (the seed itself is counted on both sides); for an even width the
/// centre line runs between two columns and each side starts at its own. Mirroring the frame
/// thus swaps pcl and pcr exactly.
pub fn centre_columns(w: usize) -> (usize, usize) {
    (w.div_ceil(2).saturating_sub(1), w / 2)
}

/// Row of seed `i` of `n` in a frame `h` rows high: `floor((2i + 1)·h / 2n)`, evenly spread
/// over the frame, the first and last half a spacing from the edges.
pub fn seed_row(i: usize, n: usize, h: usize) -> usize {
    ((2 * i + 1) * h / (2 * n)).min(h.saturating_sub(1))
}

/// Eq. (26) on a packed mask (nonzero = track): fills `lines` (cleared first) with `n` lines and
/// returns (PCLeft, PCRight). A seed off the track gives 0 on that side. Nothing is read outside
/// `mask`; a too-short mask gives no lines and (0, 0).
pub fn scan_lines(
    mask: &[u8],
    w: usize,
    h: usize,
    n: usize,
    lines: &mut Vec<ScanLine>,
) -> (f64, f64) {
    lines.clear();
    if w == 0 || h == 0 || n == 0 || mask.len() < w * h {
        return (0.0, 0.0);
    }
    let (cl, cr) = centre_columns(w);
    let (mut sl, mut sr) = (0u64, 0u64);
    for i in 0..n {
        let y = seed_row(i, n, h);
        let row = &mask[y * w..(y + 1) * w];
        let pcl = row[..=cl].iter().rev().take_while(|&&m| m != 0).count() as u32;
        let pcr = row[cr..].iter().take_while(|&&m| m != 0).count() as u32;
        sl += u64::from(pcl);
        sr += u64::from(pcr);
        lines.push(ScanLine {
            row: y as u32,
            pcl,
            pcr,
        });
    }
    (sl as f64 / n as f64, sr as f64 / n as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_counts() {
        // 7 wide, track on columns 1..=4 of every row; centre column 3:
        // left from 3: cols 3,2,1 -> 3; right from 3: cols 3,4 -> 2.
        let row = [0u8, 1, 1, 1, 1, 0, 0];
        let mask: Vec<u8> = row.iter().copied().cycle().take(7 * 5).collect();
        let mut lines = Vec::new();
        let (l, r) = scan_lines(&mask, 7, 5, 11, &mut lines);
        assert_eq!((l, r), (3.0, 2.0));
        assert_eq!(lines.len(), 11);
        // Even width 6, track cols 0..=3: left starts at 2 -> 3, right starts at 3 -> 1.
        let row = [1u8, 1, 1, 1, 0, 0];
        let mask: Vec<u8> = row.iter().copied().cycle().take(6 * 3).collect();
        assert_eq!(scan_lines(&mask, 6, 3, 3, &mut lines), (3.0, 1.0));
        // Seed off the track.
        assert_eq!(scan_lines(&[0, 0, 0], 3, 1, 11, &mut lines), (0.0, 0.0));
        // Track to the frame edges counts to the edge; 1x1.
        assert_eq!(scan_lines(&[1], 1, 1, 11, &mut lines), (1.0, 1.0));
        assert_eq!(scan_lines(&[1], 2, 1, 11, &mut lines), (0.0, 0.0));
    }

    #[test]
    fn seeds_spread_over_the_frame() {
        let rows: Vec<usize> = (0..11).map(|i| seed_row(i, 11, 1100)).collect();
        assert_eq!(rows[0], 50);
        assert_eq!(rows[10], 1050);
        assert_eq!(seed_row(10, 11, 1), 0);
    }
}
