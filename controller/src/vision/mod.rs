//! Camera model (§2.2) and the guide-track vision pipeline with its fuzzy controller (§4).

pub mod camera;
pub mod frame;

pub use camera::{CameraConfig, CameraError, CameraModel};

pub use frame::{FrameError, FrameView, PixelFormat};

use crate::config::{ConfigError, Validate};
use serde::{Deserialize, Serialize};

/// Vision parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct VisionConfig {}

impl Validate for VisionConfig {
    fn validate(&self, _prefix: &str) -> Result<(), ConfigError> {
        Ok(())
    }
}
