//! Helpers every subcommand shares: loading a config file with `--set` overrides.

use agrinav_controller::Config;
use anyhow::{Context, Result};
use std::path::Path;

/// Loads `--config FILE` (or the defaults) and applies `--set key=value` overrides.
pub fn load_config(path: Option<&Path>, overrides: &[String]) -> Result<Config> {
    let base = match path {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("reading config {}", p.display()))?;
            Config::from_toml_str(&text).with_context(|| format!("in config {}", p.display()))?
        }
        None => Config::default(),
    };
    Ok(base.with_overrides(overrides)?)
}

/// `--config FILE` and `--set KEY=VALUE` for subcommands that run the controller.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct ConfigArgs {
    /// Controller configuration (TOML); the built-in defaults otherwise.
    #[arg(long)]
    pub config: Option<std::path::PathBuf>,
    /// Override a configuration key (repeatable), e.g. `--set safety.scan_timeout_s=1`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

impl ConfigArgs {
    /// Loads the configuration these arguments name.
    pub fn load(&self) -> Result<Config> {
        load_config(self.config.as_deref(), &self.set)
    }
}
