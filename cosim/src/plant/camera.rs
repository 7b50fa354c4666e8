//! Camera sensor settings and (once the controller's camera model lands) the renderer.

use serde::{Deserialize, Serialize};

/// Camera settings (a scenario's `[camera]` table). Intrinsics and distortion are the paper's
/// (Eq. 6–8) scaled to `width_px` × `height_px`; the mount is ours (the paper does not give it).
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
    /// Camera position forward of the axle centre (m).
    pub mount_x_m: f64,
    /// Camera height above the ground (m).
    pub height_m: f64,
    /// Downward pitch of the optical axis (degrees, 0 = horizontal).
    pub pitch_deg: f64,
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
            mount_x_m: 0.15,
            height_m: 0.55,
            pitch_deg: 40.0,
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
        if !(self.height_m.is_finite() && self.height_m > 0.0) {
            return bad(
                "height_m",
                format!("must be finite and > 0, got {}", self.height_m),
            );
        }
        if !(self.pitch_deg.is_finite() && self.pitch_deg > 0.0 && self.pitch_deg < 90.0) {
            return bad(
                "pitch_deg",
                format!("must be in (0, 90), got {}", self.pitch_deg),
            );
        }
        if !self.mount_x_m.is_finite() {
            return bad("mount_x_m", "must be finite".into());
        }
        if !(self.noise_sigma.is_finite() && self.noise_sigma >= 0.0) {
            return bad(
                "noise_sigma",
                format!("must be finite and >= 0, got {}", self.noise_sigma),
            );
        }
        Ok(())
    }
}
