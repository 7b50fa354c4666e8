//! The vision half of the controller (§4): camera frame -> track mask -> scan lines -> fuzzy
//! command, plus the geometric track estimate (τ_rows, β_rows) for the heading law.
//!
//! [`VisionPipeline`] owns every buffer and reuses it: after the first frame of a given size,
//! [`VisionPipeline::process`] allocates nothing. The stage buffers stay readable after a call
//! (`hue_plane`, `mean_plane`, `binary_mask`, `eroded_mask`) so that tools can dump them.

use crate::Config;
use crate::math::Point2;
use crate::vision::camera::{CameraModel, UndistortMap};
use crate::vision::erosion::{ErosionScratch, erode_binary_diamond};
use crate::vision::frame::{FrameError, FrameView, PixelFormat};
use crate::vision::fuzzy::{RuleTable, defuzzify, memberships};
use crate::vision::hue::{ChromaCount, hue_row_counting};
use crate::vision::mean_filter::{MeanScratch, mean_filter_streaming};
use crate::vision::otsu::{
    PairHistogram, binarize, bottom_centre_is_above, class_means, otsu_threshold,
};
use crate::vision::scan_lines::{ScanLine, scan_lines};
use crate::vision::track_geometry::{
    TrackRun, centre_points, fit_track, navigation_point, near_part, track_runs,
};
use crate::vision::{Breakpoints, TrackPolarity, VisionConfig};
use serde::Serialize;

/// Every how many rows and columns the washed-out test samples a pixel
/// ([`crate::vision::hue::chromatic_fraction`]).
const CHROMA_SAMPLE_STEP: usize = 4;

/// Largest frame side accepted (px): keeps every index and distance in range.
pub const MAX_SIDE_PX: u32 = 16_384;

/// Why a frame could not be processed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VisionError {
    /// The frame's layout does not fit its buffer (empty, stride too small, truncated).
    #[error("vision: {0}")]
    Frame(#[from] FrameError),
    /// The frame is larger than [`MAX_SIDE_PX`] on a side.
    #[error("vision: frame {width}x{height} exceeds {MAX_SIDE_PX} px on a side")]
    TooLarge {
        /// Width in pixels.
        width: u32,
        /// Height in pixels.
        height: u32,
    },
    /// The camera section of the configuration is invalid.
    #[error("vision: camera config: {0}")]
    Camera(String),
}

/// Why `track_found` is false (or `Found`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TrackStatus {
    /// A track was found.
    Found,
    /// The filtered hue has a single value: there is nothing to split.
    UniformImage,
    /// Fewer than `vision.min_chromatic_fraction` of the pixels have colour (`vision.min_chroma`):
    /// the frame is washed out (blinded, covered, dark) and its hue is noise.
    WashedOut,
    /// The two Otsu classes' mean H differ by less than `vision.min_hue_separation`, or (with
    /// `track_polarity = auto`) the track class's mean moved by more than that from the previous
    /// frame's: no class has the track's colour, Otsu only split the ground's texture.
    NoTrackColour,
    /// Fewer eroded track pixels than `vision.min_track_fraction` of the frame.
    TooFewPixels,
    /// No seed of the scan lines lies on the track and no centre line could be fitted.
    NotOnTrack,
}

/// What one frame gave.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VisionOutcome {
    /// Frame time, µs (copied from the frame).
    pub stamp_us: i64,
    /// Frame width (px).
    pub width: u32,
    /// Frame height (px).
    pub height: u32,
    /// True when a track is in view (see `status`).
    pub track_found: bool,
    /// Why (not) found.
    pub status: TrackStatus,
    /// Otsu level of the filtered H, in [0, 1] like `graythresh` (Eq. 24).
    pub hue_threshold: f64,
    /// Whether the track class was the one above the threshold.
    pub track_above: bool,
    /// Track pixels after erosion.
    pub track_pixels: u64,
    /// PCLeft (Eq. 26), px.
    pub pc_left: f64,
    /// PCRight (Eq. 26), px.
    pub pc_right: f64,
    /// Scan lines that started on the track.
    pub seeds_on_track: u32,
    /// Per scan line counts.
    pub lines: Vec<ScanLine>,
    /// Fuzzy speed command v_vis (Eq. 29), m/s.
    pub v_vis: f64,
    /// Fuzzy steering command θ_vis (Eq. 30), degrees, 90 = straight, > 90 = left.
    pub theta_vis_deg: f64,
    /// θ_vis − 90° in radians: the steering angle, CCW (left) positive.
    pub steer_rad: f64,
    /// True when the centre line gave a ground-line fit (τ, β below are meaningful).
    pub geometry_valid: bool,
    /// τ_rows (m): signed distance robot origin -> track centre line, + = track on the left.
    pub lateral_offset_m: f64,
    /// β_rows (rad): track direction from the robot's +x axis, CCW +.
    pub track_angle_rad: f64,
    /// Centre-line points used by the fit.
    pub geometry_points: u32,
    /// The navigation point C (robot frame, m) at `control.lookahead_m` on the centre line, when
    /// the geometry is valid (`track_geometry::navigation_point`).
    pub nav_point_m: Option<[f64; 2]>,
    /// Mean-filter window used (px).
    pub mean_window_px: u32,
    /// Diamond radius used (px).
    pub diamond_radius_px: u32,
    /// Membership breakpoints used for PCLeft.
    pub pc_left_breakpoints: Breakpoints,
    /// Membership breakpoints used for PCRight.
    pub pc_right_breakpoints: Breakpoints,
}

impl VisionOutcome {
    fn empty() -> VisionOutcome {
        VisionOutcome {
            stamp_us: 0,
            width: 0,
            height: 0,
            track_found: false,
            status: TrackStatus::UniformImage,
            hue_threshold: 0.0,
            track_above: true,
            track_pixels: 0,
            pc_left: 0.0,
            pc_right: 0.0,
            seeds_on_track: 0,
            lines: Vec::new(),
            v_vis: 0.0,
            theta_vis_deg: 90.0,
            steer_rad: 0.0,
            geometry_valid: false,
            lateral_offset_m: 0.0,
            track_angle_rad: 0.0,
            geometry_points: 0,
            nav_point_m: None,
            mean_window_px: 0,
            diamond_radius_px: 0,
            pc_left_breakpoints: Breakpoints::default(),
            pc_right_breakpoints: Breakpoints::default(),
        }
    }
}

/// Per-frame-size derived parameters.
#[derive(Debug, Clone)]
struct SizeParams {
    width: u32,
    height: u32,
    camera: Option<CameraModel>,
    map: Option<UndistortMap>,
    window: u32,
    radius: u32,
    left: Breakpoints,
    right: Breakpoints,
}

/// The vision pipeline with its reusable buffers.
#[derive(Debug, Clone)]
pub struct VisionPipeline {
    cfg: VisionConfig,
    lookahead_m: f64,
    track_level: Option<f64>,
    rules: RuleTable,
    base_camera: Result<CameraModel, String>,
    size: Option<SizeParams>,
    undistorted: Vec<u8>,
    hue: Vec<u8>,
    mean: Vec<u8>,
    binary: Vec<u8>,
    eroded: Vec<u8>,
    erosion: ErosionScratch,
    mean_scratch: MeanScratch,
    histogram: PairHistogram,
    runs: Vec<TrackRun>,
    ground: Vec<Point2>,
    outcome: VisionOutcome,
}

impl VisionPipeline {
    /// A pipeline for `config.vision`. An invalid camera section is reported by
    /// [`VisionPipeline::process`] as [`VisionError::Camera`].
    pub fn new(config: &Config) -> VisionPipeline {
        let cfg = config.vision.clone();
        VisionPipeline {
            rules: cfg.rules(),
            base_camera: cfg.camera.model().map_err(|e| e.to_string()),
            cfg,
            lookahead_m: config.control.lookahead_m,
            track_level: None,
            size: None,
            undistorted: Vec::new(),
            hue: Vec::new(),
            mean: Vec::new(),
            binary: Vec::new(),
            eroded: Vec::new(),
            erosion: ErosionScratch::default(),
            mean_scratch: MeanScratch::default(),
            histogram: PairHistogram::default(),
            runs: Vec::new(),
            ground: Vec::new(),
            outcome: VisionOutcome::empty(),
        }
    }

    /// Mean filtered H (0-255) of the track class in the newest frame with a track: the memory
    /// of `track_polarity = auto`. Part of the controller's state (snapshots carry it).
    pub fn track_level(&self) -> Option<f64> {
        self.track_level
    }

    /// Sets the memory of [`VisionPipeline::track_level`] (restoring a snapshot; `None` forgets).
    pub fn set_track_level(&mut self, level: Option<f64>) {
        self.track_level = level;
    }

    /// The configuration in use.
    pub fn config(&self) -> &VisionConfig {
        &self.cfg
    }

    /// The camera model scaled to the last processed frame (undistorted if frames are remapped).
    pub fn camera(&self) -> Option<&CameraModel> {
        self.size.as_ref().and_then(|s| s.camera.as_ref())
    }

    /// The last outcome.
    pub fn outcome(&self) -> &VisionOutcome {
        &self.outcome
    }

    /// 8-bit hue codes round(255·H) of the last frame, packed `width·height`.
    pub fn hue_plane(&self) -> &[u8] {
        &self.hue
    }

    /// Mean-filtered hue codes of the last frame.
    pub fn mean_plane(&self) -> &[u8] {
        &self.mean
    }

    /// Binarised mask (1 = track) of the last frame.
    pub fn binary_mask(&self) -> &[u8] {
        &self.binary
    }

    /// Eroded mask (1 = track) of the last frame.
    pub fn eroded_mask(&self) -> &[u8] {
        &self.eroded
    }

    /// The eroded mask (1 = track, packed `width·height`) of the last frame the pipeline
    /// processed, with its size; `None` before the first frame (or if the last frame changed
    /// the size and was then refused).
    pub fn eroded_mask_view(&self) -> Option<(u32, u32, &[u8])> {
        let sp = self.size.as_ref()?;
        let n = sp.width as usize * sp.height as usize;
        (n > 0 && self.eroded.len() == n).then_some((sp.width, sp.height, &self.eroded[..]))
    }

    fn params_for(&mut self, width: u32, height: u32) -> Result<(), VisionError> {
        if self
            .size
            .as_ref()
            .is_some_and(|s| s.width == width && s.height == height)
        {
            return Ok(());
        }
        let base = self.base_camera.clone().map_err(VisionError::Camera)?;
        let scaled = base.scaled_to(width, height);
        let map = self.cfg.undistort_frame.then(|| UndistortMap::new(&scaled));
        let camera = if self.cfg.undistort_frame {
            scaled.undistorted()
        } else {
            scaled
        };
        let (left, right) = if self.cfg.membership_auto {
            let row = (f64::from(height) - 1.0) / 2.0;
            let half = camera
                .ground_width_px_at_row(row, self.cfg.track_width_m)
                .map(|w| w / 2.0)
                .filter(|c| c.is_finite() && *c >= 1.0)
                .unwrap_or(f64::from(width) / 4.0)
                .min(f64::from(width) / 2.0);
            let b = Breakpoints::from_half_width_px(half);
            (b, b)
        } else {
            (self.cfg.pc_left, self.cfg.pc_right)
        };
        self.size = Some(SizeParams {
            width,
            height,
            camera: Some(camera),
            map,
            window: self.cfg.mean_window_for(width, height),
            radius: self.cfg.diamond_radius_for(width, height),
            left,
            right,
        });
        Ok(())
    }

    /// Runs the whole vision step on one frame. Errors leave the previous outcome in place.
    pub fn process(&mut self, frame: &FrameView) -> Result<&VisionOutcome, VisionError> {
        frame.validate()?;
        if frame.width > MAX_SIDE_PX || frame.height > MAX_SIDE_PX {
            return Err(VisionError::TooLarge {
                width: frame.width,
                height: frame.height,
            });
        }
        self.params_for(frame.width, frame.height)?;
        let sp = self.size.as_ref().expect("params_for sets size");
        let (w, h) = (frame.width as usize, frame.height as usize);

        // Stage 0 (optional): undistort the whole frame.
        let src = if let Some(map) = &sp.map {
            let bpp = frame.format.bytes_per_pixel();
            self.undistorted.resize(w * h * bpp, 0);
            map.remap(frame.data, frame.stride_bytes, bpp, &mut self.undistorted);
            FrameView {
                stride_bytes: w * bpp,
                data: &self.undistorted,
                ..*frame
            }
        } else {
            *frame
        };
        src.validate()?;
        // Stages 1–2: H (hue_row) streamed row by row into the mean filter (Eq. 23), so each hue
        // row is filtered while still in cache; the hue plane is kept whole for dumps. The
        // washed-out test samples the same frame rows as they go by.
        let mut chroma = ChromaCount::default();
        let min_chroma = self.cfg.min_chroma;
        mean_filter_streaming(
            &mut self.hue,
            w,
            h,
            sp.window as usize,
            &mut self.mean,
            &mut self.mean_scratch,
            |y, row| hue_row_counting(&src, y, row, min_chroma, CHROMA_SAMPLE_STEP, &mut chroma),
            |row| self.histogram.add(row),
        );
        // Stages 3–5: Otsu (Eq. 24), binarisation, erosion (Eq. 25).
        let mut hist = [0u32; 256];
        self.histogram.finish(&mut hist);
        let otsu = otsu_threshold(&hist, self.cfg.otsu_tie);
        let means = class_means(&hist, otsu.cut);
        let above = match self.cfg.track_polarity {
            TrackPolarity::Above => true,
            TrackPolarity::Below => false,
            TrackPolarity::Auto => match self.track_level {
                Some(t) => (means.1 - t).abs() <= (means.0 - t).abs(),
                None => bottom_centre_is_above(&self.mean, w, h, otsu.cut),
            },
        };
        // The track's colour must stand out from the rest, and (with `auto`) still be the
        // colour it had: otherwise Otsu only split the ground's texture.
        let track_mean = if above { means.1 } else { means.0 };
        let colour_ok = (means.1 - means.0).abs() >= f64::from(self.cfg.min_hue_separation)
            && (self.cfg.track_polarity != TrackPolarity::Auto
                || self.track_level.is_none_or(|t| {
                    (track_mean - t).abs() <= f64::from(self.cfg.min_hue_separation)
                }));
        binarize(&self.mean, otsu.cut, above, &mut self.binary);
        if !otsu.valid {
            // No split exists: nothing is track.
            self.binary.fill(0);
        }
        // `binarize` writes 0/1: the packing can read bit 0 as it is.
        let track_pixels = erode_binary_diamond(
            &self.binary,
            w,
            h,
            sp.radius,
            &mut self.eroded,
            &mut self.erosion,
        );

        // Stage 6: scan lines (Eq. 26) and the fuzzy controller (Eq. 27–30).
        let out = &mut self.outcome;
        let (pc_left, pc_right) = scan_lines(
            &self.eroded,
            w,
            h,
            self.cfg.scan_lines as usize,
            &mut out.lines,
        );
        let seeds_on_track = out.lines.iter().filter(|l| l.pcl > 0 || l.pcr > 0).count() as u32;
        let cmd = defuzzify(
            memberships(pc_left, &sp.left),
            memberships(pc_right, &sp.right),
            &self.rules,
            self.cfg.speed_gain_mps,
        );

        // Stage 7: geometric estimate from the centre line.
        let row_step = (h / 48).max(1);
        track_runs(&self.eroded, w, h, row_step, &mut self.runs);
        let camera = sp.camera.as_ref().expect("camera set with size");
        centre_points(
            &self.runs,
            w,
            sp.radius,
            self.cfg.track_width_m,
            camera,
            &mut self.ground,
        );
        let line = fit_track(near_part(&self.ground, self.cfg.fit_depth_m));

        let enough =
            track_pixels as f64 >= self.cfg.min_track_fraction * (w * h) as f64 && track_pixels > 0;
        let washed_out = chroma.fraction() < self.cfg.min_chromatic_fraction;
        let status = if !otsu.valid {
            TrackStatus::UniformImage
        } else if washed_out {
            TrackStatus::WashedOut
        } else if !colour_ok {
            TrackStatus::NoTrackColour
        } else if !enough {
            TrackStatus::TooFewPixels
        } else if seeds_on_track == 0 && line.is_none() {
            TrackStatus::NotOnTrack
        } else {
            TrackStatus::Found
        };
        let found = status == TrackStatus::Found;
        if found {
            self.track_level = Some(track_mean);
        }
        out.stamp_us = frame.stamp_us;
        out.width = frame.width;
        out.height = frame.height;
        out.track_found = found;
        out.status = status;
        out.hue_threshold = otsu.level;
        out.track_above = above;
        out.track_pixels = track_pixels;
        out.pc_left = pc_left;
        out.pc_right = pc_right;
        out.seeds_on_track = seeds_on_track;
        out.v_vis = if found { cmd.v_vis } else { 0.0 };
        out.theta_vis_deg = if found { cmd.theta_vis_deg } else { 90.0 };
        out.steer_rad = (out.theta_vis_deg - 90.0).to_radians();
        out.geometry_valid = found && line.is_some();
        let line = line.filter(|_| found);
        out.lateral_offset_m = line.map_or(0.0, |l| l.lateral_offset_m);
        out.track_angle_rad = line.map_or(0.0, |l| l.track_angle_rad);
        out.geometry_points = line.map_or(0, |l| l.points as u32);
        out.nav_point_m = line
            .and_then(|l| navigation_point(&self.ground, &l, self.lookahead_m))
            .map(|c| [c.x, c.y]);
        out.mean_window_px = sp.window;
        out.diamond_radius_px = sp.radius;
        out.pc_left_breakpoints = sp.left;
        out.pc_right_breakpoints = sp.right;
        Ok(&self.outcome)
    }
}

/// Convenience for tests and tools: a packed frame view over `data`.
pub fn packed_frame(width: u32, height: u32, format: PixelFormat, data: &[u8]) -> FrameView<'_> {
    FrameView {
        stamp_us: 0,
        width,
        height,
        stride_bytes: width as usize * format.bytes_per_pixel(),
        format,
        data,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const ROAD: [u8; 3] = [150, 110, 80];
    const TRACK: [u8; 3] = [180, 200, 60];

    /// Renders the default camera's view of a straight track `offset_m` to the left of the robot,
    /// at angle `angle_rad`, `width_m` wide (RGB, packed). `brightness` scales all channels.
    fn render(w: u32, h: u32, offset_m: f64, angle_rad: f64, brightness: f64) -> Vec<u8> {
        let cam = Config::default()
            .vision
            .camera
            .model()
            .unwrap()
            .scaled_to(w, h);
        let mut out = Vec::with_capacity((w * h * 3) as usize);
        let (s, c) = angle_rad.sin_cos();
        for v in 0..h {
            for u in 0..w {
                let on = cam
                    .pixel_to_ground(f64::from(u), f64::from(v))
                    .is_some_and(|p| (p.y * c - p.x * s - offset_m).abs() <= 0.175);
                let px = if on { TRACK } else { ROAD };
                out.extend(
                    px.iter()
                        .map(|&x| (f64::from(x) * brightness).round() as u8),
                );
            }
        }
        out
    }

    fn run(cfg: &Config, w: u32, h: u32, data: &[u8]) -> VisionOutcome {
        let mut p = VisionPipeline::new(cfg);
        p.process(&packed_frame(w, h, PixelFormat::Rgb8, data))
            .unwrap()
            .clone()
    }

    #[test]
    fn centred_straight_track_goes_straight() {
        let (w, h) = (161, 130);
        let o = run(&Config::default(), w, h, &render(w, h, 0.0, 0.0, 1.0));
        assert!(o.track_found, "{o:?}");
        assert!(o.track_above);
        assert_eq!(o.seeds_on_track, 11);
        assert!((o.pc_left - o.pc_right).abs() <= 2.0, "{o:?}");
        assert!((o.theta_vis_deg - 90.0).abs() < 2.0);
        assert!(o.geometry_valid);
        assert!(o.lateral_offset_m.abs() < 0.01, "{}", o.lateral_offset_m);
        assert!(o.track_angle_rad.abs() < 0.03, "{}", o.track_angle_rad);
        // Hue threshold between the road's (0.071) and the track's (0.190) H.
        assert!(o.hue_threshold > 0.07 && o.hue_threshold < 0.19);
    }

    #[test]
    fn offset_and_angle_are_recovered_and_steer_towards_the_track() {
        let (w, h) = (200, 162);
        let o = run(&Config::default(), w, h, &render(w, h, 0.05, 0.1, 1.0));
        assert!(o.track_found && o.track_above);
        assert!(o.pc_left > o.pc_right, "{o:?}");
        assert!(
            o.theta_vis_deg > 90.0,
            "track on the left must steer left: {o:?}"
        );
        assert!((o.lateral_offset_m - 0.05).abs() < 0.01, "{o:?}");
        assert!(
            (o.track_angle_rad - 0.1).abs() < 0.03,
            "{}",
            o.track_angle_rad
        );
        // Robot beside its track: `auto` takes the road under it as the track class, an
        // explicit polarity does not.
        let img = render(w, h, 0.08, 0.15, 1.0);
        assert!(!run(&Config::default(), w, h, &img).track_above);
        let above = Config::default()
            .with_overrides(&["vision.track_polarity=above"])
            .unwrap();
        let o = run(&above, w, h, &img);
        assert!(
            (o.lateral_offset_m - 0.08).abs() < 0.01,
            "{}",
            o.lateral_offset_m
        );
        assert!(
            (o.track_angle_rad - 0.15).abs() < 0.03,
            "{}",
            o.track_angle_rad
        );
        let o = run(&Config::default(), w, h, &render(w, h, -0.08, 0.0, 1.0));
        assert!(o.theta_vis_deg < 90.0 && o.lateral_offset_m < -0.06);
    }

    #[test]
    fn mirror_image_steers_exactly_opposite() {
        for w in [120u32, 121] {
            let h = 97;
            let img = render(w, h, 0.05, 0.1, 1.0);
            let mut mirrored = img.clone();
            for (src, dst) in img
                .chunks_exact(w as usize * 3)
                .zip(mirrored.chunks_exact_mut(w as usize * 3))
            {
                for x in 0..w as usize {
                    dst[x * 3..x * 3 + 3]
                        .copy_from_slice(&src[(w as usize - 1 - x) * 3..(w as usize - x) * 3]);
                }
            }
            let cfg = Config::default();
            let a = run(&cfg, w, h, &img);
            let b = run(&cfg, w, h, &mirrored);
            assert_eq!((a.pc_left, a.pc_right), (b.pc_right, b.pc_left));
            assert!((a.theta_vis_deg - (180.0 - b.theta_vis_deg)).abs() < 1e-9);
            // Table 3 as printed is not symmetric: with the track much wider than expected both
            // inputs are Large, rule 9 fires and the paper's table turns right (60°) on a centred
            // track, where the symmetric default goes straight.
            let centred = render(w, h, 0.0, 0.0, 1.0);
            let narrow = ["vision.track_width_m=0.1"];
            let sym = Config::default().with_overrides(&narrow).unwrap();
            let paper = Config::default()
                .with_overrides(&["vision.track_width_m=0.1", "vision.rule_table=paper"])
                .unwrap();
            let s = run(&sym, w, h, &centred);
            let p = run(&paper, w, h, &centred);
            assert!(s.track_found && p.track_found);
            assert!((s.theta_vis_deg - 90.0).abs() < 1.0, "{}", s.theta_vis_deg);
            assert!(p.theta_vis_deg < 70.0, "{}", p.theta_vis_deg);
        }
    }

    #[test]
    fn no_track_and_brightness_changes() {
        let (w, h) = (64, 48);
        let uniform: Vec<u8> = ROAD.iter().copied().cycle().take(64 * 48 * 3).collect();
        let o = run(&Config::default(), w, h, &uniform);
        assert!(!o.track_found);
        assert_eq!(o.status, TrackStatus::UniformImage);
        assert_eq!((o.v_vis, o.theta_vis_deg, o.track_pixels), (0.0, 90.0, 0));
        let gray = vec![90u8; 64 * 48];
        let mut p = VisionPipeline::new(&Config::default());
        let o = p
            .process(&packed_frame(w, h, PixelFormat::Gray8, &gray))
            .unwrap();
        assert!(!o.track_found);
        // A shadow (half brightness) over the whole frame hardly changes hue.
        let (w, h) = (160, 130);
        let bright = run(&Config::default(), w, h, &render(w, h, 0.03, 0.0, 1.0));
        let dark = run(&Config::default(), w, h, &render(w, h, 0.03, 0.0, 0.5));
        assert!(dark.track_found);
        assert!((bright.pc_left - dark.pc_left).abs() <= 2.0);
        assert!((bright.lateral_offset_m - dark.lateral_offset_m).abs() < 0.005);
    }

    #[test]
    fn shadow_band_across_the_track() {
        let (w, h) = (160, 130);
        let mut img = render(w, h, 0.0, 0.0, 1.0);
        // A hard shadow over the left third: brightness 0.4.
        for row in img.chunks_exact_mut(w as usize * 3) {
            for v in &mut row[..(w as usize / 3) * 3] {
                *v = (f64::from(*v) * 0.4).round() as u8;
            }
        }
        let o = run(&Config::default(), w, h, &img);
        assert!(o.track_found);
        assert!(o.lateral_offset_m.abs() < 0.02, "{}", o.lateral_offset_m);
    }

    #[test]
    fn y_junction_follows_one_branch() {
        let (w, h) = (160, 130);
        let a = render(w, h, 0.0, 0.35, 1.0);
        let b = render(w, h, 0.0, -0.35, 1.0);
        let y: Vec<u8> = a
            .chunks_exact(3)
            .zip(b.chunks_exact(3))
            .flat_map(|(p, q)| {
                if p == TRACK || q == TRACK {
                    TRACK
                } else {
                    ROAD
                }
            })
            .collect();
        let o = run(&Config::default(), w, h, &y);
        assert!(o.track_found && o.geometry_valid);
        assert!(o.track_angle_rad.abs() < 0.5);
    }

    #[test]
    fn odd_sizes_strides_and_bad_layouts() {
        let mut p = VisionPipeline::new(&Config::default());
        for (w, h) in [(1u32, 1u32), (3, 1), (1, 5), (7, 3), (9, 9)] {
            let data = render(w, h, 0.0, 0.0, 1.0);
            let o = p
                .process(&packed_frame(w, h, PixelFormat::Rgb8, &data))
                .unwrap();
            assert_eq!((o.width, o.height), (w, h));
        }
        // Stride > width·channels gives the same answer as packed.
        let (w, h) = (33u32, 27u32);
        let data = render(w, h, 0.02, 0.0, 1.0);
        let packed = p
            .process(&packed_frame(w, h, PixelFormat::Rgb8, &data))
            .unwrap()
            .clone();
        let stride = w as usize * 3 + 5;
        let mut padded = vec![0xAAu8; stride * h as usize];
        for y in 0..h as usize {
            padded[y * stride..y * stride + w as usize * 3]
                .copy_from_slice(&data[y * w as usize * 3..(y + 1) * w as usize * 3]);
        }
        let f = FrameView {
            stride_bytes: stride,
            data: &padded[..stride * (h as usize - 1) + w as usize * 3],
            ..packed_frame(w, h, PixelFormat::Rgb8, &data)
        };
        assert_eq!(p.process(&f).unwrap(), &packed);
        let truncated = FrameView {
            data: &data[..data.len() - 1],
            ..packed_frame(w, h, PixelFormat::Rgb8, &data)
        };
        assert!(matches!(
            p.process(&truncated),
            Err(VisionError::Frame(FrameError::Truncated { .. }))
        ));
        assert!(matches!(
            p.process(&packed_frame(0, 3, PixelFormat::Rgb8, &[])),
            Err(VisionError::Frame(FrameError::Empty { .. }))
        ));
        let bad = Config::default()
            .with_overrides(&["vision.camera.fx_px=2000"])
            .unwrap();
        let mut bad_cam = bad.clone();
        bad_cam.vision.camera.fy_px = -1.0;
        let mut q = VisionPipeline::new(&bad_cam);
        assert!(matches!(
            q.process(&packed_frame(w, h, PixelFormat::Rgb8, &data)),
            Err(VisionError::Camera(_))
        ));
    }

    /// The fused pipeline (hue and chroma in one row loop, rows streamed into the mean filter,
    /// the pair histogram, 0/1 erosion) against the stages one by one through their plain entry
    /// points, on clean, noisy and odd-sized frames, frame after frame through one pipeline.
    #[test]
    fn fused_stages_equal_the_plain_stage_functions() {
        use crate::vision::erosion::erode_diamond;
        use crate::vision::hue::{chromatic_fraction, hue_plane};
        use crate::vision::mean_filter::mean_filter;
        use crate::vision::otsu::histogram;
        let cfg = Config::default();
        let mut p = VisionPipeline::new(&cfg);
        let mut x = 0x5eed_u64;
        for (w, h, offset, noise) in [
            (160u32, 120u32, 0.0, 0u8),
            (160, 120, 0.05, 40),
            (97, 61, -0.04, 90),
            (200, 150, 0.1, 255),
            (160, 120, 0.02, 20),
        ] {
            let mut img = render(w, h, offset, 0.1, 1.0);
            for v in &mut img {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                *v = v.wrapping_add((x as u8) % noise.max(1));
            }
            let frame = packed_frame(w, h, PixelFormat::Rgb8, &img);
            let o = p.process(&frame).unwrap().clone();
            let (w, h) = (w as usize, h as usize);
            let (mut hue, mut mean, mut bin, mut ero) =
                (Vec::new(), Vec::new(), Vec::new(), Vec::new());
            hue_plane(&frame, &mut hue).unwrap();
            let win = cfg.vision.mean_window_for(w as u32, h as u32) as usize;
            mean_filter(&hue, w, h, win, &mut mean, &mut MeanScratch::default());
            let mut hist = [0u32; 256];
            histogram(&mean, &mut hist);
            let otsu = otsu_threshold(&hist, cfg.vision.otsu_tie);
            binarize(&mean, otsu.cut, o.track_above, &mut bin);
            if !otsu.valid {
                bin.fill(0);
            }
            let r = cfg.vision.diamond_radius_for(w as u32, h as u32);
            let count = erode_diamond(&bin, w, h, r, &mut ero, &mut ErosionScratch::default());
            assert_eq!(p.hue_plane(), &hue[..], "hue {w}x{h}");
            assert_eq!(p.mean_plane(), &mean[..], "mean {w}x{h}");
            assert_eq!(p.binary_mask(), &bin[..], "binary {w}x{h}");
            assert_eq!(p.eroded_mask(), &ero[..], "eroded {w}x{h}");
            assert_eq!((o.hue_threshold, o.track_pixels), (otsu.level, count));
            let washed = chromatic_fraction(&frame, cfg.vision.min_chroma, CHROMA_SAMPLE_STEP)
                < cfg.vision.min_chromatic_fraction;
            assert_eq!(o.status == TrackStatus::WashedOut, washed && otsu.valid);
        }
    }

    #[test]
    fn buffers_are_reused_and_results_deterministic() {
        let (w, h) = (96u32, 78u32);
        let a = render(w, h, 0.02, 0.05, 1.0);
        let b = render(w, h, -0.03, -0.05, 1.0);
        let mut p = VisionPipeline::new(&Config::default());
        let first = p
            .process(&packed_frame(w, h, PixelFormat::Rgb8, &a))
            .unwrap()
            .clone();
        let ptrs = |p: &VisionPipeline| {
            (
                p.hue.as_ptr(),
                p.mean.as_ptr(),
                p.binary.as_ptr(),
                p.eroded.as_ptr(),
                p.outcome.lines.as_ptr(),
                p.runs.as_ptr(),
                p.ground.as_ptr(),
            )
        };
        let before = ptrs(&p);
        p.process(&packed_frame(w, h, PixelFormat::Rgb8, &b))
            .unwrap();
        let again = p
            .process(&packed_frame(w, h, PixelFormat::Rgb8, &a))
            .unwrap()
            .clone();
        assert_eq!(ptrs(&p), before);
        assert_eq!(again, first);
        assert_eq!(p.hue_plane().len(), (w * h) as usize);
        // Undistorting whole frames runs through the same buffers.
        let und = Config::default()
            .with_overrides(&["vision.undistort_frame=true"])
            .unwrap();
        let o = run(&und, w, h, &a);
        assert!(o.track_found);
        assert!((o.lateral_offset_m - first.lateral_offset_m).abs() < 0.02);
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]
        #[test]
        fn any_layout_gives_a_result_or_a_typed_error(
            w in 0u32..24, h in 0u32..24, fmt in 0usize..5, pad in 0usize..7,
            cut in 0usize..40, seed in any::<u64>(), radius in 0u32..6, win in 0u32..4,
        ) {
            let format = [PixelFormat::Gray8, PixelFormat::Rgb8, PixelFormat::Bgr8,
                PixelFormat::Rgba8, PixelFormat::Bgra8][fmt];
            let stride = w as usize * format.bytes_per_pixel() + pad;
            let full = stride * h as usize;
            let len = full.saturating_sub(cut);
            let mut x = seed | 1;
            let data: Vec<u8> = (0..len).map(|_| { x ^= x << 13; x ^= x >> 7; x ^= x << 17; x as u8 }).collect();
            let cfg = Config::default().with_overrides(&[
                format!("vision.diamond_radius_px={radius}"),
                format!("vision.mean_window_px={}", 2 * win + 1),
            ]).unwrap();
            let mut p = VisionPipeline::new(&cfg);
            let f = FrameView { stamp_us: 1, width: w, height: h, stride_bytes: stride, format, data: &data };
            match p.process(&f) {
                Ok(o) => {
                    prop_assert!(f.validate().is_ok());
                    prop_assert!(o.hue_threshold >= 0.0 && o.hue_threshold <= 1.0);
                    prop_assert!(o.theta_vis_deg.is_finite() && o.v_vis.is_finite());
                    prop_assert!(o.lateral_offset_m.is_finite());
                }
                Err(VisionError::Frame(_)) => prop_assert!(f.validate().is_err()),
                Err(e) => prop_assert!(false, "unexpected {e}"),
            }
        }
    }

    #[test]
    fn washed_out_and_colourless_frames_have_no_track() {
        let (w, h) = (160, 120);
        // Blinded: near-white with a little noise (chroma < 24 everywhere).
        let white: Vec<u8> = (0..w * h * 3)
            .map(|i: u32| 250 - (i.wrapping_mul(2_654_435_761) >> 29) as u8)
            .collect();
        let o = run(&Config::default(), w, h, &white);
        assert!(!o.track_found);
        assert_eq!(o.status, TrackStatus::WashedOut);
        // Coloured, but the two halves' hues are only a few degrees apart: ground texture.
        let close: Vec<u8> = (0..w * h)
            .flat_map(|i| {
                if i % w < w / 2 {
                    [150, 110, 80]
                } else {
                    [150, 105, 80]
                }
            })
            .collect();
        let o = run(&Config::default(), w, h, &close);
        assert!(!o.track_found);
        assert_eq!(o.status, TrackStatus::NoTrackColour);
    }

    #[test]
    fn auto_polarity_keeps_the_track_colour_when_the_bottom_centre_leaves_the_track() {
        let (w, h) = (160, 120);
        let mut p = VisionPipeline::new(&Config::default());
        let centred = render(w, h, 0.0, 0.0, 1.0);
        let o = p
            .process(&packed_frame(w, h, PixelFormat::Rgb8, &centred))
            .unwrap()
            .clone();
        assert!(o.track_found);
        let level = p.track_level().unwrap();
        // Track 0.3 m to the left: the bottom centre is road now.
        let aside = render(w, h, 0.3, 0.0, 1.0);
        let o = p
            .process(&packed_frame(w, h, PixelFormat::Rgb8, &aside))
            .unwrap()
            .clone();
        assert!(o.track_found, "{o:?}");
        assert!(o.lateral_offset_m > 0.2, "{o:?}");
        assert!((p.track_level().unwrap() - level).abs() < 16.0);
        // A fresh pipeline (no memory) goes by the bottom centre and takes the road.
        let o = run(&Config::default(), w, h, &aside);
        assert!(o.track_found && o.lateral_offset_m < 0.2, "{o:?}");
    }
}
