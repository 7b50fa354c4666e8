//! Density-peak clustering of obstacle points (Eq. 9-11), paper §3.1.

use crate::config::{ConfigError, Validate};
use serde::{Deserialize, Serialize};

/// Parameters of this stage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct ClusterConfig {}

impl Validate for ClusterConfig {
    fn validate(&self, _prefix: &str) -> Result<(), ConfigError> {
        Ok(())
    }
}
