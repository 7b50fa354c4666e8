//! Camera sensor: settings and a renderer of the ground the robot's camera sees — soil with a
//! texture, the coloured guide track, obstacle and trunk footprints, canopy shadows, a global
//! lighting gain (a gain of 4 or more saturates the frame: "blinding" light) and seeded noise.
//!
//! Geometry comes from the controller's own [`CameraModel`] (the paper's intrinsics and
//! distortion, Eq. 6–8, scaled to the frame, and the mounting of `[vision.camera]`), so the
//! renderer and the vision pipeline share one implementation of the camera.
//!
//! Cheap by construction: a ground-plane camera with pitch only maps each row of the
//! *undistorted* ("virtual") image to a straight line on the ground along which the ground point
//! is affine in the column. So each row is rendered from two ground points: the track band (edge
//! rectangles and joint discs), footprints and shadows become column intervals, solved in closed
//! form. The lens distortion is a nearest-neighbour map from output pixels to virtual pixels
//! ([`lens_map`], computed once at construction), stored as runs of output pixels whose sources
//! are consecutive pixels of one virtual row.
//!
//! Per frame: one pass culls the track edges, footprints and shadows to those near the frame's
//! ground footprint. Then each band of output rows (one per render thread, see
//! [`CameraRenderer::set_threads`]) walks its runs grouped by virtual row: per virtual row the
//! class and shade intervals are solved once and cut the row into segments of one class and
//! shade; the columns the group's runs need are painted into a row buffer, one colour per span
//! of pixels sharing segment and texture cell (the cell crossings are walked exactly in the
//! 32.32 fixed-point texture step, so a span equals stepping pixel by pixel), each span as whole
//! 16-pixel groups that the next span overwrites; then each run is copied from the row buffer
//! into the frame with its noise added (saturating byte arithmetic, AVX2 where available), so
//! the frame is written once. Every output pixel is coloured by the same arithmetic whichever
//! band holds it, so frames are bit-identical for any thread count. With one thread a frame
//! allocates nothing (once the row scratch has grown);
//! with more, it runs its bands in a `std::thread::scope` (one spawn per extra thread).
//!
//! Noise: a table of [`NOISE_TABLE_BYTES`] N(0, σ²) samples (each one of the 256 quantiles of
//! N(0, σ²), chosen by a random byte) is drawn once per renderer from the camera's
//! [`CounterRng`]; every [`NOISE_BLOCK_BYTES`] block of a frame adds a window of that table at
//! an offset drawn per (frame, block). Departure: the noise of two frames is not independent
//! (both are windows of one 256 KiB table, at random offsets); per frame it has the requested
//! spread and no structure the vision pipeline could lock onto. No f64 transcendental is
//! evaluated per pixel.
//!
//! Departures: obstacles and trunks are drawn as their ground footprints, not as upright
//! solids (the vision pipeline only looks for the track on the ground); there is no sky
//! (rows at or above the horizon are flat grey).

pub mod lens_map;

use super::robot::Pose2;
use super::world::{ObstacleKind, World};
use crate::rng::{CounterRng, stream};
use agrinav_controller::math::Point2;
use agrinav_controller::vision::{CameraModel, FrameView, PixelFormat};
use serde::{Deserialize, Serialize};

/// Camera settings (a scenario's `[camera]` table). Intrinsics, distortion and mounting come
/// from the controller's `[vision.camera]`, scaled to `width_px` × `height_px`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraParams {
    /// False: no camera frames (LiDAR-only run).
    pub enabled: bool,
    /// Frame width (pixels).
    pub width_px: u32,
    /// Frame height (pixels).
    pub height_px: u32,
    /// Frames per second (Hz).
    pub rate_hz: f64,
    /// Standard deviation of the per-pixel noise (8-bit levels).
    pub noise_sigma: f64,
}

impl Default for CameraParams {
    fn default() -> Self {
        CameraParams {
            enabled: true,
            width_px: 640,
            height_px: 480,
            rate_hz: 10.0,
            noise_sigma: 3.0,
        }
    }
}

impl CameraParams {
    /// Checks every field's range (errors name `camera.<field>`).
    pub fn validate(&self) -> Result<(), crate::scenario::ScenarioError> {
        let bad = |f: &str, r: String| {
            Err(crate::scenario::ScenarioError::Invalid {
                field: format!("camera.{f}"),
                reason: r,
            })
        };
        if !(8..=8192).contains(&self.width_px) {
            return bad(
                "width_px",
                format!("must be in [8, 8192], got {}", self.width_px),
            );
        }
        if !(8..=8192).contains(&self.height_px) {
            return bad(
                "height_px",
                format!("must be in [8, 8192], got {}", self.height_px),
            );
        }
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0 && self.rate_hz <= 1000.0) {
            return bad(
                "rate_hz",
                format!("must be in (0, 1000], got {}", self.rate_hz),
            );
        }
        if !(self.noise_sigma.is_finite() && (0.0..=100.0).contains(&self.noise_sigma)) {
            return bad(
                "noise_sigma",
                format!("must be in [0, 100], got {}", self.noise_sigma),
            );
        }
        Ok(())
    }
}

/// Length of the noise table (bytes).
pub const NOISE_TABLE_BYTES: usize = 1 << 18;
/// Frame bytes that share one noise-table offset.
pub const NOISE_BLOCK_BYTES: usize = 1 << 14;

/// Colour of rows that do not see the ground.
const HORIZON_RGB: [u8; 3] = [170, 175, 180];
/// Colour of obstacle footprints (the paper's grey tubes).
const OBSTACLE_RGB: [u8; 3] = [70, 70, 75];
/// Colour of trunk footprints.
const TRUNK_RGB: [u8; 3] = [60, 45, 30];

/// Ground line of one undistorted row: robot-frame ground point at the first column and its
/// change per column.
#[derive(Debug, Clone, Copy)]
struct RowGeom {
    p0: [f64; 2],
    du: [f64; 2],
}

/// Pixel classes of a rendered row.
#[derive(Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
enum Class {
    Ground = 0,
    Track = 1,
    Obstacle = 2,
    Trunk = 3,
}

/// A run of output pixels whose sources are consecutive pixels of one virtual row.
#[derive(Debug, Clone, Copy)]
struct Run {
    /// Virtual row ([`NO_SOURCE`]: pixels the lens map sends nowhere, drawn black).
    row: u32,
    /// First virtual column.
    col: u32,
    /// First output pixel, counted from the band's first pixel.
    dst: u32,
    /// Pixels in the run.
    len: u32,
}

/// [`Run::row`] of pixels without a source.
const NO_SOURCE: u32 = u32::MAX;

/// One horizontal band of the output frame and what rendering it needs: the runs of its lens
/// map, sorted by virtual row, and its row scratch. Bands are rendered independently (in
/// parallel when there are several); every output pixel is coloured by the same code whichever
/// band holds it, so the frame does not depend on the band count.
#[derive(Debug, Clone)]
struct Band {
    /// Output rows `[row0, row1)`.
    row0: usize,
    row1: usize,
    runs: Vec<Run>,
    /// The current virtual row's class and shadow intervals and segments.
    scratch: RowScratch,
    /// The current virtual row's colours (RGB, [`ROW_SLACK_PX`] pixels beyond the last column;
    /// at least a frame row).
    row_rgb: Vec<u8>,
    /// This frame's noise-table offset of each noise block the band's bytes fall in.
    noise_at: Vec<usize>,
}

/// Pixels the row buffer holds beyond the virtual row: [`paint_row`] fills whole groups of 16.
const ROW_SLACK_PX: usize = 16;

/// The camera renderer, sized once for one camera model.
#[derive(Debug, Clone)]
pub struct CameraRenderer {
    model: CameraModel,
    /// Undistorted virtual image: origin (pixel coordinates of its (0, 0)) and size.
    virt_u0: i64,
    virt_v0: i64,
    virt_w: usize,
    virt_h: usize,
    rows: Vec<Option<RowGeom>>,
    /// The lens map as runs of output pixels (row-major; `dst` counted from the frame's first
    /// pixel), and where each output row's runs start (`row_runs[h]`: their number).
    runs: Vec<Run>,
    row_runs: Vec<usize>,
    /// The frame split into row bands, one per render thread.
    bands: Vec<Band>,
    /// The noise table.
    noise: NoiseTable,
    /// Texture multipliers (256 = 1.0, at most 1023) of a 256 × 256 tile of cells for the last
    /// contrast used.
    texture: Vec<u16>,
    /// Colour of an unshaded pixel of class `c` and texture multiplier `m` at the current
    /// frame's gain: `colour_lut[c << 10 | m]` (4096 entries, rebuilt when the base colours
    /// times the gain, `lut_bases`, change).
    colour_lut: Vec<[u8; 3]>,
    lut_bases: Option<[[u64; 3]; 4]>,
    texture_contrast: f64,
    /// Track edges, obstacles and shadows near the current frame's ground footprint.
    near_edges: Vec<usize>,
    near_obstacles: Vec<usize>,
    near_shadows: Vec<usize>,
    rng: CounterRng,
    /// Frames rendered so far (the noise counter's high part).
    frame_no: u64,
    frame: Vec<u8>,
}

/// The renderer's table of [`NOISE_TABLE_BYTES`] noise offsets.
#[derive(Debug, Clone)]
enum NoiseTable {
    /// σ = 0.
    None,
    /// Every offset within ±127 (σ up to ~40): a pixel byte `v` becomes
    /// `v.saturating_add_signed(n)`, computed as a signed saturating add on `v ^ 0x80` (one
    /// table to read, and the compiler vectorises it).
    Signed(Vec<i8>),
    /// Otherwise, as (positive part, negative part): `v.saturating_add(pos).saturating_sub(neg)`.
    Split(Vec<u8>, Vec<u8>),
}

/// What every band of one frame reads.
struct FrameCtx<'a> {
    world: &'a World,
    /// Robot pose as (x, y, sin, cos of heading).
    pose: [f64; 4],
    half: f64,
    pts: &'a [[f64; 2]],
    near_edges: &'a [usize],
    near_obstacles: &'a [usize],
    near_shadows: &'a [usize],
    rows: &'a [Option<RowGeom>],
    virt_w: usize,
    frame_w: usize,
    texture: &'a [u16; 65536],
    lut: &'a [[u8; 3]; 4096],
    /// Per class: base colour × gain (fixed point).
    bases: [[u64; 3]; 4],
    horizon: [u8; 3],
    /// Ground metres to 32.32 fixed-point texture cells.
    scale: f64,
    noise: &'a NoiseTable,
    rng: CounterRng,
    frame_no: u64,
}

/// Threads for the lens map at construction: the machine's parallelism, at most 2 (one spawn
/// against ~8 ms of work).
fn construction_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get().min(2))
}

/// Column interval `[lo, hi]` (real) where `c0 + u·c1` lies in `[lo_v, hi_v]`.
fn affine_interval(c0: f64, c1: f64, lo_v: f64, hi_v: f64) -> Option<(f64, f64)> {
    if c1.abs() < 1e-15 {
        return (c0 >= lo_v && c0 <= hi_v).then_some((f64::NEG_INFINITY, f64::INFINITY));
    }
    let (a, b) = ((lo_v - c0) / c1, (hi_v - c0) / c1);
    Some(if a <= b { (a, b) } else { (b, a) })
}

/// Column interval where `|a + u·b − c| ≤ r` (a disc on the row's ground line).
fn disc_interval(a: [f64; 2], b: [f64; 2], c: [f64; 2], r: f64) -> Option<(f64, f64)> {
    let d = [a[0] - c[0], a[1] - c[1]];
    let qa = b[0] * b[0] + b[1] * b[1];
    let qb = 2.0 * (d[0] * b[0] + d[1] * b[1]);
    let qc = d[0] * d[0] + d[1] * d[1] - r * r;
    if qa < 1e-18 {
        return (qc <= 0.0).then_some((f64::NEG_INFINITY, f64::INFINITY));
    }
    let disc = qb * qb - 4.0 * qa * qc;
    if disc < 0.0 {
        return None;
    }
    let s = disc.sqrt();
    Some(((-qb - s) / (2.0 * qa), (-qb + s) / (2.0 * qa)))
}

/// Integer columns `[first, last)` of a real interval clipped to `[0, width)`.
fn columns(iv: (f64, f64), width: usize) -> (usize, usize) {
    let lo = iv.0.max(0.0).ceil();
    let hi = (iv.1.min(width as f64 - 1.0)).floor();
    if hi < lo {
        (0, 0)
    } else {
        (lo as usize, hi as usize + 1)
    }
}

/// A fixed pseudo-random value in [0, 1) for a texture cell (the texture is part of the world,
/// the same in every frame: a hash, not the noise stream).
fn cell_hash(ix: i64, iy: i64) -> f32 {
    let mut h = (ix as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (iy as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    h ^= h >> 29;
    h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h ^= h >> 32;
    (h >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
}

/// Inverse of the standard normal CDF (Acklam's rational approximation, |error| < 1.2e-9).
fn inverse_normal_cdf(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.38357751867269e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-3,
        3.224671290700398e-1,
        2.445134137142996,
        3.754408661907416,
    ];
    let pl = 0.02425;
    if p < pl {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - pl {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        -inverse_normal_cdf(1.0 - p)
    }
}

/// 256 noise offsets whose distribution is N(0, σ²) sampled at its quantiles, rescaled so the
/// table's own standard deviation is exactly σ (one random byte per channel).
fn noise_table(sigma: f64) -> [i16; 256] {
    let q: Vec<f64> = (0..256)
        .map(|i| inverse_normal_cdf((i as f64 + 0.5) / 256.0))
        .collect();
    let sd = (q.iter().map(|v| v * v).sum::<f64>() / 256.0).sqrt();
    let mut t = [0i16; 256];
    for (k, v) in q.iter().enumerate() {
        t[k] = (v / sd * sigma).round().clamp(-255.0, 255.0) as i16;
    }
    t
}

impl CameraRenderer {
    /// A renderer for `model` (already scaled to the frame size), with per-pixel noise of
    /// `noise_sigma` levels drawn from the camera stream of `seed`.
    pub fn new(model: CameraModel, noise_sigma: f64, seed: u64) -> Self {
        let (w, h) = (model.width_px as usize, model.height_px as usize);
        let und = model.undistorted();
        // Where each output pixel's ray lands in the undistorted image.
        let mut src = lens_map::lens_map(&model, construction_threads());
        let (mut umin, mut umax, mut vmin, mut vmax) = (i64::MAX, i64::MIN, i64::MAX, i64::MIN);
        let margin = (w.max(h) / 2) as i64;
        for s in &mut src {
            *s = s.filter(|(uu, vv)| {
                *uu >= -margin
                    && *uu < w as i64 + margin
                    && *vv >= -margin
                    && *vv < h as i64 + margin
            });
            if let Some((uu, vv)) = *s {
                umin = umin.min(uu);
                umax = umax.max(uu);
                vmin = vmin.min(vv);
                vmax = vmax.max(vv);
            }
        }
        if umin > umax {
            (umin, umax, vmin, vmax) = (0, 0, 0, 0);
        }
        let (virt_w, virt_h) = ((umax - umin + 1) as usize, (vmax - vmin + 1) as usize);
        // The lens map as runs of output pixels with consecutive sources in one virtual row.
        let mut runs: Vec<Run> = Vec::new();
        let mut row_runs = Vec::with_capacity(h + 1);
        for (v, line) in src.chunks_exact(w.max(1)).enumerate() {
            row_runs.push(runs.len());
            let mut open: Option<Run> = None;
            for (u, s) in line.iter().enumerate() {
                let (row, col) = match *s {
                    Some((uu, vv)) => ((vv - vmin) as u32, (uu - umin) as u32),
                    None => (NO_SOURCE, 0),
                };
                if let Some(last) = &mut open {
                    if last.row == row && (row == NO_SOURCE || last.col + last.len == col) {
                        last.len += 1;
                        continue;
                    }
                    runs.push(*last);
                }
                open = Some(Run {
                    row,
                    col,
                    dst: (v * w + u) as u32,
                    len: 1,
                });
            }
            runs.extend(open);
        }
        row_runs.resize(h + 1, runs.len());
        // The ground line of each virtual row, from two columns far apart (exactly affine).
        let span = (virt_w.max(2) - 1) as f64;
        let rows = (0..virt_h)
            .map(|r| {
                let v = (vmin + r as i64) as f64;
                let a = und.pixel_to_ground(umin as f64, v)?;
                let b = und.pixel_to_ground(umin as f64 + span, v)?;
                Some(RowGeom {
                    p0: [a.x, a.y],
                    du: [(b.x - a.x) / span, (b.y - a.y) / span],
                })
            })
            .collect();
        let rng = CounterRng::new(seed, stream::CAMERA);
        let noise = if noise_sigma > 0.0 {
            let lut = noise_table(noise_sigma);
            // Table draws use counters below 2^32; per-frame offsets use frame << 32 | block.
            let mut draws = vec![0i16; NOISE_TABLE_BYTES];
            for (k, d) in draws.chunks_exact_mut(8).enumerate() {
                for (d, b) in d.iter_mut().zip(rng.bits(k as u64).to_le_bytes()) {
                    *d = lut[b as usize];
                }
            }
            if lut.iter().all(|n| (-127..=127).contains(n)) {
                NoiseTable::Signed(draws.iter().map(|&n| n as i8).collect())
            } else {
                NoiseTable::Split(
                    draws.iter().map(|&n| n.clamp(0, 255) as u8).collect(),
                    draws.iter().map(|&n| (-n).clamp(0, 255) as u8).collect(),
                )
            }
        } else {
            NoiseTable::None
        };
        let mut r = CameraRenderer {
            model,
            virt_u0: umin,
            virt_v0: vmin,
            virt_w,
            virt_h,
            rows,
            runs,
            row_runs,
            bands: Vec::new(),
            noise,
            texture: Vec::new(),
            colour_lut: vec![[0; 3]; 4096],
            lut_bases: None,
            texture_contrast: f64::NAN,
            near_edges: Vec::new(),
            near_obstacles: Vec::new(),
            near_shadows: Vec::new(),
            rng,
            frame_no: 0,
            frame: vec![0; w * h * 3],
        };
        // Frames on the calling thread by default: a second thread only pays off when a core
        // is idle (on a loaded machine its wake-up costs more than the frame; BENCHMARKS.md).
        r.set_threads(1);
        r
    }

    /// Renders with `threads` threads (at least 1, at most the frame height; 1, the default,
    /// renders on the calling thread). The frames do not depend on it.
    pub fn set_threads(&mut self, threads: usize) {
        let (w, h) = (self.model.width_px as usize, self.model.height_px as usize);
        let n = threads.clamp(1, h.max(1));
        let (vw, vh) = (self.virt_w, self.virt_h);
        self.bands = (0..n)
            .map(|k| {
                let (row0, row1) = (k * h / n, (k + 1) * h / n);
                let base = (row0 * w) as u32;
                let runs: Vec<Run> = self.runs[self.row_runs[row0]..self.row_runs[row1]]
                    .iter()
                    .map(|r| Run {
                        dst: r.dst - base,
                        ..*r
                    })
                    .collect();
                // Counting sort by virtual row (no-source runs last), stable: by `dst` within.
                let key = |r: &Run| (r.row as usize).min(vh);
                let mut at = vec![0usize; vh + 2];
                for r in &runs {
                    at[key(r) + 1] += 1;
                }
                for i in 1..at.len() {
                    at[i] += at[i - 1];
                }
                let mut sorted = runs.clone();
                for r in &runs {
                    sorted[at[key(r)]] = *r;
                    at[key(r)] += 1;
                }
                let runs = sorted;
                Band {
                    row0,
                    row1,
                    runs,
                    scratch: RowScratch::default(),
                    row_rgb: vec![0; 3 * (vw.max(w) + ROW_SLACK_PX)],
                    noise_at: Vec::new(),
                }
            })
            .collect();
    }

    /// Render threads in use.
    pub fn threads(&self) -> usize {
        self.bands.len()
    }

    /// The camera model frames are rendered with.
    pub fn model(&self) -> &CameraModel {
        &self.model
    }

    /// Origin of the undistorted virtual image in pixel coordinates (diagnostics).
    pub fn virtual_origin_px(&self) -> (i64, i64) {
        (self.virt_u0, self.virt_v0)
    }

    /// The last rendered frame (RGB8, tightly packed).
    pub fn frame_bytes(&self) -> &[u8] {
        &self.frame
    }

    /// A view of the last rendered frame stamped `stamp_us`.
    pub fn frame_view(&self, stamp_us: i64) -> FrameView<'_> {
        FrameView {
            stamp_us,
            width: self.model.width_px,
            height: self.model.height_px,
            stride_bytes: self.model.width_px as usize * 3,
            format: PixelFormat::Rgb8,
            data: &self.frame,
        }
    }

    /// Renders what the camera sees from a robot at `robot` in `world` with a lighting `gain`
    /// (1 = nominal) into the internal frame buffer.
    pub fn render(&mut self, world: &World, robot: Pose2, gain: f64) {
        let (ctx, bands, frame) = self.prepare(world, robot, gain);
        if let [band] = bands {
            band.render(&ctx, frame);
        } else {
            std::thread::scope(|scope| {
                // Each band's output rows, split off the frame in order.
                let mut rest = &mut frame[..];
                let mut bands = bands.iter_mut();
                let first = bands.next().expect("bands");
                let (first_out, tail) =
                    rest.split_at_mut((first.row1 - first.row0) * ctx.frame_w * 3);
                rest = tail;
                for band in bands {
                    let (out, tail) = rest.split_at_mut((band.row1 - band.row0) * ctx.frame_w * 3);
                    rest = tail;
                    let ctx = &ctx;
                    scope.spawn(move || band.render(ctx, out));
                }
                first.render(&ctx, first_out);
            });
        }
        self.frame_no += 1;
    }

    /// The per-frame part of [`CameraRenderer::render`] before the bands are coloured: texture
    /// and colour tables, culling; returns what the bands read, the bands and the frame.
    fn prepare<'a>(
        &'a mut self,
        world: &'a World,
        robot: Pose2,
        gain: f64,
    ) -> (FrameCtx<'a>, &'a mut [Band], &'a mut [u8]) {
        let (s, c) = robot.heading_rad.sin_cos();
        let to_world = |p: [f64; 2]| {
            [
                robot.x_m + c * p[0] - s * p[1],
                robot.y_m + s * p[0] + c * p[1],
            ]
        };
        let rot = |d: [f64; 2]| [c * d[0] - s * d[1], s * d[0] + c * d[1]];
        let w = self.virt_w;
        let track = &world.track;
        let half = 0.5 * track.width_m;
        let pts = track.points();
        let ground = world.ground;
        let cell = ground.texture_cell_m.max(1e-6);
        if self.texture_contrast != ground.texture_contrast {
            self.texture_contrast = ground.texture_contrast;
            let c = ground.texture_contrast;
            self.texture = (0..256 * 256)
                .map(|i| {
                    let t = cell_hash((i % 256) as i64, (i / 256) as i64) as f64;
                    (256.0 * (1.0 + c * (2.0 * t - 1.0))).clamp(0.0, 1023.0) as u16
                })
                .collect();
        }
        // 256 = gain 1; at most 64 (everything saturates long before).
        let gain_fixed = (gain.clamp(0.0, 64.0) * 256.0) as u64;
        let bases = [ground.rgb, track.rgb, OBSTACLE_RGB, TRUNK_RGB]
            .map(|rgb| rgb.map(|v| v as u64 * gain_fixed));
        if self.lut_bases != Some(bases) {
            self.lut_bases = Some(bases);
            for (i, e) in self.colour_lut.iter_mut().enumerate() {
                *e = colour(&bases, i >> 10, (i & 1023) as u64, 256);
            }
        }
        let gain = gain.max(0.0) as f32;
        let horizon = HORIZON_RGB.map(|v| (v as f32 * gain).min(255.0) as u8);
        // Cull once per frame to what lies near the frame's ground footprint.
        let (mut bx0, mut bx1, mut by0, mut by1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for geom in self.rows.iter().flatten() {
            let a = to_world(geom.p0);
            let b = rot(geom.du);
            let e = [a[0] + b[0] * (w - 1) as f64, a[1] + b[1] * (w - 1) as f64];
            bx0 = bx0.min(a[0].min(e[0]));
            bx1 = bx1.max(a[0].max(e[0]));
            by0 = by0.min(a[1].min(e[1]));
            by1 = by1.max(a[1].max(e[1]));
        }
        let near = |p: [f64; 2], q: [f64; 2], pad: f64| {
            p[0].max(q[0]) >= bx0 - pad
                && p[0].min(q[0]) <= bx1 + pad
                && p[1].max(q[1]) >= by0 - pad
                && p[1].min(q[1]) <= by1 + pad
        };
        self.near_edges.clear();
        self.near_edges
            .extend((0..pts.len() - 1).filter(|&k| near(pts[k], pts[k + 1], half)));
        self.near_obstacles.clear();
        self.near_obstacles.extend(
            world
                .obstacles
                .iter()
                .enumerate()
                .filter(|(_, o)| {
                    o.diameter_m()
                        .is_some_and(|d| near(o.center, o.center, 0.5 * d))
                })
                .map(|(i, _)| i),
        );
        self.near_shadows.clear();
        self.near_shadows.extend(
            world
                .shadows
                .iter()
                .enumerate()
                .filter(|(_, sh)| near(sh.center, sh.center, sh.radius_m))
                .map(|(i, _)| i),
        );
        let ctx = FrameCtx {
            world,
            pose: [robot.x_m, robot.y_m, s, c],
            half,
            pts,
            near_edges: &self.near_edges,
            near_obstacles: &self.near_obstacles,
            near_shadows: &self.near_shadows,
            rows: &self.rows,
            virt_w: w,
            frame_w: self.model.width_px as usize,
            texture: self.texture[..].try_into().expect("65536 cells"),
            lut: self.colour_lut[..].try_into().expect("4096 colours"),
            bases,
            horizon,
            scale: 4_294_967_296.0 / cell,
            noise: &self.noise,
            rng: self.rng,
            frame_no: self.frame_no,
        };
        (ctx, &mut self.bands, &mut self.frame)
    }

    /// The robot-frame ground point seen at output pixel (u, v), through the same model.
    pub fn pixel_to_ground(&self, u: f64, v: f64) -> Option<Point2> {
        self.model.pixel_to_ground(u, v)
    }
}

/// Tape is smoother than soil: half the texture.
fn texture_of(class: usize, m: u64) -> u64 {
    if class == Class::Track as usize {
        (m + 256) >> 1
    } else {
        m
    }
}

/// Pixel colour: base × gain × texture × shade (fixed point), saturated.
fn colour(bases: &[[u64; 3]; 4], class: usize, m: u64, shade: u64) -> [u8; 3] {
    let k = texture_of(class, m) * shade;
    bases[class].map(|b| ((b * k) >> 24).min(255) as u8)
}

impl Band {
    /// Colours the band's output rows from their virtual rows (through the lens map's runs)
    /// into `out` and adds their noise.
    fn render(&mut self, ctx: &FrameCtx<'_>, out: &mut [u8]) {
        // Noise: each frame block adds a window of the table at an offset drawn for (frame,
        // block); the band's bytes are in blocks `first_block..`.
        let start = self.row0 * ctx.frame_w * 3;
        let first_block = start / NOISE_BLOCK_BYTES;
        self.noise_at.clear();
        if !matches!(ctx.noise, NoiseTable::None) && !out.is_empty() {
            let last_block = (start + out.len() - 1) / NOISE_BLOCK_BYTES;
            self.noise_at
                .extend((first_block..=last_block).map(|b| noise_offset(ctx, b)));
        }
        let mut runs = &self.runs[..];
        while let Some(first) = runs.first() {
            let n = runs.iter().take_while(|r| r.row == first.row).count();
            let (group, rest) = runs.split_at(n);
            runs = rest;
            let row = match first.row {
                NO_SOURCE => None,
                r => ctx.rows[r as usize],
            };
            let Some(geom) = row else {
                let fill = if first.row == NO_SOURCE {
                    [0; 3]
                } else {
                    ctx.horizon
                };
                let len = group.iter().map(|r| r.len).max().unwrap_or(0) as usize;
                fill_rgb(&mut self.row_rgb[..3 * len], fill);
                for r in group {
                    let src = &self.row_rgb[..3 * r.len as usize];
                    put(ctx, &self.noise_at, start, out, 3 * r.dst as usize, src);
                }
                continue;
            };
            let st = row_setup(ctx, geom, &mut self.scratch);
            // The virtual columns the runs need, painted once into the row buffer, then each
            // run copied out of it with its noise.
            let lo = group.iter().map(|r| r.col).min().unwrap_or(0) as usize;
            let hi = group.iter().map(|r| r.col + r.len).max().unwrap_or(0) as usize;
            paint_row(ctx, &st, &self.scratch.segs, lo, hi, &mut self.row_rgb);
            for r in group {
                let (col, len) = (3 * r.col as usize, 3 * r.len as usize);
                let src = &self.row_rgb[col..col + len];
                put(ctx, &self.noise_at, start, out, 3 * r.dst as usize, src);
            }
        }
    }
}

/// Writes `src` into the band's bytes `out` at `dst` with the noise of those bytes (the band
/// starts at frame byte `start`; `noise_at[k]`: the table offset of the band's k-th block).
fn put(
    ctx: &FrameCtx<'_>,
    noise_at: &[usize],
    start: usize,
    out: &mut [u8],
    dst: usize,
    src: &[u8],
) {
    let out = &mut out[dst..dst + src.len()];
    if let NoiseTable::None = ctx.noise {
        out.copy_from_slice(src);
        return;
    }
    let first_block = start / NOISE_BLOCK_BYTES;
    let mut at = 0;
    while at < src.len() {
        let byte = start + dst + at;
        let in_block = byte % NOISE_BLOCK_BYTES;
        let len = (NOISE_BLOCK_BYTES - in_block).min(src.len() - at);
        let off = noise_at[byte / NOISE_BLOCK_BYTES - first_block] + in_block;
        let (out, src) = (&mut out[at..at + len], &src[at..at + len]);
        match ctx.noise {
            NoiseTable::None => {}
            NoiseTable::Signed(t) => add_signed_noise(out, src, &t[off..off + len]),
            NoiseTable::Split(pos, neg) => {
                let (pos, neg) = (&pos[off..off + len], &neg[off..off + len]);
                for (((b, &v), &p), &n) in out.iter_mut().zip(src).zip(pos).zip(neg) {
                    *b = v.saturating_add(p).saturating_sub(n);
                }
            }
        }
        at += len;
    }
}

/// Where in the noise table the window of frame block `block` (of [`NOISE_BLOCK_BYTES`]) starts.
fn noise_offset(ctx: &FrameCtx<'_>, block: usize) -> usize {
    let span = (NOISE_TABLE_BYTES - NOISE_BLOCK_BYTES) as u64;
    (ctx.rng.bits(ctx.frame_no << 32 | 1 << 31 | block as u64) % span) as usize
}

/// Writes the bytes of `src` plus signed noise `noise` into `out` with saturation (`v ^ 0x80`
/// turns the unsigned byte into a signed one and back). Compiled for the baseline and for AVX2 (32 bytes per
/// instruction), dispatched at run time; integer arithmetic, so the bytes are the same on every
/// CPU.
#[multiversion::multiversion(targets("x86_64+avx2"))]
fn add_signed_noise(out: &mut [u8], src: &[u8], noise: &[i8]) {
    add_signed_noise_portable(out, src, noise)
}

/// The body of [`add_signed_noise`], inlined into each version; called directly it is the
/// baseline build (the tests run both).
#[inline(always)]
fn add_signed_noise_portable(out: &mut [u8], src: &[u8], noise: &[i8]) {
    let add = |b: &mut u8, v: u8, n: i8| *b = (((v ^ 0x80) as i8).saturating_add(n) as u8) ^ 0x80;
    let n = out.len().min(src.len()).min(noise.len());
    if n < 32 {
        for ((b, &v), &z) in out.iter_mut().zip(src).zip(noise) {
            add(b, v, z);
        }
        return;
    }
    // Blocks of 128 and of 32 (four and one AVX2 operations), then the last 32 bytes
    // (overlapping the block before them: their bytes are computed from `src` again, so they
    // come out the same) — no byte-by-byte tail.
    fn blocks<const B: usize>(out: &mut [u8], src: &[u8], noise: &[i8]) -> usize {
        let it = out.chunks_exact_mut(B).zip(src.chunks_exact(B));
        for ((o, v), z) in it.zip(noise.chunks_exact(B)) {
            for k in 0..B {
                o[k] = (((v[k] ^ 0x80) as i8).saturating_add(z[k]) as u8) ^ 0x80;
            }
        }
        out.len() / B * B
    }
    let done = blocks::<128>(&mut out[..n], &src[..n], &noise[..n]);
    let done = done + blocks::<32>(&mut out[done..n], &src[done..n], &noise[done..n]);
    if done < n {
        blocks::<32>(&mut out[n - 32..n], &src[n - 32..n], &noise[n - 32..n]);
    }
}

/// One ground row's texture stepping and shaded columns, from [`row_setup`].
struct RowState {
    /// Texture cell coordinates of column 0 and their change per column (32.32 fixed point).
    fx0: u64,
    fy0: u64,
    dfx: u64,
    dfy: u64,
    /// The same steps as cell walks (for [`paint`]).
    x_step: AxisStep,
    y_step: AxisStep,
}

/// A stretch of a virtual row with one class and one shade: columns from the previous
/// segment's `end` (0 for the first) to `end`.
#[derive(Debug, Clone, Copy)]
struct Seg {
    end: usize,
    class: usize,
    /// Shadow brightness in fixed point (256 = 1).
    shade: u32,
}

/// One virtual row's column intervals and the segments they cut it into, from [`row_setup`].
#[derive(Debug, Clone, Default)]
struct RowScratch {
    /// Class fills `[lo, hi)` in drawing order (a later one covers an earlier one; Ground
    /// elsewhere).
    class_iv: Vec<(usize, usize, u8)>,
    /// Shadow intervals `[lo, hi)` and their brightness, in the world's order.
    shade_iv: Vec<(usize, usize, f32)>,
    /// Ends of all those intervals, sorted, with 0 and the row width.
    cuts: Vec<usize>,
    /// The row between consecutive cuts, where class and shade are constant.
    segs: Vec<Seg>,
}

impl RowScratch {
    /// Class and fixed-point shade of column `u`: the last class fill holding it (else
    /// Ground); the product of the brightness of the shadows holding it, in order, in `f32`
    /// from 1, times 256 (truncated).
    fn at(&self, u: usize) -> (usize, u32) {
        let mut class = Class::Ground as u8;
        for &(lo, hi, c) in &self.class_iv {
            if lo <= u && u < hi {
                class = c;
            }
        }
        let mut v = 1.0f32;
        for &(lo, hi, b) in &self.shade_iv {
            if lo <= u && u < hi {
                v *= b;
            }
        }
        (class as usize, (v * 256.0) as u32)
    }
}

/// Solves one virtual ground row: its class fills and shadow intervals, the segments they cut
/// it into (into `rs`), and its texture stepping.
#[inline(never)]
fn row_setup(ctx: &FrameCtx<'_>, geom: RowGeom, rs: &mut RowScratch) -> RowState {
    let w = ctx.virt_w;
    let world = ctx.world;
    let (pts, half) = (ctx.pts, ctx.half);
    let [x, y, s, c] = ctx.pose;
    let a = [
        x + c * geom.p0[0] - s * geom.p0[1],
        y + s * geom.p0[0] + c * geom.p0[1],
    ];
    let b = [
        c * geom.du[0] - s * geom.du[1],
        s * geom.du[0] + c * geom.du[1],
    ];
    let e = [a[0] + b[0] * (w - 1) as f64, a[1] + b[1] * (w - 1) as f64];
    let (rx0, rx1) = (a[0].min(e[0]), a[0].max(e[0]));
    let (ry0, ry1) = (a[1].min(e[1]), a[1].max(e[1]));
    let near_row = |p: [f64; 2], q: [f64; 2], pad: f64| {
        p[0].max(q[0]) >= rx0 - pad
            && p[0].min(q[0]) <= rx1 + pad
            && p[1].max(q[1]) >= ry0 - pad
            && p[1].min(q[1]) <= ry1 + pad
    };
    rs.class_iv.clear();
    rs.shade_iv.clear();
    let RowScratch {
        class_iv, shade_iv, ..
    } = rs;
    // Track band: one rectangle per edge, one disc per joint.
    for &k in ctx.near_edges {
        let (p, q) = (pts[k], pts[k + 1]);
        if !near_row(p, q, half) {
            continue;
        }
        let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
        let len = dx.hypot(dy);
        let (tx, ty) = (dx / len, dy / len);
        let (ax, ay) = (a[0] - p[0], a[1] - p[1]);
        let along = affine_interval(ax * tx + ay * ty, b[0] * tx + b[1] * ty, 0.0, len);
        let across = affine_interval(-ax * ty + ay * tx, -b[0] * ty + b[1] * tx, -half, half);
        if let (Some(i1), Some(i2)) = (along, across) {
            let (lo, hi) = columns((i1.0.max(i2.0), i1.1.min(i2.1)), w);
            class_iv.push((lo, hi, Class::Track as u8));
        }
        if k > 0
            && let Some(iv) = disc_interval(a, b, p, half)
        {
            let (lo, hi) = columns(iv, w);
            class_iv.push((lo, hi, Class::Track as u8));
        }
    }
    for &i in ctx.near_obstacles {
        let o = &world.obstacles[i];
        let Some(d) = o.diameter_m() else { continue };
        if !near_row(o.center, o.center, 0.5 * d) {
            continue;
        }
        if let Some(iv) = disc_interval(a, b, o.center, 0.5 * d) {
            let (lo, hi) = columns(iv, w);
            let cls = if o.kind == ObstacleKind::Trunk {
                Class::Trunk
            } else {
                Class::Obstacle
            };
            class_iv.push((lo, hi, cls as u8));
        }
    }
    for &i in ctx.near_shadows {
        let sh = &world.shadows[i];
        if !near_row(sh.center, sh.center, sh.radius_m) {
            continue;
        }
        if let Some(iv) = disc_interval(a, b, sh.center, sh.radius_m) {
            let (lo, hi) = columns(iv, w);
            if lo < hi {
                shade_iv.push((lo, hi, sh.brightness as f32));
            }
        }
    }
    // Texture cells along the row in 32.32 fixed point: the ground point is affine in u.
    // Fixed-point texture coordinates wrap modulo 2^64; only bits 32..40 are used.
    let to_fixed = |v: f64| rem_2_40(v * ctx.scale) as u64;
    let to_step = |v: f64| (v * ctx.scale) as i64 as u64;
    // Between consecutive cuts (ends of fills and shadow intervals) class and shade are constant.
    rs.cuts.clear();
    rs.cuts.extend([0, w]);
    rs.cuts
        .extend(rs.class_iv.iter().flat_map(|&(lo, hi, _)| [lo, hi]));
    rs.cuts
        .extend(rs.shade_iv.iter().flat_map(|&(lo, hi, _)| [lo, hi]));
    rs.cuts.sort_unstable();
    rs.cuts.dedup();
    rs.segs.clear();
    for k in 1..rs.cuts.len() {
        let (class, shade) = rs.at(rs.cuts[k - 1]);
        rs.segs.push(Seg {
            end: rs.cuts[k],
            class,
            shade,
        });
    }
    let (dfx, dfy) = (to_step(b[0]), to_step(b[1]));
    RowState {
        fx0: to_fixed(a[0]),
        fy0: to_fixed(a[1]),
        dfx,
        dfy,
        x_step: AxisStep::new(dfx),
        y_step: AxisStep::new(dfy),
    }
}

/// `x.rem_euclid(2^40)` without `fmod`: `x − floor(x / 2^40)·2^40`, the same value (a zero's
/// sign may differ, which the `as u64` after it does not see). Dividing and
/// multiplying by a power of two and `floor` are exact; the difference is a multiple of `x`'s
/// ulp (for |x| < 2^92; beyond, `x` is a multiple of 2^40 and both give 0) below 2^40, so exact
/// for `x ≥ 0`, and for `x < 0` it is the same real number `fmod` + 2^40 rounds, rounded once
/// (NaN and infinities give NaN, as `rem_euclid` does).
fn rem_2_40(x: f64) -> f64 {
    const P: f64 = 1_099_511_627_776.0;
    x - (x / P).floor() * P
}

/// `2^32`: one texture cell in 32.32 fixed point.
const CELL: u64 = 1 << 32;

/// How one texture axis's cell changes along a row whose fixed-point coordinate steps by `d`
/// per pixel, with `0 < |d| < 2^32` (less than a cell per pixel: the cell moves by one at each
/// crossing). Measured in the "mirrored" fraction `g` (the fraction for `d > 0`, `2^32 − 1 −`
/// fraction for `d < 0`), which grows by `e = |d|` per pixel and crosses at `2^32`: from `g` a
/// cell lasts `ceil((2^32 − g) / e)` pixels, and after a crossing (`g < e`) exactly
/// `q + (g < r)` with `q, r = 2^32 / e, 2^32 % e` — no division per crossing.
#[derive(Clone, Copy)]
struct AxisStep {
    /// `|d|` (0: the cell never changes; `>= 2^32`: not steppable this way).
    e: u64,
    /// Cell change at a crossing (1 or −1, as a wrapping `usize`).
    dir: usize,
    q: usize,
    r: u64,
}

impl AxisStep {
    fn new(d: u64) -> Self {
        let e = (d as i64).unsigned_abs();
        let (q, r) = if e > 0 && e < CELL {
            ((CELL / e) as usize, CELL % e)
        } else {
            (0, 0)
        };
        AxisStep {
            e,
            dir: if (d as i64) < 0 { usize::MAX } else { 1 },
            q,
            r,
        }
    }

    /// At most one crossing per pixel (or none at all).
    fn steppable(&self) -> bool {
        self.e < CELL
    }
}

/// One texture axis walked along a run: its cell and the column of its next crossing.
#[derive(Clone, Copy)]
struct AxisWalk {
    /// Texture cell (0..=255) of the current column.
    cell: usize,
    /// First column in the next cell (`usize::MAX`: never).
    next: usize,
    /// Mirrored fraction at column `next`, after the crossing (in `[0, e)`).
    g: u64,
}

impl AxisWalk {
    /// The walk from column `u` of a row starting at fixed-point `f0` (`f0 + d·u`, wrapping:
    /// the same cell as stepping from column 0).
    #[inline(always)]
    fn start(f0: u64, d: u64, st: &AxisStep, u: usize) -> Self {
        let f = f0.wrapping_add(d.wrapping_mul(u as u64));
        let cell = (f >> 32) as usize & 255;
        if st.e == 0 {
            return AxisWalk {
                cell,
                next: usize::MAX,
                g: 0,
            };
        }
        let lo = f & 0xFFFF_FFFF;
        let g = if st.dir == 1 { lo } else { CELL - 1 - lo };
        // ceil((2^32 − g) / e) ≥ 1 pixels left in this cell; then g + k·e ∈ [2^32, 2^32 + e).
        let k = (CELL - g).div_ceil(st.e);
        AxisWalk {
            cell,
            next: u + k as usize,
            g: g + k * st.e - CELL,
        }
    }

    /// Moves to the next cell (the walk is at column `next`).
    #[inline(always)]
    fn cross(&mut self, st: &AxisStep) {
        self.cell = self.cell.wrapping_add(st.dir) & 255;
        let k = st.q + (self.g < st.r) as usize;
        self.next += k;
        self.g = self.g + k as u64 * st.e - CELL;
    }
}

/// Pixels from the one at fixed-point coordinate `f` (stepping by `d` per pixel) on that stay in
/// its texture cell (bits 32.. of `f` unchanged), at most `max`: exact integer arithmetic, so
/// painting a span of this length with one colour equals stepping pixel by pixel.
#[inline]
fn in_cell(f: u64, d: u64, max: usize) -> usize {
    let d = d as i64;
    if d == 0 {
        return max;
    }
    let lo = f & 0xFFFF_FFFF;
    // Leaves the cell at the first k with k·|d| ≥ room.
    let (room, step) = if d > 0 {
        ((1u64 << 32) - lo, d.unsigned_abs())
    } else {
        (lo + 1, d.unsigned_abs())
    };
    if step >= room {
        return 1;
    }
    // ceil(room / step), room < 2^33 and step < room.
    let k = room.div_ceil(step);
    (k as usize).min(max)
}

/// Fills `dst` (whole RGB pixels) with colour `c`: 8 pixels per three 64-bit stores, the last
/// (partial) group of 8 written overlapping the one before it, so no pixel-by-pixel tail.
#[inline(always)]
fn fill_rgb(dst: &mut [u8], c: [u8; 3]) {
    let n = dst.len();
    let [w0, w1, w2] = rgb_words(c);
    if n >= 24 {
        let mut chunks = dst.chunks_exact_mut(24);
        for ch in &mut chunks {
            ch[..8].copy_from_slice(&w0);
            ch[8..16].copy_from_slice(&w1);
            ch[16..].copy_from_slice(&w2);
        }
        if !chunks.into_remainder().is_empty() {
            // The last 8 pixels (they start on a pixel, so at phase 0).
            let last = &mut dst[n - 24..];
            last[..8].copy_from_slice(&w0);
            last[8..16].copy_from_slice(&w1);
            last[16..].copy_from_slice(&w2);
        }
    } else if n >= 9 {
        // 3 to 7 pixels: bytes [0, 8), [8, 16) when needed, and the last 8 (phase 1 from
        // the start of a pixel 8 bytes before the end: (n - 8) % 3 == 1).
        dst[..8].copy_from_slice(&w0);
        if n > 16 {
            dst[8..16].copy_from_slice(&w1);
        }
        dst[n - 8..].copy_from_slice(&w2);
    } else {
        for px in dst.chunks_exact_mut(3) {
            px.copy_from_slice(&c);
        }
    }
}

/// Colours virtual columns `lo..hi` of a row set up by [`row_setup`] into `row` (RGB, column
/// `u` at byte `3·u`): one colour per span of pixels that share class, shade and texture cell.
/// The spans end at the segments' ends and where [`AxisWalk`] says either texture axis crosses into its
/// next cell (one division per axis per row). Each span is written as whole groups of 16 pixels
/// ([`fill_rgb16`]): up to 15 pixels past its end, which the next span (or nothing: `row` holds
/// [`ROW_SLACK_PX`] pixels more than the row) overwrites. Rows stepping a cell or more per
/// pixel go to [`paint_spans`].
#[inline(never)]
fn paint_row(
    ctx: &FrameCtx<'_>,
    st: &RowState,
    segs: &[Seg],
    lo: usize,
    hi: usize,
    row: &mut [u8],
) {
    let (xs, ys) = (&st.x_step, &st.y_step);
    if !(xs.steppable() && ys.steppable()) {
        return paint_spans(ctx, st, segs, lo, &mut row[3 * lo..3 * hi]);
    }
    let texture = ctx.texture;
    let mut u = lo;
    let mut x = AxisWalk::start(st.fx0, st.dfx, xs, u);
    let mut y = AxisWalk::start(st.fy0, st.dfy, ys, u);
    for (seg_end, class, shade) in segments(segs, lo, hi) {
        while u < seg_end {
            let m = texture[y.cell << 8 | x.cell] as usize & 1023;
            let c = span_colour(ctx, class, shade, m);
            let stop = x.next.min(y.next).min(seg_end);
            fill_rgb16(row, 3 * u, 3 * stop, c);
            u = stop;
            if x.next == u {
                x.cross(xs);
            }
            if y.next == u {
                y.cross(ys);
            }
        }
    }
}

/// Fills bytes `at..end` of `row` (whole pixels, `at < end`) with colour `c`, and up to 15
/// pixels more: whole groups of 16 pixels (48 bytes) from `at`; `row` must hold them.
#[inline(always)]
fn fill_rgb16(row: &mut [u8], at: usize, end: usize, c: [u8; 3]) {
    let [w0, w1, w2] = rgb_words(c);
    let mut pat = [0u8; 48];
    for (k, w) in [w0, w1, w2, w0, w1, w2].iter().enumerate() {
        pat[8 * k..8 * k + 8].copy_from_slice(w);
    }
    let mut i = at;
    loop {
        row[i..i + 48].copy_from_slice(&pat);
        i += 48;
        if i >= end {
            break;
        }
    }
}

/// The 24 bytes of 8 pixels of colour `c`, as three 8-byte words.
#[inline(always)]
fn rgb_words(c: [u8; 3]) -> [[u8; 8]; 3] {
    // The colour repeated five times: byte k of the pattern is c[k % 3], k < 15.
    let rep = (c[0] as u32 | (c[1] as u32) << 8 | (c[2] as u32) << 16) as u128
        * (1 | 1 << 24 | 1 << 48 | 1 << 72 | 1 << 96);
    // Words starting at pattern bytes 0, 8 and 16 (phases 0, 2 and 1 of the colour).
    [rep as u64, (rep >> 16) as u64, (rep >> 8) as u64].map(u64::to_le_bytes)
}

/// The segments over columns `lo..hi` as (end clipped to `hi`, class, shade).
fn segments(segs: &[Seg], lo: usize, hi: usize) -> impl Iterator<Item = (usize, usize, u32)> + '_ {
    let first = segs.partition_point(|s| s.end <= lo);
    let last = (segs.partition_point(|s| s.end < hi) + 1).min(segs.len());
    segs[first.min(last)..last]
        .iter()
        .map(move |s| (s.end.min(hi), s.class & 3, s.shade))
}

/// Colour of a span of class `class`, fixed-point shade `shade` and texture multiplier `m`:
/// unshaded, one table lookup; shaded, the full product.
#[inline(always)]
fn span_colour(ctx: &FrameCtx<'_>, class: usize, shade: u32, m: usize) -> [u8; 3] {
    if shade == 256 {
        ctx.lut[(class & 3) << 10 | (m & 1023)]
    } else {
        colour(&ctx.bases, class, m as u64, shade as u64)
    }
}

/// [`paint_row`] for any texture step: each span's length solved by [`in_cell`] on both axes.
#[inline(never)]
fn paint_spans(ctx: &FrameCtx<'_>, st: &RowState, segs: &[Seg], col: usize, dst: &mut [u8]) {
    let texture = ctx.texture;
    let end = col + dst.len() / 3;
    let mut u = col;
    // Wrapping arithmetic: the same cell as stepping from column 0.
    let mut fx = st.fx0.wrapping_add(st.dfx.wrapping_mul(u as u64));
    let mut fy = st.fy0.wrapping_add(st.dfy.wrapping_mul(u as u64));
    let (dfx, dfy) = (st.dfx, st.dfy);
    for (seg_end, class, shade) in segments(segs, col, end) {
        while u < seg_end {
            let ix = (fx >> 32) as usize & 255;
            let iy = (fy >> 32) as usize & 255;
            let m = texture[iy << 8 | ix] as usize & 1023;
            let c = span_colour(ctx, class, shade, m);
            let n = in_cell(fx, dfx, seg_end - u).min(in_cell(fy, dfy, seg_end - u));
            fill_rgb(&mut dst[3 * (u - col)..3 * (u - col + n)], c);
            u += n;
            fx = fx.wrapping_add(dfx.wrapping_mul(n as u64));
            fy = fy.wrapping_add(dfy.wrapping_mul(n as u64));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::track::Track;
    use crate::plant::world::{Ground, Obstacle, Shadow};
    use agrinav_controller::vision::camera::Mounting;

    const BLUE: [u8; 3] = [40, 90, 200];

    pub(super) fn model(w: u32, h: u32) -> CameraModel {
        CameraModel::paper(Mounting {
            height_m: 0.5,
            pitch_rad: 30f64.to_radians(),
            x_m: 0.15,
            y_m: 0.0,
        })
        .scaled_to(w, h)
    }

    fn world() -> World {
        World {
            track: Track::from_points(&[[-1.0, 0.0], [20.0, 0.0]], 0.35, BLUE).unwrap(),
            obstacles: vec![],
            shadows: vec![],
            ground: Ground {
                texture_contrast: 0.0,
                ..Ground::default()
            },
        }
    }

    fn px(r: &CameraRenderer, u: usize, v: usize) -> [u8; 3] {
        let w = r.model().width_px as usize;
        let i = (v * w + u) * 3;
        let f = r.frame_bytes();
        [f[i], f[i + 1], f[i + 2]]
    }

    /// Pixels just inside and just outside the projected tape edges have the tape's and the
    /// soil's colour: the renderer and the controller's camera model agree on the geometry.
    #[test]
    fn track_edges_land_where_the_camera_model_projects_them() {
        let m = model(640, 480);
        let mut r = CameraRenderer::new(m, 0.0, 1);
        r.render(&world(), Pose2::default(), 1.0);
        let mut checked = 0;
        for x_m in [0.7, 0.9, 1.2] {
            for (y_m, inside) in [
                (0.16, true),
                (-0.16, true),
                (0.19, false),
                (-0.19, false),
                (0.0, true),
            ] {
                let Some((u, v)) = m.ground_to_pixel(Point2::new(x_m, y_m)) else {
                    continue;
                };
                if u < 0.0 || v < 0.0 || u >= 639.0 || v >= 479.0 {
                    continue;
                }
                let c = px(&r, u.round() as usize, v.round() as usize);
                let want = if inside { BLUE } else { world().ground.rgb };
                assert_eq!(c, want, "ground ({x_m}, {y_m}) at pixel ({u:.1}, {v:.1})");
                checked += 1;
            }
        }
        assert!(checked >= 10, "{checked}");
    }

    #[test]
    fn moving_the_robot_left_moves_the_track_right() {
        let m = model(320, 240);
        let mut r = CameraRenderer::new(m, 0.0, 1);
        let centroid = |r: &CameraRenderer| {
            let (mut sum, mut n) = (0.0, 0.0);
            for u in 0..320 {
                if px(r, u, 200) == BLUE {
                    sum += u as f64;
                    n += 1.0;
                }
            }
            sum / n
        };
        r.render(&world(), Pose2::default(), 1.0);
        let c0 = centroid(&r);
        r.render(
            &world(),
            Pose2 {
                y_m: 0.05,
                ..Pose2::default()
            },
            1.0,
        );
        let c1 = centroid(&r);
        assert!(c1 > c0 + 5.0, "{c0} -> {c1}");
        // Turned left (CCW), the track also appears to the right.
        r.render(
            &world(),
            Pose2 {
                heading_rad: 0.1,
                ..Pose2::default()
            },
            1.0,
        );
        assert!(centroid(&r) > c0 + 5.0);
    }

    #[test]
    fn shadows_footprints_and_blinding_light() {
        let m = model(160, 120);
        let mut w = world();
        let centre = m.pixel_to_ground(80.0, 60.0).unwrap();
        w.obstacles
            .push(Obstacle::cylinder(ObstacleKind::Obstacle, [centre.x, 0.0], 0.1).unwrap());
        w.shadows.push(Shadow {
            center: [centre.x, -0.23],
            radius_m: 0.04,
            brightness: 0.5,
        });
        let mut r = CameraRenderer::new(m, 0.0, 1);
        r.render(&w, Pose2::default(), 1.0);
        assert_eq!(px(&r, 80, 60), OBSTACLE_RGB);
        let (us, vs) = m.ground_to_pixel(Point2::new(centre.x, -0.23)).unwrap();
        assert!(us > 0.0 && us < 159.0, "{us}");
        let g = w.ground.rgb;
        let half = [g[0] / 2, g[1] / 2, g[2] / 2];
        let got = px(&r, us.round() as usize, vs.round() as usize);
        for k in 0..3 {
            assert!(
                (got[k] as i32 - half[k] as i32).abs() <= 1,
                "{got:?} vs {half:?}"
            );
        }
        r.render(&w, Pose2::default(), 6.0);
        let white = r.frame_bytes().iter().filter(|&&b| b == 255).count();
        assert!(white as f64 > 0.6 * r.frame_bytes().len() as f64, "{white}");
    }

    #[test]
    fn noise_is_seeded_and_has_the_requested_spread() {
        let m = model(160, 120);
        let render = |seed, sigma| {
            let mut r = CameraRenderer::new(m, sigma, seed);
            r.render(&world(), Pose2::default(), 1.0);
            r.frame_bytes().to_vec()
        };
        // Each frame draws new noise.
        let mut r = CameraRenderer::new(m, 4.0, 5);
        r.render(&world(), Pose2::default(), 1.0);
        let first = r.frame_bytes().to_vec();
        r.render(&world(), Pose2::default(), 1.0);
        assert_ne!(first, r.frame_bytes());
        let clean = render(1, 0.0);
        let a = render(5, 4.0);
        assert_eq!(a, render(5, 4.0));
        assert_ne!(a, render(6, 4.0));
        let diffs: Vec<f64> = a
            .iter()
            .zip(&clean)
            .map(|(x, y)| *x as f64 - *y as f64)
            .collect();
        let mean = diffs.iter().sum::<f64>() / diffs.len() as f64;
        let sd =
            (diffs.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / diffs.len() as f64).sqrt();
        assert!(mean.abs() < 0.1, "{mean}");
        assert!((sd - 4.0).abs() < 0.3, "{sd}");
    }

    /// A turn of the track, textured soil, an obstacle and a trunk, two overlapping shadows.
    fn busy_world() -> World {
        let mut w = world();
        w.track = Track::from_points(
            &[[-1.0, 0.0], [1.0, 0.0], [2.0, 0.6], [20.0, 0.6]],
            0.35,
            BLUE,
        )
        .unwrap();
        w.ground.texture_contrast = 0.3;
        w.obstacles
            .push(Obstacle::cylinder(ObstacleKind::Obstacle, [1.2, 0.1], 0.1).unwrap());
        w.obstacles
            .push(Obstacle::cylinder(ObstacleKind::Trunk, [1.0, -0.3], 0.15).unwrap());
        w.shadows.push(Shadow {
            center: [1.1, 0.0],
            radius_m: 0.2,
            brightness: 0.6,
        });
        w.shadows.push(Shadow {
            center: [0.9, 0.1],
            radius_m: 0.1,
            brightness: 0.7,
        });
        w
    }

    /// The frame's bytes do not depend on the render thread count, with noise, shadows,
    /// footprints, a turn of the track, a moving robot and frame sizes whose height does not
    /// divide by the thread count.
    #[test]
    fn frames_are_identical_for_any_thread_count() {
        let w = busy_world();
        for (wd, ht) in [(160, 121), (97, 37), (64, 9)] {
            let frames = |threads: usize| {
                let mut r = CameraRenderer::new(model(wd, ht), 3.0, 7);
                r.set_threads(threads);
                assert_eq!(r.threads(), threads.min(ht as usize));
                (0..3)
                    .map(|k| {
                        let pose = Pose2 {
                            x_m: 0.1 * k as f64,
                            y_m: 0.02 * k as f64,
                            heading_rad: 0.05 * k as f64,
                        };
                        r.render(&w, pose, 1.0 + 0.2 * k as f64);
                        r.frame_bytes().to_vec()
                    })
                    .collect::<Vec<_>>()
            };
            let one = frames(1);
            assert_ne!(one[0], one[1]);
            for threads in [2, 3, 4] {
                assert!(frames(threads) == one, "{wd}x{ht}, {threads} threads");
            }
        }
        // A renderer switched between thread counts keeps rendering the same sequence.
        let mut r = CameraRenderer::new(model(97, 37), 3.0, 7);
        let mut s = CameraRenderer::new(model(97, 37), 3.0, 7);
        r.set_threads(1);
        for threads in [3, 2, 1] {
            s.set_threads(threads);
            r.render(&w, Pose2::default(), 1.0);
            s.render(&w, Pose2::default(), 1.0);
            assert!(r.frame_bytes() == s.frame_bytes(), "{threads}");
        }
    }

    /// A 64-bit linear congruential sequence from `seed` (test cases).
    fn lcg(mut state: u64) -> impl FnMut() -> u64 {
        move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            state
        }
    }

    /// A span from `in_cell` is exactly the pixels that stepping one by one keeps in the cell
    /// (so painting spans gives the old per-pixel stepping's bytes).
    #[test]
    fn in_cell_spans_equal_stepping_pixel_by_pixel() {
        let mut next = lcg(0x1234_5678_9abc_def0u64);
        let mut cases = vec![
            (0, 0, 7),
            (0xFFFF_FFFF, 1, 9),
            (0x1_0000_0000, (-1i64) as u64, 9),
            (5, 1 << 32, 4),
            (5, (-(1i64 << 32)) as u64, 4),
            (0x7_FFFF_FFFF, (1u64 << 31) + 1, 5),
        ];
        for _ in 0..20_000 {
            let f = next();
            // Steps from tiny to more than a cell per pixel, both signs.
            let mag = next() >> (next() % 64);
            let d = if next() & 1 == 0 {
                mag
            } else {
                mag.wrapping_neg()
            };
            cases.push((f, d, 1 + (next() % 700) as usize));
        }
        for (f, d, max) in cases {
            let n = in_cell(f, d, max);
            assert!((1..=max).contains(&n), "{f:x} {d:x} {max}: {n}");
            let cell = |j: usize| f.wrapping_add(d.wrapping_mul(j as u64)) >> 32;
            assert!((0..n).all(|j| cell(j) == cell(0)), "{f:x} {d:x} {max}: {n}");
            assert!(n == max || cell(n) != cell(0), "{f:x} {d:x} {max}: {n}");
        }
    }

    /// `fill_rgb` writes exactly the colour's bytes into every pixel of the slice, for every
    /// length, and nothing outside it.
    #[test]
    fn fill_rgb_equals_filling_pixel_by_pixel() {
        for n in 0..100 {
            for c in [[1, 2, 3], [255, 0, 128], [7, 7, 7]] {
                let mut buf = vec![9u8; 3 * n + 6];
                fill_rgb(&mut buf[3..3 + 3 * n], c);
                let mut want = vec![9u8; 3 * n + 6];
                for px in want[3..3 + 3 * n].chunks_exact_mut(3) {
                    px.copy_from_slice(&c);
                }
                assert_eq!(buf, want, "{n} pixels of {c:?}");
            }
        }
    }

    /// Walking a texture axis crossing by crossing gives, at every pixel, the cell that the
    /// fixed-point coordinate `f0 + d·u` (wrapping) is in, for steps up to just under a cell per
    /// pixel of both signs, zero, and starts anywhere in a cell.
    #[test]
    fn axis_walk_equals_stepping_pixel_by_pixel() {
        let mut next = lcg(0x0bad_5eed_1234_5678u64);
        let mut cases = vec![
            (0, 0, 0),
            (0xFFFF_FFFF, 1, 3),
            (0x1_0000_0000, (-1i64) as u64, 3),
            (5, CELL - 1, 0),
            (5, (1 - CELL as i64) as u64, 1),
            (u64::MAX, CELL / 3, 7),
            (0, (-(CELL as i64 / 3)) as u64, 7),
        ];
        for _ in 0..3000 {
            let mag = (next() >> 32) >> (next() % 32);
            let d = if next() & 1 == 0 {
                mag
            } else {
                mag.wrapping_neg()
            };
            cases.push((next(), d, (next() % 1000) as usize));
        }
        for (f0, d, u0) in cases {
            let st = AxisStep::new(d);
            assert!(st.steppable(), "{d:x}");
            let cell = |u: usize| (f0.wrapping_add(d.wrapping_mul(u as u64)) >> 32) as usize & 255;
            let mut w = AxisWalk::start(f0, d, &st, u0);
            for u in u0..u0 + 700 {
                if w.next == u {
                    w.cross(&st);
                }
                assert!(w.next > u, "{f0:x} {d:x} from {u0}: at {u}");
                assert_eq!(w.cell, cell(u), "{f0:x} {d:x} from {u0}: at {u}");
            }
        }
    }

    /// The per-pixel reference of [`CameraRenderer::render`]: every output pixel of every run
    /// coloured on its own (its virtual row set up by [`row_setup`], its texture cell from the
    /// fixed-point coordinate of its column, its colour by [`colour`]), then every byte's noise
    /// added on its own.
    fn render_reference(r: &mut CameraRenderer, world: &World, pose: Pose2, gain: f64) {
        let (ctx, bands, frame) = r.prepare(world, pose, gain);
        let fw = ctx.frame_w;
        for band in bands.iter_mut() {
            let base = band.row0 * fw;
            for run in band.runs.clone() {
                let geom = match run.row {
                    NO_SOURCE => None,
                    row => ctx.rows[row as usize],
                };
                for j in 0..run.len as usize {
                    let px = 3 * (base + run.dst as usize + j);
                    let c = match geom {
                        None if run.row == NO_SOURCE => [0; 3],
                        None => ctx.horizon,
                        Some(geom) => {
                            let st = row_setup(&ctx, geom, &mut band.scratch);
                            let u = run.col as usize + j;
                            let fx = st.fx0.wrapping_add(st.dfx.wrapping_mul(u as u64));
                            let fy = st.fy0.wrapping_add(st.dfy.wrapping_mul(u as u64));
                            let m = ctx.texture
                                [((fy >> 32) as usize & 255) << 8 | (fx >> 32) as usize & 255];
                            let (class, shade) = band.scratch.at(u);
                            colour(&ctx.bases, class, m as u64, shade as u64)
                        }
                    };
                    frame[px..px + 3].copy_from_slice(&c);
                }
            }
        }
        for (i, b) in frame.iter_mut().enumerate() {
            let (block, in_block) = (i / NOISE_BLOCK_BYTES, i % NOISE_BLOCK_BYTES);
            let at = noise_offset(&ctx, block) + in_block;
            *b = match ctx.noise {
                NoiseTable::None => *b,
                NoiseTable::Signed(t) => b.saturating_add_signed(t[at]),
                NoiseTable::Split(pos, neg) => b.saturating_add(pos[at]).saturating_sub(neg[at]),
            };
        }
        r.frame_no += 1;
    }

    /// Frames equal the per-pixel reference byte for byte: turns of the track, footprints,
    /// overlapping shadows, textured soil (cells from far below to far above a pixel, so both
    /// the cell walk and the span solver paint), both noise tables and none, 1 to 3 threads,
    /// several frame sizes, poses and gains.
    #[test]
    fn frames_equal_the_per_pixel_reference() {
        let mut w = busy_world();
        w.shadows.push(Shadow {
            center: [2.0, 0.5],
            radius_m: 0.8,
            brightness: 0.8,
        });
        let mut checked = 0;
        for (wd, ht, sigma, cell_m, threads) in [
            (640, 480, 3.0, 0.03, 1),
            (160, 121, 60.0, 0.002, 2),
            (97, 37, 3.0, 0.5, 1),
            (64, 48, 0.0, 0.05, 3),
        ] {
            w.ground.texture_cell_m = cell_m;
            let mut fast = CameraRenderer::new(model(wd, ht), sigma, 7);
            fast.set_threads(threads);
            let mut slow = fast.clone();
            for k in 0..4 {
                let pose = Pose2 {
                    x_m: 0.3 * k as f64,
                    y_m: 0.05 * k as f64 - 0.1,
                    heading_rad: 0.2 * k as f64 - 0.3,
                };
                let gain = 0.8 + 0.3 * k as f64;
                fast.render(&w, pose, gain);
                render_reference(&mut slow, &w, pose, gain);
                assert!(
                    fast.frame_bytes() == slow.frame_bytes(),
                    "{wd}x{ht}, frame {k}"
                );
                checked += 1;
            }
        }
        assert_eq!(checked, 16);
    }

    /// `rem_2_40` equals `rem_euclid(2^40)` (as a value, and as the `u64` it is cast to), on
    /// random magnitudes from 1e-30 to 1e30 of both signs, values next to multiples of 2^40,
    /// zeros, infinities and NaN.
    #[test]
    fn rem_2_40_equals_rem_euclid() {
        let p = 1_099_511_627_776.0f64;
        let mut xs = vec![
            0.0,
            -0.0,
            p,
            -p,
            2.0 * p,
            -3.0 * p,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        xs.extend([
            f64::NAN,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
        ]);
        for k in [-5.0, -1.0, 1.0, 7.0, 1e6, -1e9] {
            let m = k * p;
            xs.extend([
                m,
                m.next_up(),
                m.next_down(),
                m + 0.5,
                m - 0.5,
                m + 1e-9,
                m - 1e-9,
            ]);
        }
        let mut state = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..100_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let mant = (state >> 11) as f64 / (1u64 << 53) as f64;
            let exp = (state % 200) as i32 - 100;
            let x = mant * 10f64.powi(exp / 3) * 2f64.powi(exp);
            xs.extend([x, -x]);
        }
        for x in xs {
            let (a, b) = (rem_2_40(x), x.rem_euclid(p));
            assert!(a == b || (a.is_nan() && b.is_nan()), "{x:e}: {a} {b}");
            assert_eq!(a as u64, b as u64, "{x:e}");
        }
    }

    /// A degenerate model (a zero-sized frame) renders an empty frame instead of panicking.
    #[test]
    fn zero_sized_frames_do_not_panic() {
        for (w, h) in [(0, 0), (0, 10), (10, 0)] {
            let mut m = model(64, 48);
            (m.width_px, m.height_px) = (w, h);
            let mut r = CameraRenderer::new(m, 2.0, 1);
            r.set_threads(3);
            r.render(&world(), Pose2::default(), 1.0);
            assert!(r.frame_bytes().is_empty());
        }
    }

    /// The signed noise table adds exactly what the (positive, negative) pair adds, for every
    /// byte and offset it can hold; large σ (offsets beyond ±127) keeps the pair.
    #[test]
    fn signed_noise_equals_the_saturating_pair() {
        for v in 0..=255u8 {
            for n in -127..=127i16 {
                let (p, q) = (n.clamp(0, 255) as u8, (-n).clamp(0, 255) as u8);
                let signed = (((v ^ 0x80) as i8).saturating_add(n as i8) as u8) ^ 0x80;
                assert_eq!(signed, v.saturating_add(p).saturating_sub(q), "{v} {n}");
            }
        }
        // Both builds of the row loop (dispatched: AVX2 on AVX2 CPUs; baseline) on every
        // (byte, noise) pair, in a length that is not a multiple of the vector width.
        let pairs: Vec<(u8, i8)> = (0..=255u8)
            .flat_map(|v| (-128..=127i16).map(move |n| (v, n as i8)))
            .chain([(7, 3)])
            .collect();
        let noise: Vec<i8> = pairs.iter().map(|p| p.1).collect();
        let want: Vec<u8> = pairs
            .iter()
            .map(|&(v, n)| (((v ^ 0x80) as i8).saturating_add(n) as u8) ^ 0x80)
            .collect();
        let src: Vec<u8> = pairs.iter().map(|p| p.0).collect();
        let (mut a, mut b) = (vec![0; src.len()], vec![0; src.len()]);
        add_signed_noise(&mut a, &src, &noise);
        add_signed_noise_portable(&mut b, &src, &noise);
        assert_eq!(a, want);
        assert_eq!(b, want);
        // Every length up to a few blocks (the tail is an overlapping block, or bytes one by one
        // below 32), at several offsets into the pairs.
        for len in 0..100 {
            for at in [0, 1, 31, 1000] {
                let r = at..at + len;
                let (mut a, mut b) = (vec![0; len], vec![0; len]);
                add_signed_noise(&mut a, &src[r.clone()], &noise[r.clone()]);
                add_signed_noise_portable(&mut b, &src[r.clone()], &noise[r.clone()]);
                assert_eq!(a, want[r.clone()], "{len} at {at}");
                assert_eq!(b, want[r], "{len} at {at}");
            }
        }
        let small = CameraRenderer::new(model(16, 12), 4.0, 1);
        assert!(matches!(small.noise, NoiseTable::Signed(_)));
        let large = CameraRenderer::new(model(16, 12), 60.0, 1);
        assert!(matches!(large.noise, NoiseTable::Split(..)));
    }

    #[test]
    fn frame_view_is_valid_rgb8() {
        let r = CameraRenderer::new(model(64, 48), 1.0, 1);
        let f = r.frame_view(42);
        assert_eq!(f.validate(), Ok(()));
        assert_eq!(
            (f.width, f.height, f.stamp_us, f.format),
            (64, 48, 42, PixelFormat::Rgb8)
        );
    }
}
