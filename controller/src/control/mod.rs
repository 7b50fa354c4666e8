//! Robot geometry, heading law (Eq. 13-18), differential drive, paper §3.3.2.

pub mod arbiter;
pub mod safety;

use crate::config::{ConfigError, Validate};
use serde::{Deserialize, Serialize};

/// Parameters of this stage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct ControlConfig {}

impl Validate for ControlConfig {
    fn validate(&self, _prefix: &str) -> Result<(), ConfigError> {
        Ok(())
    }
}
