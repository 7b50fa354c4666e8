//! The controller's one configuration document (TOML, serde).
//!
//! Every parameter has the paper's value as its default; each section lives next to the
//! algorithm it configures (`lidar::LidarConfig`, `cluster::ClusterConfig`, ...) and this module
//! only composes them, parses, applies `key=value` overrides and validates. Unknown keys are
//! rejected with their name; out-of-range values name the field.

use serde::{Deserialize, Serialize};

/// A configuration that could not be parsed or is out of range. The message names the field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// The TOML text did not parse or did not match the schema (unknown key, wrong type).
    #[error("config: {0}")]
    Parse(String),
    /// A value is outside its allowed range.
    #[error("config: `{field}` {reason}")]
    Invalid {
        /// Dotted path of the offending field, e.g. `cluster.dc_quantile`.
        field: String,
        /// What is wrong with it, e.g. "must be in (0, 1), got 1.5".
        reason: String,
    },
    /// A `--set key=value` override was malformed or named no known key.
    #[error("config override `{0}`: {1}")]
    Override(String, String),
}

impl ConfigError {
    /// Shorthand for [`ConfigError::Invalid`].
    pub fn invalid(field: impl Into<String>, reason: impl Into<String>) -> Self {
        ConfigError::Invalid {
            field: field.into(),
            reason: reason.into(),
        }
    }
}

/// Checks a value against its allowed range; implemented by every config section.
pub trait Validate {
    /// Returns the first out-of-range field, named by its dotted path below `prefix`.
    fn validate(&self, prefix: &str) -> Result<(), ConfigError>;
}

/// Requires `value` to be finite and > 0.
pub fn require_positive(field: &str, value: f64) -> Result<(), ConfigError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::invalid(
            field,
            format!("must be finite and > 0, got {value}"),
        ))
    }
}

/// Requires `value` to be finite and >= 0.
pub fn require_non_negative(field: &str, value: f64) -> Result<(), ConfigError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ConfigError::invalid(
            field,
            format!("must be finite and >= 0, got {value}"),
        ))
    }
}

/// Requires `lo <= value <= hi` (and finite).
pub fn require_in_range(field: &str, value: f64, lo: f64, hi: f64) -> Result<(), ConfigError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(ConfigError::invalid(
            field,
            format!("must be in [{lo}, {hi}], got {value}"),
        ))
    }
}

/// The whole controller configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// LiDAR frames, calibration pose and the improved median filter (§2.1).
    pub lidar: crate::lidar::LidarConfig,
    /// Density-peak clustering of obstacle points (§3.1).
    pub cluster: crate::cluster::ClusterConfig,
    /// VFH+-style avoidance planner (§3.3.1).
    pub planner: crate::planner::PlannerConfig,
    /// Robot geometry, heading law and drive (§3.3.2, Table 4).
    pub control: crate::control::ControlConfig,
    /// Camera model and track vision pipeline (§2.2, §4).
    pub vision: crate::vision::VisionConfig,
    /// Mode arbiter: when LiDAR avoidance takes over and hands back to the track (§3.3.2).
    pub arbiter: crate::control::arbiter::ArbiterConfig,
    /// Safety layer: stop distance, sensor timeouts, speed/acceleration/yaw-rate limits.
    pub safety: crate::control::safety::SafetyConfig,
    /// Step period.
    pub step: crate::step::StepConfig,
}

impl Config {
    /// Parses a TOML document (missing keys take defaults) and validates it.
    pub fn from_toml_str(text: &str) -> Result<Config, ConfigError> {
        let cfg: Config = toml::from_str(text).map_err(|e| ConfigError::Parse(e.to_string()))?;
        cfg.validate("")?;
        Ok(cfg)
    }

    /// The configuration as a TOML document.
    pub fn to_toml_string(&self) -> String {
        toml::to_string_pretty(self).expect("Config always serialises to TOML")
    }

    /// Applies `key=value` overrides (dotted keys, TOML values; a bare word is taken as a string),
    /// then validates. Unknown keys are rejected with their name.
    pub fn with_overrides<S: AsRef<str>>(&self, overrides: &[S]) -> Result<Config, ConfigError> {
        let mut doc = toml::Table::try_from(self).map_err(|e| ConfigError::Parse(e.to_string()))?;
        for ov in overrides {
            let ov = ov.as_ref();
            let (key, raw) = ov
                .split_once('=')
                .ok_or_else(|| ConfigError::Override(ov.into(), "expected key=value".into()))?;
            let key = key.trim();
            let raw = raw.trim();
            let value: toml::Value = toml::from_str::<toml::Table>(&format!("v = {raw}"))
                .ok()
                .and_then(|mut t| t.remove("v"))
                .unwrap_or_else(|| toml::Value::String(raw.to_string()));
            let mut table = &mut doc;
            let parts: Vec<&str> = key.split('.').collect();
            for (i, part) in parts.iter().enumerate() {
                if i + 1 == parts.len() {
                    if !table.contains_key(*part) {
                        return Err(ConfigError::Override(
                            ov.into(),
                            format!("unknown key `{key}`"),
                        ));
                    }
                    table.insert((*part).to_string(), value.clone());
                } else {
                    table = match table.get_mut(*part) {
                        Some(toml::Value::Table(t)) => t,
                        _ => {
                            return Err(ConfigError::Override(
                                ov.into(),
                                format!("unknown key `{key}`"),
                            ));
                        }
                    };
                }
            }
        }
        let text = toml::to_string(&doc).map_err(|e| ConfigError::Parse(e.to_string()))?;
        Config::from_toml_str(&text)
    }
}

impl Validate for Config {
    fn validate(&self, _prefix: &str) -> Result<(), ConfigError> {
        self.lidar.validate("lidar")?;
        self.cluster.validate("cluster")?;
        self.planner.validate("planner")?;
        self.control.validate("control")?;
        self.vision.validate("vision")?;
        self.arbiter.validate("arbiter")?;
        self.safety.validate("safety")?;
        self.step.validate("step")?;
        Ok(())
    }
}
