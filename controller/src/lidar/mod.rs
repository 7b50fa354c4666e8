//! LiDAR frames and calibration (Eq. 1-4) and the improved median filter (Eq. 5), paper §2.1.
//!
//! [`frames`] converts a beam (range, angle) to the LiDAR frame (Eq. 2), the robot frame (Eq. 3)
//! and the world frame (Eq. 1, 4); [`calibration`] estimates the LiDAR pose on the robot from
//! observed targets (Eq. 4, M-estimator); [`median`] is the spatial improved median filter
//! (Eq. 5). [`synthetic`] ray-casts circles analytically to make test and benchmark scans.

pub mod calibration;
pub mod frames;
pub mod median;
pub mod scan;
pub mod synthetic;

pub use scan::{Scan, ScanView};

use crate::config::{ConfigError, Validate, require_in_range};
use serde::{Deserialize, Serialize};

/// LiDAR parameters: its pose on the robot (Eq. 3) and the median filter window (Eq. 5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LidarConfig {
    /// LiDAR origin along the robot's x axis (forward), metres. Default 0: the paper gives no
    /// mounting offset; calibrate it with `agrinav calibrate-lidar`.
    pub pose_x_m: f64,
    /// LiDAR origin along the robot's y axis (left), metres. Default 0.
    pub pose_y_m: f64,
    /// Angle φ from the robot's x axis to the LiDAR's x axis (rad, CCW), Eq. (3). Default 0.
    pub pose_yaw_rad: f64,
    /// Half-window `s` of the improved median filter, Eq. (5): the window holds `2s+1` beams.
    /// 0 disables the filter. Default 2 (the paper does not state `s`; 5 beams span 0.56° on an
    /// RPLIDAR S2 at 3200 beams/turn, well below the ~3° a 20 cm tube subtends at 4 m).
    pub median_half_window: usize,
}

impl Default for LidarConfig {
    fn default() -> Self {
        LidarConfig {
            pose_x_m: 0.0,
            pose_y_m: 0.0,
            pose_yaw_rad: 0.0,
            median_half_window: 2,
        }
    }
}

impl LidarConfig {
    /// The LiDAR pose on the robot as an isometry (robot <- LiDAR), Eq. (3).
    pub fn mount(&self) -> crate::math::Isometry2 {
        frames::pose_isometry(self.pose_x_m, self.pose_y_m, self.pose_yaw_rad)
    }
}

impl Validate for LidarConfig {
    fn validate(&self, prefix: &str) -> Result<(), ConfigError> {
        require_in_range(&format!("{prefix}.pose_x_m"), self.pose_x_m, -10.0, 10.0)?;
        require_in_range(&format!("{prefix}.pose_y_m"), self.pose_y_m, -10.0, 10.0)?;
        require_in_range(
            &format!("{prefix}.pose_yaw_rad"),
            self.pose_yaw_rad,
            -std::f64::consts::TAU,
            std::f64::consts::TAU,
        )?;
        if self.median_half_window > 64 {
            return Err(ConfigError::invalid(
                format!("{prefix}.median_half_window"),
                format!("must be <= 64, got {}", self.median_half_window),
            ));
        }
        Ok(())
    }
}
