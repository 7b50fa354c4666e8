//! Camera model (§2.2) and the guide-track vision pipeline with its fuzzy controller (§4).
//!
//! Stages, one module each, in pipeline order: [`hue`] (RGB -> H of HSV), [`mean_filter`]
//! (Eq. 23), [`otsu`] (Eq. 24) and binarisation, [`erosion`] (Eq. 25), [`scan_lines`] (Eq. 26),
//! [`fuzzy`] (Eq. 27–30, Table 3), [`track_geometry`] (τ_rows, β_rows for Eq. 15–18). The
//! pipeline that strings them together with reusable buffers is
//! [`crate::pipeline::vision::VisionPipeline`].

pub mod camera;
pub mod erosion;
pub mod frame;
pub mod fuzzy;
pub mod hue;
pub mod mean_filter;
pub mod otsu;
pub mod scan_lines;
pub mod track_geometry;

pub use camera::{CameraConfig, CameraError, CameraModel};
pub use frame::{FrameError, FrameView, PixelFormat};

use crate::config::{ConfigError, Validate, require_positive};
use serde::{Deserialize, Serialize};

/// A pixel size that is either derived from the frame size (`"auto"`) or given in pixels of the
/// frame (an integer, used as is).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PxSetting {
    /// Derived: the paper-resolution value scaled by [`resolution_scale`].
    Auto,
    /// This many pixels of the processed frame.
    Px(u32),
}

impl Serialize for PxSetting {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            PxSetting::Auto => s.serialize_str("auto"),
            PxSetting::Px(v) => s.serialize_u32(*v),
        }
    }
}

impl<'de> Deserialize<'de> for PxSetting {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = PxSetting;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("\"auto\" or a non-negative integer number of pixels")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<PxSetting, E> {
                if v == "auto" {
                    Ok(PxSetting::Auto)
                } else {
                    Err(E::custom(format!(
                        "expected \"auto\" or an integer, got \"{v}\""
                    )))
                }
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<PxSetting, E> {
                u32::try_from(v)
                    .map(PxSetting::Px)
                    .map_err(|_| E::custom(format!("pixel count out of range: {v}")))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<PxSetting, E> {
                u32::try_from(v)
                    .map(PxSetting::Px)
                    .map_err(|_| E::custom(format!("pixel count out of range: {v}")))
            }
        }
        d.deserialize_any(V)
    }
}

/// How a frame's size compares with the paper's 1600×1300: `sqrt(w·h / (1600·1300))`, the ratio
/// of pixel pitches for the same field of view (geometric mean of the two axes, so that a crop to
/// another aspect ratio is not favoured along one axis).
pub fn resolution_scale(width_px: u32, height_px: u32) -> f64 {
    let (pw, ph) = camera::PAPER_FRAME_SIZE_PX;
    ((f64::from(width_px) * f64::from(height_px)) / (f64::from(pw) * f64::from(ph))).sqrt()
}

/// Which class of the Otsu split is the track.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TrackPolarity {
    /// Track pixels have filtered H above the threshold (the paper's track, §4.1: its H is higher
    /// than the surrounding road's).
    Above,
    /// Track pixels have filtered H at or below the threshold.
    Below,
    /// On the first frame with a track, whichever class holds the majority of a small patch at
    /// the bottom centre of the frame, where the robot stands on its track; after that, the
    /// class whose mean filtered H is nearer the track class's mean of the previous frame with
    /// a track (the track's colour does not change, but on a bend the bottom centre can lie
    /// off the track, and choosing by it there flips the mask to the ground).
    Auto,
}

/// What Otsu does when several thresholds reach the same largest between-class variance (e.g.
/// empty histogram bins between the two classes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum OtsuTieRule {
    /// MATLAB `graythresh`: the mean of the tied indices (the middle of an empty gap).
    Mean,
    /// OpenCV `THRESH_OTSU`: the first (lowest) tied index.
    First,
}

/// The fuzzy rule table (Table 3) to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RuleTableName {
    /// Table 3 with mirror symmetry restored: (L, L) -> 90° (the paper prints 60°), and the
    /// mirrored pairs at exactly 180° − θ (67.5°/112.5° for the paper's 67°/112°).
    Symmetric,
    /// Table 3 exactly as printed, rule 9 (Large, Large) -> 60° included.
    Paper,
    /// `vision.custom_v` and `vision.custom_theta_deg`.
    Custom,
}

/// Breakpoints (px) of the three triangular memberships of one input (Eq. 27–28).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Breakpoints {
    /// Small is 1 on [0, s_b].
    pub s_b: f64,
    /// Small falls to 0 at s_c.
    pub s_c: f64,
    /// Medium rises from m_a.
    pub m_a: f64,
    /// Medium peaks at m_b.
    pub m_b: f64,
    /// Medium falls to 0 at m_c.
    pub m_c: f64,
    /// Large rises from l_a.
    pub l_a: f64,
    /// Large is 1 from l_b on.
    pub l_b: f64,
}

impl Default for Breakpoints {
    /// The automatic breakpoints for an expected half-track width of 100 px.
    fn default() -> Self {
        Breakpoints::from_half_width_px(100.0)
    }
}

impl Breakpoints {
    /// The default partition for an expected half-track width `c` (px): Small peaks at 0, Medium
    /// at `c`, Large at `2c`, neighbours crossing at 0.5 (a Ruspini partition: memberships sum to 1,
    /// so the defuzzified output moves smoothly with the input).
    pub fn from_half_width_px(c: f64) -> Breakpoints {
        let c = c.max(1.0);
        Breakpoints {
            s_b: 0.0,
            s_c: c,
            m_a: 0.0,
            m_b: c,
            m_c: 2.0 * c,
            l_a: c,
            l_b: 2.0 * c,
        }
    }

    fn validate(&self, field: &str) -> Result<(), ConfigError> {
        let v = [
            self.s_b, self.s_c, self.m_a, self.m_b, self.m_c, self.l_a, self.l_b,
        ];
        if v.iter().any(|x| !x.is_finite() || *x < 0.0) {
            return Err(ConfigError::invalid(
                field,
                "breakpoints must be finite and >= 0",
            ));
        }
        if !(self.s_b < self.s_c
            && self.m_a < self.m_b
            && self.m_b < self.m_c
            && self.l_a < self.l_b)
        {
            return Err(ConfigError::invalid(
                field,
                "need s_b < s_c, m_a < m_b < m_c, l_a < l_b",
            ));
        }
        Ok(())
    }
}

/// Vision parameters (§2.2, §4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VisionConfig {
    /// Camera calibration and mounting.
    pub camera: CameraConfig,
    /// Undistort whole frames with a precomputed map before the pipeline (off: the paper feeds
    /// raw frames; the centre-line points are undistorted individually either way).
    pub undistort_frame: bool,
    /// Side of the square mean-filter window, odd (Eq. 23). `"auto"`: 9 px at 1600×1300 scaled with
    /// the frame (the paper gives no size), made odd, at least 3.
    pub mean_window_px: PxSetting,
    /// Which Otsu class is the track.
    pub track_polarity: TrackPolarity,
    /// Otsu tie rule.
    pub otsu_tie: OtsuTieRule,
    /// Radius R of the flat diamond |i|+|j| <= R (Eq. 25). `"auto"`: the paper's 25 px at
    /// 1600×1300, scaled with the frame.
    pub diamond_radius_px: PxSetting,
    /// Number of seed points / scan lines on the vertical centre line (Eq. 26; paper 11).
    pub scan_lines: u32,
    /// Physical track width (m), for the automatic membership breakpoints (design: 0.35 m).
    pub track_width_m: f64,
    /// Derive membership breakpoints from the expected track width in pixels (true), or use
    /// `pc_left` / `pc_right` as given (false).
    pub membership_auto: bool,
    /// Breakpoints of PCLeft (Eq. 27), px, used when `membership_auto = false`.
    pub pc_left: Breakpoints,
    /// Breakpoints of PCRight (Eq. 28), px, used when `membership_auto = false`.
    pub pc_right: Breakpoints,
    /// Rule table (Table 3) by name.
    pub rule_table: RuleTableName,
    /// Custom rule speeds, `[PCLeft S/M/L][PCRight S/M/L]`, used when `rule_table = "custom"`.
    pub custom_v: [[f64; 3]; 3],
    /// Custom rule angles (deg, 90 = straight, > 90 = left), same layout.
    pub custom_theta_deg: [[f64; 3]; 3],
    /// Gain K of Eq. (29) (m/s per unit of fuzzy speed). The paper leaves it open; 0.5 m/s puts the
    /// centred-on-track speed (0.9 K) at 0.45 m/s, between the paper's tested 0.25 and 1 m/s.
    pub speed_gain_mps: f64,
    /// Smallest share of eroded track pixels in the frame for `track_found`.
    pub min_track_fraction: f64,
    /// Depth of ground (m, along the robot's x) over which the centre line is fitted for τ_rows
    /// and β_rows, from the nearest visible centre point. The paper does not say which rows it
    /// uses; fitting every visible row lets a bend far ahead tilt the line and pull the robot
    /// off a straight before the bend starts (and turn it the wrong way first). 0.5 m keeps the
    /// fit on the local tangent; `track` and `orchard` justify it (BENCHMARKS.md, co-simulation).
    pub fit_depth_m: f64,
    /// Chroma (max − min of R, G, B, 0-255) from which a pixel's hue counts as colour.
    pub min_chroma: u8,
    /// Smallest share of pixels with at least `min_chroma` for a frame to be looked at: below it
    /// the frame is washed out (blinding light, covered lens, dark) and has no track, whatever
    /// Otsu makes of the noise in its hue. The paper's frames are all well lit; this is ours.
    pub min_chromatic_fraction: f64,
    /// Smallest difference (H codes, 0-255) between the mean filtered H of the two Otsu classes
    /// for a track, and the largest drift of the track class's mean between frames with
    /// `track_polarity = auto`. Default 16 (≈ 23°). The paper's track always stands out; ours.
    pub min_hue_separation: u8,
}

impl Default for VisionConfig {
    fn default() -> Self {
        let sym = fuzzy::RuleTable::symmetric();
        VisionConfig {
            camera: CameraConfig::default(),
            undistort_frame: false,
            mean_window_px: PxSetting::Auto,
            track_polarity: TrackPolarity::Auto,
            otsu_tie: OtsuTieRule::Mean,
            diamond_radius_px: PxSetting::Auto,
            scan_lines: 11,
            track_width_m: 0.35,
            membership_auto: true,
            pc_left: Breakpoints::default(),
            pc_right: Breakpoints::default(),
            rule_table: RuleTableName::Symmetric,
            custom_v: sym.v,
            custom_theta_deg: sym.theta_deg,
            fit_depth_m: 0.5,
            min_chroma: 24,
            min_chromatic_fraction: 0.05,
            min_hue_separation: 16,
            speed_gain_mps: 0.5,
            min_track_fraction: 0.005,
        }
    }
}

impl VisionConfig {
    /// Mean-filter window (odd, px) for a frame of this size.
    pub fn mean_window_for(&self, width_px: u32, height_px: u32) -> u32 {
        match self.mean_window_px {
            PxSetting::Px(v) => v,
            PxSetting::Auto => {
                let w = (9.0 * resolution_scale(width_px, height_px)).round() as u32;
                (w.max(3)) | 1
            }
        }
    }

    /// Diamond radius (px) for a frame of this size.
    pub fn diamond_radius_for(&self, width_px: u32, height_px: u32) -> u32 {
        match self.diamond_radius_px {
            PxSetting::Px(v) => v,
            PxSetting::Auto => (25.0 * resolution_scale(width_px, height_px)).round() as u32,
        }
    }

    /// The rule table selected by `rule_table`.
    pub fn rules(&self) -> fuzzy::RuleTable {
        match self.rule_table {
            RuleTableName::Symmetric => fuzzy::RuleTable::symmetric(),
            RuleTableName::Paper => fuzzy::RuleTable::paper(),
            RuleTableName::Custom => fuzzy::RuleTable {
                v: self.custom_v,
                theta_deg: self.custom_theta_deg,
            },
        }
    }
}

impl Validate for VisionConfig {
    fn validate(&self, prefix: &str) -> Result<(), ConfigError> {
        let f = |name: &str| format!("{prefix}.{name}");
        self.camera
            .model()
            .map_err(|e| ConfigError::invalid(f("camera"), e.to_string()))?;
        if let PxSetting::Px(w) = self.mean_window_px
            && (w % 2 == 0 || w > 255)
        {
            return Err(ConfigError::invalid(
                f("mean_window_px"),
                format!("must be odd and <= 255, got {w}"),
            ));
        }
        if let PxSetting::Px(w) = self.mean_window_px {
            let (cw, ch) = (self.camera.width_px, self.camera.height_px);
            if w > cw.min(ch) {
                return Err(ConfigError::invalid(
                    f("mean_window_px"),
                    format!("must fit in the {cw}x{ch} px camera frame, got {w}"),
                ));
            }
        }
        if let PxSetting::Px(r) = self.diamond_radius_px
            && r > 4096
        {
            return Err(ConfigError::invalid(
                f("diamond_radius_px"),
                format!("must be <= 4096, got {r}"),
            ));
        }
        if self.scan_lines == 0 || self.scan_lines > 1024 {
            return Err(ConfigError::invalid(
                f("scan_lines"),
                format!("must be in [1, 1024], got {}", self.scan_lines),
            ));
        }
        require_positive(&f("track_width_m"), self.track_width_m)?;
        require_positive(&f("speed_gain_mps"), self.speed_gain_mps)?;
        require_positive(&f("fit_depth_m"), self.fit_depth_m)?;
        crate::config::require_in_range(
            &f("min_chromatic_fraction"),
            self.min_chromatic_fraction,
            0.0,
            1.0,
        )?;
        crate::config::require_in_range(
            &f("min_track_fraction"),
            self.min_track_fraction,
            0.0,
            1.0,
        )?;
        self.pc_left.validate(&f("pc_left"))?;
        self.pc_right.validate(&f("pc_right"))?;
        for (name, t) in [
            ("custom_v", &self.custom_v),
            ("custom_theta_deg", &self.custom_theta_deg),
        ] {
            if t.iter().flatten().any(|x| !x.is_finite()) {
                return Err(ConfigError::invalid(f(name), "values must be finite"));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Config;

    #[test]
    fn auto_sizes_scale_with_the_frame() {
        let c = VisionConfig::default();
        assert_eq!(c.diamond_radius_for(1600, 1300), 25);
        assert_eq!(c.diamond_radius_for(800, 650), 13); // 12.5 rounds away from zero
        assert_eq!(c.diamond_radius_for(640, 480), 10);
        assert_eq!(c.mean_window_for(1600, 1300), 9);
        assert_eq!(c.mean_window_for(640, 480), 3);
        assert_eq!(c.mean_window_for(1, 1), 3);
        let set = Config::default()
            .with_overrides(&["vision.diamond_radius_px=25", "vision.mean_window_px=5"])
            .unwrap();
        assert_eq!(set.vision.diamond_radius_for(640, 480), 25);
        assert_eq!(set.vision.mean_window_for(640, 480), 5);
    }

    #[test]
    fn config_round_trips_and_names_bad_fields() {
        let c = Config::default();
        let back = Config::from_toml_str(&c.to_toml_string()).unwrap();
        assert_eq!(back, c);
        let e = Config::default()
            .with_overrides(&["vision.mean_window_px=4"])
            .unwrap_err();
        assert!(e.to_string().contains("vision.mean_window_px"), "{e}");
        let e = Config::default()
            .with_overrides(&["vision.diamond_radius_px=big"])
            .unwrap_err();
        assert!(e.to_string().contains("auto"), "{e}");
        let e = Config::default()
            .with_overrides(&["vision.camera.fx_px=-1"])
            .unwrap_err();
        assert!(e.to_string().contains("vision.camera"), "{e}");
    }
}
