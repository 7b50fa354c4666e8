//! LiDAR frames and calibration (Eq. 1-4) and the improved median filter (Eq. 5), paper §2.1.

pub mod scan;

pub use scan::{Scan, ScanView};

use crate::config::{ConfigError, Validate};
use serde::{Deserialize, Serialize};

/// LiDAR parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct LidarConfig {}

impl Validate for LidarConfig {
    fn validate(&self, _prefix: &str) -> Result<(), ConfigError> {
        Ok(())
    }
}
