//! Robot geometry, heading law (Eq. 13-18), differential drive, paper §3.3.2.

pub mod arbiter;
pub mod drive;
pub mod heading;
pub mod safety;

pub use drive::{WheelSpeeds, wheel_speeds};

use crate::config::{ConfigError, Validate, require_positive};
use serde::{Deserialize, Serialize};

/// Robot geometry and control parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControlConfig {
    /// Robot length (m). Default 0.30 (paper Table 4).
    pub robot_length_m: f64,
    /// Robot width (m); the planner inflates obstacles by half of it. Default 0.45 (Table 4).
    pub robot_width_m: f64,
    /// Drive wheel radius (m). Default 0.10 (the paper gives none; with it the paper's average 20
    /// r/min is 20·2π·0.10/60 = 0.209 m/s, the speed class of §5.2's slowest run, 0.25 m/s).
    pub wheel_radius_m: f64,
    /// Distance between the drive wheels' contact points (m). Default 0.40 (inside the 0.45 m
    /// body width; the paper gives none).
    pub track_m: f64,
    /// Look-ahead l_AC of the heading law, Eq. (16)-(18) (m): the distance of the navigation
    /// point C. Default 0.50 (the paper gives none; about 1.7 robot lengths; on `track` 0.5 m
    /// gives ±4 cm, 0.8 m ±5 cm, 1.2 m ±14 cm). When the camera does not see that close, C is
    /// extrapolated along the near track (`vision::track_geometry::navigation_point`).
    pub lookahead_m: f64,
    /// Cruise speed (m/s), the planner's speed before it slows for obstacles. Default 0.21: the
    /// paper's average wheel speed of 20 r/min on 0.10 m wheels.
    pub cruise_speed_mps: f64,
    /// Hard limit on |v| (m/s). Default 1.0, the fastest run of §5.2.
    pub max_speed_mps: f64,
    /// Hard limit on |ω| (rad/s). Default 1.5 (wheel speeds stay under ±0.3 m/s on the 0.40 m
    /// track when turning on the spot).
    pub max_yaw_rate_rps: f64,
}

impl Default for ControlConfig {
    fn default() -> Self {
        ControlConfig {
            robot_length_m: 0.30,
            robot_width_m: 0.45,
            wheel_radius_m: 0.10,
            track_m: 0.40,
            lookahead_m: 0.50,
            cruise_speed_mps: 0.21,
            max_speed_mps: 1.0,
            max_yaw_rate_rps: 1.5,
        }
    }
}

impl Validate for ControlConfig {
    fn validate(&self, prefix: &str) -> Result<(), ConfigError> {
        let f = |name: &str| format!("{prefix}.{name}");
        require_positive(&f("robot_length_m"), self.robot_length_m)?;
        require_positive(&f("robot_width_m"), self.robot_width_m)?;
        require_positive(&f("wheel_radius_m"), self.wheel_radius_m)?;
        require_positive(&f("track_m"), self.track_m)?;
        require_positive(&f("lookahead_m"), self.lookahead_m)?;
        require_positive(&f("max_speed_mps"), self.max_speed_mps)?;
        require_positive(&f("max_yaw_rate_rps"), self.max_yaw_rate_rps)?;
        if !(self.cruise_speed_mps.is_finite()
            && self.cruise_speed_mps >= 0.0
            && self.cruise_speed_mps <= self.max_speed_mps)
        {
            return Err(ConfigError::invalid(
                f("cruise_speed_mps"),
                format!(
                    "must be in [0, control.max_speed_mps = {}], got {}",
                    self.max_speed_mps, self.cruise_speed_mps
                ),
            ));
        }
        Ok(())
    }
}
