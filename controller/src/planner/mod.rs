//! VFH+-style avoidance planner: polar histogram, H(i) of Eq. (12), passable intervals, paper §3.3.1.

use crate::config::{ConfigError, Validate};
use serde::{Deserialize, Serialize};

/// Parameters of this stage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerConfig {}

impl Validate for PlannerConfig {
    fn validate(&self, _prefix: &str) -> Result<(), ConfigError> {
        Ok(())
    }
}
