//! RGB -> H of HSV (paper §4.2), MATLAB `rgb2hsv` convention: H in [0, 1), red at 0, through
//! yellow (1/6), green (1/3), cyan, blue (2/3), magenta, back to red; gray pixels (max = min) get 0.
//!
//! The pipeline works on the 8-bit code `round(255·H)` (what `hue.png` holds), computed exactly in
//! integer arithmetic: no per-pixel division, bit-identical everywhere. [`hue_of_rgb`] is the
//! real-valued reference the code is tested against.

use super::frame::{FrameError, FrameView, PixelFormat};

/// H of HSV in [0, 1) for one 8-bit RGB pixel, as MATLAB `rgb2hsv` computes it.
pub fn hue_of_rgb(r: u8, g: u8, b: u8) -> f64 {
    let (r, g, b) = (f64::from(r), f64::from(g), f64::from(b));
    let v = r.max(g).max(b);
    let delta = v - r.min(g).min(b);
    if delta == 0.0 {
        return 0.0;
    }
    // MATLAB assigns the r, g, b branches in that order, later ones overwriting; at ties the
    // branches agree, so the order does not change the value.
    let h6 = if b == v {
        4.0 + (r - g) / delta
    } else if g == v {
        2.0 + (b - r) / delta
    } else {
        (g - b) / delta
    };
    let h = h6 / 6.0;
    if h < 0.0 { h + 1.0 } else { h }
}

/// `MAGIC[d] = ceil(2^32 / (12 d))`: `(x · MAGIC[d]) >> 32 == x / (12 d)` exactly for every
/// numerator [`hue_code_of_rgb`] forms (x < 3067·d; see the exhaustive test).
const MAGIC: [u64; 256] = {
    let mut t = [0u64; 256];
    let mut d = 1;
    while d < 256 {
        let div = 12 * d as u64;
        t[d] = (1u64 << 32).div_ceil(div);
        d += 1;
    }
    t
};

/// `round(255·H)` (halves up) for one pixel, exact: with N = 6·d·H (an integer in [0, 6d)),
/// the code is `floor((510·N + 6d) / (12d))`.
#[inline(always)]
pub fn hue_code_of_rgb(r: u8, g: u8, b: u8) -> u8 {
    let (ri, gi, bi) = (i32::from(r), i32::from(g), i32::from(b));
    let mx = ri.max(gi).max(bi);
    let d = mx - ri.min(gi).min(bi);
    let n = if mx == ri {
        gi - bi
    } else if mx == gi {
        2 * d + bi - ri
    } else {
        4 * d + ri - gi
    };
    let n = if n < 0 { n + 6 * d } else { n };
    let x = (510 * n + 6 * d) as u64;
    // `d` is in 0..=255; the mask only tells the compiler so (no bounds check).
    ((x * MAGIC[(d & 0xff) as usize]) >> 32) as u8
}

/// Offsets of R, G, B within a pixel of `format` (`None` for gray).
fn rgb_offsets(format: PixelFormat) -> Option<(usize, usize, usize)> {
    match format {
        PixelFormat::Gray8 => None,
        PixelFormat::Rgb8 | PixelFormat::Rgba8 => Some((0, 1, 2)),
        PixelFormat::Bgr8 | PixelFormat::Bgra8 => Some((2, 1, 0)),
    }
}

/// Fills `out` (packed, `width·height` bytes, resized if needed) with the 8-bit hue code of every
/// pixel of `frame`. Gray frames give all zeros (MATLAB: H = 0 where S = 0). The frame layout is
/// checked first, so no read goes outside `frame.data`.
pub fn hue_plane(frame: &FrameView, out: &mut Vec<u8>) -> Result<(), FrameError> {
    frame.validate()?;
    let w = frame.width as usize;
    out.resize(w * frame.height as usize, 0);
    for (y, dst) in out.chunks_exact_mut(w).enumerate() {
        hue_row(frame, y, dst);
    }
    Ok(())
}

/// Hue codes of row `y` of a frame that passed [`FrameView::validate`], into `dst`
/// (`width` bytes). A row outside the frame or a short `dst` leaves `dst` (or its tail) untouched
/// rather than reading out of bounds.
pub fn hue_row(frame: &FrameView, y: usize, dst: &mut [u8]) {
    let w = frame.width as usize;
    let bpp = frame.format.bytes_per_pixel();
    let start = y.saturating_mul(frame.stride_bytes);
    let Some(row) = frame.data.get(start..start.saturating_add(w * bpp)) else {
        return;
    };
    let Some((ro, go, bo)) = rgb_offsets(frame.format) else {
        dst.iter_mut().take(w).for_each(|o| *o = 0);
        return;
    };
    if bpp == 3 {
        for (px, o) in row.chunks_exact(3).zip(dst.iter_mut()) {
            *o = hue_code_of_rgb(px[ro], px[go], px[bo]);
        }
    } else {
        for (px, o) in row.chunks_exact(4).zip(dst.iter_mut()) {
            *o = hue_code_of_rgb(px[ro], px[go], px[bo]);
        }
    }
}

/// Share of pixels, sampled every `step` rows and columns, whose chroma `max(R,G,B) − min(R,G,B)`
/// is at least `min_chroma`: hue means nothing on grey, white or black pixels, so a frame with
/// almost none (blinded by the sun, lens covered, night) has no track to find whatever Otsu
/// splits. 1.0 for frames without colour (gray formats: their hue is constant anyway, which
/// the pipeline reports as a uniform image) and for an empty sample.
pub fn chromatic_fraction(frame: &FrameView, min_chroma: u8, step: usize) -> f64 {
    let (w, h) = (frame.width as usize, frame.height as usize);
    let bpp = frame.format.bytes_per_pixel();
    let Some((ro, go, bo)) = rgb_offsets(frame.format) else {
        return 1.0;
    };
    let step = step.max(1);
    let (mut n, mut chromatic) = (0u64, 0u64);
    for y in (0..h).step_by(step) {
        let start = y.saturating_mul(frame.stride_bytes);
        let Some(row) = frame.data.get(start..start.saturating_add(w * bpp)) else {
            continue;
        };
        for px in row.chunks_exact(bpp).step_by(step) {
            let (r, g, b) = (px[ro], px[go], px[bo]);
            let chroma = r.max(g).max(b) - r.min(g).min(b);
            n += 1;
            chromatic += u64::from(chroma >= min_chroma);
        }
    }
    if n == 0 {
        1.0
    } else {
        chromatic as f64 / n as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn primary_and_secondary_colours() {
        assert_eq!(hue_of_rgb(255, 0, 0), 0.0);
        assert!((hue_of_rgb(255, 255, 0) - 1.0 / 6.0).abs() < 1e-15);
        assert!((hue_of_rgb(0, 255, 0) - 1.0 / 3.0).abs() < 1e-15);
        assert!((hue_of_rgb(0, 0, 255) - 2.0 / 3.0).abs() < 1e-15);
        assert!((hue_of_rgb(255, 0, 255) - 5.0 / 6.0).abs() < 1e-15);
        assert_eq!(hue_of_rgb(77, 77, 77), 0.0);
        // Hand value: (200, 100, 50): max r, delta 150, h6 = (100-50)/150 = 1/3, H = 1/18.
        assert!((hue_of_rgb(200, 100, 50) - 1.0 / 18.0).abs() < 1e-15);
        // Just below red on the magenta side wraps to just under 1.
        assert!(hue_of_rgb(255, 0, 1) > 0.99);
        assert_eq!(hue_code_of_rgb(200, 100, 50), 14); // 255/18 = 14.17
        assert_eq!(hue_code_of_rgb(0, 0, 255), 170);
        assert_eq!(hue_code_of_rgb(255, 0, 1), 255);
    }

    #[test]
    fn code_is_exact_rounding_of_the_reference_for_every_colour_class() {
        // Every (N, d) numerator the code can see, against exact integer arithmetic.
        for d in 1u64..256 {
            for n in 0..6 * d {
                let x = 510 * n + 6 * d;
                assert_eq!((x * MAGIC[d as usize]) >> 32, x / (12 * d), "n={n} d={d}");
            }
        }
        // And against the f64 reference on a lattice of colours.
        for r in (0..=255u16).step_by(5) {
            for g in (0..=255u16).step_by(7) {
                for b in (0..=255u16).step_by(3) {
                    let (r, g, b) = (r as u8, g as u8, b as u8);
                    let reference = 255.0 * hue_of_rgb(r, g, b);
                    let code = f64::from(hue_code_of_rgb(r, g, b));
                    assert!((code - reference).abs() <= 0.5 + 1e-9, "{r},{g},{b}");
                }
            }
        }
    }

    #[test]
    fn plane_handles_formats_and_strides() {
        // 2x2 with a padded stride of 8: red, green / blue, gray.
        let mut rgb = vec![9u8; 16];
        rgb[0..6].copy_from_slice(&[255, 0, 0, 0, 255, 0]);
        rgb[8..14].copy_from_slice(&[0, 0, 255, 10, 10, 10]);
        let f = |format, stride, data: &'static [u8]| FrameView {
            stamp_us: 0,
            width: 2,
            height: 2,
            stride_bytes: stride,
            format,
            data,
        };
        let rgb: &'static [u8] = rgb.leak();
        let mut out = Vec::new();
        hue_plane(&f(PixelFormat::Rgb8, 8, rgb), &mut out).unwrap();
        assert_eq!(out, vec![0, 85, 170, 0]);
        hue_plane(&f(PixelFormat::Bgr8, 8, rgb), &mut out).unwrap();
        assert_eq!(out, vec![170, 85, 0, 0]);
        hue_plane(&f(PixelFormat::Gray8, 8, rgb), &mut out).unwrap();
        assert_eq!(out, vec![0; 4]);
        assert!(hue_plane(&f(PixelFormat::Rgb8, 8, &rgb[..13]), &mut out).is_err());
        assert!(hue_plane(&f(PixelFormat::Rgba8, 7, rgb), &mut out).is_err());
    }

    #[test]
    fn chromatic_fraction_tells_a_washed_out_frame_from_a_coloured_one() {
        use crate::vision::frame::PixelFormat;
        let (w, h) = (8usize, 4usize);
        // Left half blue (chroma 160), right half near-white (chroma 6).
        let data: Vec<u8> = (0..w * h)
            .flat_map(|i| {
                if i % w < w / 2 {
                    [40, 90, 200]
                } else {
                    [250, 255, 249]
                }
            })
            .collect();
        let f = FrameView {
            width: w as u32,
            height: h as u32,
            stride_bytes: w * 3,
            format: PixelFormat::Rgb8,
            stamp_us: 0,
            data: &data,
        };
        assert_eq!(chromatic_fraction(&f, 24, 1), 0.5);
        assert_eq!(chromatic_fraction(&f, 200, 1), 0.0);
        assert_eq!(chromatic_fraction(&f, 0, 2), 1.0);
    }
}
