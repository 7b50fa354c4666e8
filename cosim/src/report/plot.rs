//! Small, deterministic figures like the paper's Fig. 14–17: lines, circles and reference lines
//! in data coordinates, written as SVG (with text) and rasterised to PNG with tiny-skia (shapes
//! and tick marks; no text, which would need a font engine).

use std::fmt::Write as _;

/// One thing drawn in a figure, in data coordinates.
#[derive(Debug, Clone, PartialEq)]
pub enum Item {
    /// A polyline.
    Line {
        /// Vertices.
        points: Vec<[f64; 2]>,
        /// Colour.
        rgb: [u8; 3],
        /// Width (px).
        width_px: f64,
        /// Dashed.
        dashed: bool,
        /// Legend label ("" = none).
        label: String,
    },
    /// A circle of radius `radius` in data units.
    Circle {
        /// Centre.
        center: [f64; 2],
        /// Radius (data units).
        radius: f64,
        /// Fill colour and opacity (0..1), if filled.
        fill: Option<([u8; 3], f64)>,
        /// Outline colour, if outlined.
        stroke: Option<[u8; 3]>,
    },
    /// A horizontal reference line across the plot (e.g. the paper's bound).
    HLine {
        /// y value.
        y: f64,
        /// Colour.
        rgb: [u8; 3],
        /// Legend label ("" = none).
        label: String,
    },
}

/// A figure: axes, labels and items.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Title.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Same scale on both axes (trajectories).
    pub equal_aspect: bool,
    /// What to draw, back to front.
    pub items: Vec<Item>,
    /// Size (px).
    pub width_px: u32,
    /// Size (px).
    pub height_px: u32,
}

const MARGIN_L: f64 = 70.0;
const MARGIN_R: f64 = 20.0;
const MARGIN_T: f64 = 40.0;
const MARGIN_B: f64 = 50.0;

/// Data-to-pixel mapping of a figure.
#[derive(Debug, Clone, Copy)]
struct Frame {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    w: f64,
    h: f64,
}

impl Frame {
    /// The finite points of a series, projected to pixels (both backends draw these).
    fn finite_px<'a>(&'a self, points: &'a [[f64; 2]]) -> impl Iterator<Item = [f64; 2]> + 'a {
        points
            .iter()
            .filter(|p| p[0].is_finite() && p[1].is_finite())
            .map(|p| self.px(*p))
    }

    fn px(&self, p: [f64; 2]) -> [f64; 2] {
        let pw = self.w - MARGIN_L - MARGIN_R;
        let ph = self.h - MARGIN_T - MARGIN_B;
        [
            MARGIN_L + (p[0] - self.x0) / (self.x1 - self.x0) * pw,
            MARGIN_T + (self.y1 - p[1]) / (self.y1 - self.y0) * ph,
        ]
    }

    fn scale_x(&self) -> f64 {
        (self.w - MARGIN_L - MARGIN_R) / (self.x1 - self.x0)
    }
}

/// Tick positions: 1-2-5 steps, about five per axis.
fn ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = hi - lo;
    if !(span.is_finite() && span > 0.0) {
        return vec![lo];
    }
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let mut t = (lo / step).ceil() * step;
    let mut out = Vec::new();
    while t <= hi + 1e-9 * span && out.len() < 50 {
        out.push(if t.abs() < 1e-12 * span { 0.0 } else { t });
        t += step;
    }
    out
}

fn fmt_tick(v: f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

impl Figure {
    /// A figure of the default size (800 × 500).
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Self {
        Figure {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            equal_aspect: false,
            items: Vec::new(),
            width_px: 800,
            height_px: 500,
        }
    }

    fn frame(&self) -> Frame {
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        let mut add = |p: [f64; 2], r: f64| {
            if p[0].is_finite() && p[1].is_finite() {
                x0 = x0.min(p[0] - r);
                x1 = x1.max(p[0] + r);
                y0 = y0.min(p[1] - r);
                y1 = y1.max(p[1] + r);
            }
        };
        let mut hlines = Vec::new();
        for it in &self.items {
            match it {
                Item::Line { points, .. } => points.iter().for_each(|p| add(*p, 0.0)),
                Item::Circle { center, radius, .. } => add(*center, *radius),
                Item::HLine { y, .. } => hlines.push(*y),
            }
        }
        if x0 > x1 {
            (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
        }
        for y in hlines.into_iter().filter(|y| y.is_finite()) {
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        if x1 - x0 < 1e-9 {
            x0 -= 0.5;
            x1 += 0.5;
        }
        if y1 - y0 < 1e-9 {
            y0 -= 0.5;
            y1 += 0.5;
        }
        let (mx, my) = (0.04 * (x1 - x0), 0.06 * (y1 - y0));
        let (mut x0, mut x1, mut y0, mut y1) = (x0 - mx, x1 + mx, y0 - my, y1 + my);
        let (w, h) = (self.width_px as f64, self.height_px as f64);
        if self.equal_aspect {
            let pw = w - MARGIN_L - MARGIN_R;
            let ph = h - MARGIN_T - MARGIN_B;
            let s = ((x1 - x0) / pw).max((y1 - y0) / ph);
            let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
            x0 = cx - 0.5 * s * pw;
            x1 = cx + 0.5 * s * pw;
            y0 = cy - 0.5 * s * ph;
            y1 = cy + 0.5 * s * ph;
        }
        Frame {
            x0,
            x1,
            y0,
            y1,
            w,
            h,
        }
    }

    /// The figure as an SVG document.
    pub fn to_svg(&self) -> String {
        let f = self.frame();
        let mut s = String::new();
        let _ = writeln!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="12">"#,
            w = self.width_px,
            h = self.height_px
        );
        let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
        let (pl, pt) = (MARGIN_L, MARGIN_T);
        let (pr, pb) = (f.w - MARGIN_R, f.h - MARGIN_B);
        let _ = writeln!(
            s,
            r#"<clipPath id="plot"><rect x="{pl}" y="{pt}" width="{:.1}" height="{:.1}"/></clipPath>"#,
            pr - pl,
            pb - pt
        );
        // Grid and ticks.
        for t in ticks(f.x0, f.x1) {
            let x = f.px([t, f.y0])[0];
            let _ = writeln!(
                s,
                r##"<line x1="{x:.1}" y1="{pt}" x2="{x:.1}" y2="{pb}" stroke="#e4e4e4"/><text x="{x:.1}" y="{:.1}" text-anchor="middle">{}</text>"##,
                pb + 16.0,
                fmt_tick(t)
            );
        }
        for t in ticks(f.y0, f.y1) {
            let y = f.px([f.x0, t])[1];
            let _ = writeln!(
                s,
                r##"<line x1="{pl}" y1="{y:.1}" x2="{pr}" y2="{y:.1}" stroke="#e4e4e4"/><text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"##,
                pl - 6.0,
                y + 4.0,
                fmt_tick(t)
            );
        }
        let _ = writeln!(s, r#"<g clip-path="url(#plot)">"#);
        let mut legend = Vec::new();
        for it in &self.items {
            match it {
                Item::Line {
                    points,
                    rgb,
                    width_px,
                    dashed,
                    label,
                } => {
                    let mut d = String::new();
                    for (i, q) in f.finite_px(points).enumerate() {
                        let _ = write!(
                            d,
                            "{}{:.2},{:.2} ",
                            if i == 0 { "M" } else { "L" },
                            q[0],
                            q[1]
                        );
                    }
                    let dash = if *dashed {
                        r#" stroke-dasharray="6,4""#
                    } else {
                        ""
                    };
                    let _ = writeln!(
                        s,
                        r#"<path d="{}" fill="none" stroke="rgb({},{},{})" stroke-width="{width_px}"{dash}/>"#,
                        d.trim_end(),
                        rgb[0],
                        rgb[1],
                        rgb[2]
                    );
                    if !label.is_empty() {
                        legend.push((label.clone(), *rgb, *dashed));
                    }
                }
                Item::Circle {
                    center,
                    radius,
                    fill,
                    stroke,
                } => {
                    let q = f.px(*center);
                    let r = radius * f.scale_x();
                    let fill_s = match fill {
                        Some((c, a)) => format!(
                            r#"fill="rgb({},{},{})" fill-opacity="{a:.2}""#,
                            c[0], c[1], c[2]
                        ),
                        None => r#"fill="none""#.into(),
                    };
                    let stroke_s = match stroke {
                        Some(c) => format!(r#" stroke="rgb({},{},{})""#, c[0], c[1], c[2]),
                        None => String::new(),
                    };
                    let _ = writeln!(
                        s,
                        r#"<circle cx="{:.2}" cy="{:.2}" r="{r:.2}" {fill_s}{stroke_s}/>"#,
                        q[0], q[1]
                    );
                }
                Item::HLine { y, rgb, label } => {
                    let yy = f.px([f.x0, *y])[1];
                    let _ = writeln!(
                        s,
                        r#"<line x1="{pl}" y1="{yy:.2}" x2="{pr}" y2="{yy:.2}" stroke="rgb({},{},{})" stroke-dasharray="6,4"/>"#,
                        rgb[0], rgb[1], rgb[2]
                    );
                    if !label.is_empty() {
                        legend.push((label.clone(), *rgb, true));
                    }
                }
            }
        }
        let _ = writeln!(s, "</g>");
        let _ = writeln!(
            s,
            r#"<rect x="{pl}" y="{pt}" width="{:.1}" height="{:.1}" fill="none" stroke="black"/>"#,
            pr - pl,
            pb - pt
        );
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="24" text-anchor="middle" font-size="15">{}</text>"#,
            f.w / 2.0,
            esc(&self.title)
        );
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
            (pl + pr) / 2.0,
            f.h - 12.0,
            esc(&self.x_label)
        );
        let _ = writeln!(
            s,
            r#"<text x="16" y="{:.1}" text-anchor="middle" transform="rotate(-90 16 {:.1})">{}</text>"#,
            (pt + pb) / 2.0,
            (pt + pb) / 2.0,
            esc(&self.y_label)
        );
        // De-duplicated legend, top right.
        let mut seen: Vec<&str> = Vec::new();
        let mut row = 0.0;
        for (label, rgb, dashed) in &legend {
            if seen.contains(&label.as_str()) {
                continue;
            }
            seen.push(label);
            let y = pt + 16.0 + row * 16.0;
            let dash = if *dashed {
                r#" stroke-dasharray="6,4""#
            } else {
                ""
            };
            let _ = writeln!(
                s,
                r#"<line x1="{:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="rgb({},{},{})" stroke-width="2"{dash}/><text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"#,
                pr - 40.0,
                pr - 12.0,
                rgb[0],
                rgb[1],
                rgb[2],
                pr - 46.0,
                y + 4.0,
                esc(label)
            );
            row += 1.0;
        }
        s.push_str("</svg>\n");
        s
    }

    /// The figure as PNG bytes (shapes, grid and tick marks; no text).
    pub fn to_png(&self) -> Result<Vec<u8>, String> {
        use tiny_skia::{
            Color, FillRule, Paint, PathBuilder, Pixmap, Rect, Stroke, StrokeDash, Transform,
        };
        let f = self.frame();
        let mut pm = Pixmap::new(self.width_px, self.height_px).ok_or("empty figure")?;
        pm.fill(Color::WHITE);
        let paint = |rgb: [u8; 3], a: f64| {
            let mut p = Paint::default();
            p.set_color_rgba8(rgb[0], rgb[1], rgb[2], (a.clamp(0.0, 1.0) * 255.0) as u8);
            p.anti_alias = true;
            p
        };
        let stroke = |w: f64, dashed: bool| Stroke {
            width: w as f32,
            dash: if dashed {
                StrokeDash::new(vec![6.0, 4.0], 0.0)
            } else {
                None
            },
            ..Stroke::default()
        };
        let line =
            |pm: &mut Pixmap, a: [f64; 2], b: [f64; 2], rgb: [u8; 3], w: f64, dashed: bool| {
                let mut pb = PathBuilder::new();
                pb.move_to(a[0] as f32, a[1] as f32);
                pb.line_to(b[0] as f32, b[1] as f32);
                if let Some(path) = pb.finish() {
                    pm.stroke_path(
                        &path,
                        &paint(rgb, 1.0),
                        &stroke(w, dashed),
                        Transform::identity(),
                        None,
                    );
                }
            };
        let (pl, pt, pr, pb_) = (MARGIN_L, MARGIN_T, f.w - MARGIN_R, f.h - MARGIN_B);
        for t in ticks(f.x0, f.x1) {
            let x = f.px([t, f.y0])[0];
            line(&mut pm, [x, pt], [x, pb_], [228, 228, 228], 1.0, false);
            line(&mut pm, [x, pb_], [x, pb_ + 5.0], [0, 0, 0], 1.0, false);
        }
        for t in ticks(f.y0, f.y1) {
            let y = f.px([f.x0, t])[1];
            line(&mut pm, [pl, y], [pr, y], [228, 228, 228], 1.0, false);
            line(&mut pm, [pl - 5.0, y], [pl, y], [0, 0, 0], 1.0, false);
        }
        let clip = Rect::from_ltrb(pl as f32, pt as f32, pr as f32, pb_ as f32)
            .ok_or("figure too small")?;
        let mut mask = tiny_skia::Mask::new(self.width_px, self.height_px).ok_or("empty figure")?;
        mask.fill_path(
            &PathBuilder::from_rect(clip),
            FillRule::Winding,
            false,
            Transform::identity(),
        );
        for it in &self.items {
            match it {
                Item::Line {
                    points,
                    rgb,
                    width_px,
                    dashed,
                    ..
                } => {
                    let mut pb = PathBuilder::new();
                    for (i, q) in f.finite_px(points).enumerate() {
                        if i == 0 {
                            pb.move_to(q[0] as f32, q[1] as f32);
                        } else {
                            pb.line_to(q[0] as f32, q[1] as f32);
                        }
                    }
                    if let Some(path) = pb.finish() {
                        pm.stroke_path(
                            &path,
                            &paint(*rgb, 1.0),
                            &stroke(*width_px, *dashed),
                            Transform::identity(),
                            Some(&mask),
                        );
                    }
                }
                Item::Circle {
                    center,
                    radius,
                    fill,
                    stroke: st,
                } => {
                    let q = f.px(*center);
                    let r = (radius * f.scale_x()).max(0.5);
                    if let Some(path) = PathBuilder::from_circle(q[0] as f32, q[1] as f32, r as f32)
                    {
                        if let Some((c, a)) = fill {
                            pm.fill_path(
                                &path,
                                &paint(*c, *a),
                                FillRule::Winding,
                                Transform::identity(),
                                Some(&mask),
                            );
                        }
                        if let Some(c) = st {
                            pm.stroke_path(
                                &path,
                                &paint(*c, 1.0),
                                &stroke(1.0, false),
                                Transform::identity(),
                                Some(&mask),
                            );
                        }
                    }
                }
                Item::HLine { y, rgb, .. } => {
                    let yy = f.px([f.x0, *y])[1];
                    line(&mut pm, [pl, yy], [pr, yy], *rgb, 1.0, true);
                }
            }
        }
        let mut pb = PathBuilder::new();
        pb.push_rect(clip);
        if let Some(path) = pb.finish() {
            pm.stroke_path(
                &path,
                &paint([0, 0, 0], 1.0),
                &stroke(1.0, false),
                Transform::identity(),
                None,
            );
        }
        pm.encode_png().map_err(|e| e.to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fig() -> Figure {
        let mut f = Figure::new("ΔS <test>", "sample", "cm");
        f.items.push(Item::Line {
            points: vec![[0.0, 0.0], [10.0, 2.0], [20.0, -1.0]],
            rgb: [200, 0, 0],
            width_px: 1.5,
            dashed: false,
            label: "ours".into(),
        });
        f.items.push(Item::HLine {
            y: -2.5,
            rgb: [0, 0, 200],
            label: "paper".into(),
        });
        f.items.push(Item::Circle {
            center: [5.0, 1.0],
            radius: 1.0,
            fill: Some(([128, 128, 128], 0.4)),
            stroke: Some([0, 0, 0]),
        });
        f
    }

    #[test]
    fn ticks_are_round() {
        assert_eq!(ticks(0.0, 10.0), vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        assert_eq!(ticks(-2.6, 2.1).len(), 5);
        assert_eq!(fmt_tick(0.5), "0.5");
        assert_eq!(fmt_tick(-0.0), "0");
    }

    #[test]
    fn svg_has_items_text_and_is_deterministic() {
        let s = fig().to_svg();
        assert!(s.starts_with("<svg"));
        assert!(s.contains("ΔS &lt;test&gt;"));
        assert!(s.contains("<path d=\"M"));
        assert!(s.contains("<circle"));
        assert!(s.contains(">paper</text>"));
        assert_eq!(s, fig().to_svg());
    }

    #[test]
    fn png_is_a_png_of_the_right_size() {
        let png = fig().to_png().unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        // IHDR width and height.
        assert_eq!(u32::from_be_bytes(png[16..20].try_into().unwrap()), 800);
        assert_eq!(u32::from_be_bytes(png[20..24].try_into().unwrap()), 500);
        assert_eq!(png, fig().to_png().unwrap());
    }
}
