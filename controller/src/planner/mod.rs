//! VFH+-style avoidance planner: polar histogram, H(i) of Eq. (12), passable intervals, paper §3.3.1.
//!
//! [`histogram`] inflates each danger circle by half the robot width plus a safety margin and
//! measures, per sector, the clearance `l(i)` to it; Eq. (12) marks a sector blocked when that
//! clearance is within the stop distance T. [`direction`] finds passable intervals, picks the
//! direction with the VFH+ cost under the ±30° dynamic constraint, and sets the speed.

pub mod direction;
pub mod histogram;

pub use direction::{PassableInterval, Plan, Planner};
pub use histogram::{InflatedObstacle, PolarHistogram, Sector};

use crate::config::{
    ConfigError, Validate, require_in_range, require_non_negative, require_positive,
};
use serde::{Deserialize, Serialize};

/// Parameters of the avoidance planner.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerConfig {
    /// T of Eq. (12) (m): a sector whose inflated obstacle is this close is impassable, and the
    /// speed law reaches 0 here. Default 0.20, the paper's 20 cm. It is a *stop distance*: with
    /// obstacles already inflated by half the robot width and the margin, 20 cm is the room left
    /// to brake, not how far ahead the robot looks (that is `lookahead_m`).
    pub threshold_m: f64,
    /// Width of a histogram sector (deg); must divide 360. Default 5 (the paper's Fig. 6b bins
    /// look about this wide; VFH+ used 5°).
    pub sector_deg: f64,
    /// Safety margin added to half the robot width when inflating danger circles (m). Default
    /// 0.10: the paper inflates by half the width only; 10 cm covers the 30 cm robot's corners
    /// swinging during a turn and a LiDAR noise of a few cm.
    pub safety_margin_m: f64,
    /// Look-ahead of the avoidance (m): a sector with an inflated obstacle within this distance is
    /// avoided when any better sector exists. Default 1.5 (the paper does not say; 1.5 s at 1 m/s,
    /// and the 20 cm tubes of §5.2 stand about a metre apart, so a shorter horizon reacts late).
    pub lookahead_m: f64,
    /// VFH+ weight μ1 of the angle to the target direction. Default 5 (paper, VFH+).
    pub mu_target: f64,
    /// VFH+ weight μ2 of the angle to the current heading. Default 2.
    pub mu_current: f64,
    /// VFH+ weight μ3 of the angle to the previously chosen direction. Default 2.
    pub mu_previous: f64,
    /// Dynamic-constraint angle (deg): directions farther than this from the current heading are
    /// only taken by turning on the spot. Default 30 (paper §3.3.1).
    pub dynamic_constraint_deg: f64,
    /// Obstacle clearance (m) from which the speed starts falling linearly, reaching 0 at
    /// `threshold_m`. Default 1.0 (the paper gives no speed law).
    pub slow_distance_m: f64,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        PlannerConfig {
            threshold_m: 0.20,
            sector_deg: 5.0,
            safety_margin_m: 0.10,
            lookahead_m: 1.5,
            mu_target: 5.0,
            mu_current: 2.0,
            mu_previous: 2.0,
            dynamic_constraint_deg: 30.0,
            slow_distance_m: 1.0,
        }
    }
}

impl PlannerConfig {
    /// Number of sectors in 360°.
    pub fn sector_count(&self) -> usize {
        (360.0 / self.sector_deg).round() as usize
    }
}

impl Validate for PlannerConfig {
    fn validate(&self, prefix: &str) -> Result<(), ConfigError> {
        let f = |name: &str| format!("{prefix}.{name}");
        require_positive(&f("threshold_m"), self.threshold_m)?;
        require_in_range(&f("sector_deg"), self.sector_deg, 0.5, 45.0)?;
        let n = 360.0 / self.sector_deg;
        if (n - n.round()).abs() > 1e-9 {
            return Err(ConfigError::invalid(
                f("sector_deg"),
                format!("must divide 360, got {}", self.sector_deg),
            ));
        }
        require_non_negative(&f("safety_margin_m"), self.safety_margin_m)?;
        require_positive(&f("lookahead_m"), self.lookahead_m)?;
        if self.lookahead_m < self.threshold_m {
            return Err(ConfigError::invalid(
                f("lookahead_m"),
                format!(
                    "must be >= planner.threshold_m ({}), got {}",
                    self.threshold_m, self.lookahead_m
                ),
            ));
        }
        require_non_negative(&f("mu_target"), self.mu_target)?;
        require_non_negative(&f("mu_current"), self.mu_current)?;
        require_non_negative(&f("mu_previous"), self.mu_previous)?;
        require_in_range(
            &f("dynamic_constraint_deg"),
            self.dynamic_constraint_deg,
            0.0,
            180.0,
        )?;
        if !(self.slow_distance_m.is_finite() && self.slow_distance_m > self.threshold_m) {
            return Err(ConfigError::invalid(
                f("slow_distance_m"),
                format!(
                    "must be > planner.threshold_m ({}), got {}",
                    self.threshold_m, self.slow_distance_m
                ),
            ));
        }
        Ok(())
    }
}
