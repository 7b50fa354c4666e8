//! `agrinav config`: print the default configuration or check a file.

use super::common::load_config;
use anyhow::Result;
use std::path::PathBuf;

/// Arguments of `agrinav config`.
#[derive(clap::Args)]
pub struct ConfigArgs {
    /// Print the default configuration (every key, paper defaults) as TOML.
    #[arg(long)]
    print_default: bool,
    /// Check this configuration file and print it with defaults filled in.
    #[arg(long)]
    check: Option<PathBuf>,
    /// Override a key, e.g. `--set cluster.dc_quantile=0.03` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
}

/// Runs `agrinav config`.
pub fn run(a: ConfigArgs) -> Result<std::process::ExitCode> {
    if !a.print_default && a.check.is_none() && a.set.is_empty() {
        anyhow::bail!("nothing to do: pass --print-default or --check FILE");
    }
    let cfg = load_config(a.check.as_deref(), &a.set)?;
    print!("{}", cfg.to_toml_string());
    Ok(std::process::ExitCode::SUCCESS)
}
