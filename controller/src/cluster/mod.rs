//! Density-peak clustering of obstacle points (Eq. 9-11), paper §3.1.
//!
//! [`dpc::DensityPeaks`] is the fast exact implementation (grid search, no all-pairs matrix);
//! [`reference::dpc_brute_force`] is the O(n²) definition it must equal, used by tests and
//! benchmarks as the oracle.

pub mod dpc;
pub mod grid;
pub mod reference;

pub use dpc::{DensityPeaks, DpcResult};

use crate::config::{ConfigError, Validate, require_in_range, require_positive};
use serde::{Deserialize, Serialize};

/// Parameters of density-peak clustering.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ClusterConfig {
    /// Quantile of all pairwise distances taken as the cut-off distance d_c (Eq. 9-10). Default
    /// 0.02: the paper's "two percent of the total".
    pub dc_quantile: f64,
    /// Smallest local density ρ (Eq. 9) of a cluster centre. Default 0 (the paper sets no density
    /// floor): an isolated stray point then becomes its own one-point centre and is dropped by
    /// `min_points`, instead of joining, and inflating, the nearest real obstacle.
    pub rho_min: u32,
    /// Smallest δ (Eq. 11) of a cluster centre (m). Default 0.30: larger than the 20 cm tubes of
    /// §5.2, so one tube never splits; obstacles closer than this merge, which costs nothing since
    /// the 0.45 m wide robot cannot pass between them anyway.
    pub delta_min_m: f64,
    /// Clusters with fewer points are noise. Default 5 (a 20 cm tube at 3 m still returns ~30
    /// beams of an RPLIDAR S2; fewer points are spray or stray returns).
    pub min_points: usize,
    /// Only returns no farther than this from the LiDAR are clustered (m). Default 3.0: the paper
    /// does not state a region of interest; 3 m is 3 s of travel at the paper's fastest 1 m/s and
    /// keeps the row of trees of a 6.5 m wide orchard alley out.
    pub roi_radius_m: f64,
}

impl Default for ClusterConfig {
    fn default() -> Self {
        ClusterConfig {
            dc_quantile: 0.02,
            rho_min: 0,
            delta_min_m: 0.30,
            min_points: 5,
            roi_radius_m: 3.0,
        }
    }
}

impl Validate for ClusterConfig {
    fn validate(&self, prefix: &str) -> Result<(), ConfigError> {
        if !(self.dc_quantile.is_finite() && self.dc_quantile > 0.0 && self.dc_quantile < 1.0) {
            return Err(ConfigError::invalid(
                format!("{prefix}.dc_quantile"),
                format!("must be in (0, 1), got {}", self.dc_quantile),
            ));
        }
        require_in_range(
            &format!("{prefix}.delta_min_m"),
            self.delta_min_m,
            0.0,
            100.0,
        )?;
        if self.min_points == 0 {
            return Err(ConfigError::invalid(
                format!("{prefix}.min_points"),
                "must be >= 1, got 0",
            ));
        }
        require_positive(&format!("{prefix}.roi_radius_m"), self.roi_radius_m)?;
        Ok(())
    }
}
