//! `agrinav step`: replay a step recording through `Controller::step` and print one canonical
//! output line per step (every float as the hex of its bits). The C example and the Python
//! ctypes test print the same lines through the C ABI, so the paths can be compared exactly.

use super::common::load_config;
use agrinav_controller::step::{Controller, Outputs, recording};
use anyhow::{Context, Result};
use std::io::Write;
use std::path::PathBuf;

/// Arguments of `agrinav step`.
#[derive(clap::Args)]
pub struct StepArgs {
    /// Step recording (format of `agrinav_controller::step::recording`).
    recording: PathBuf,
    /// Controller configuration (TOML); defaults when absent.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Override a config key, e.g. `--set safety.max_speed_mps=0.3` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
}

/// Runs `agrinav step`.
pub fn run(a: StepArgs) -> Result<std::process::ExitCode> {
    let cfg = load_config(a.config.as_deref(), &a.set)?;
    let bytes = std::fs::read(&a.recording)
        .with_context(|| format!("reading {}", a.recording.display()))?;
    let steps =
        recording::decode(&bytes).with_context(|| format!("in {}", a.recording.display()))?;
    let mut ctrl = Controller::new(cfg)?;
    let mut out = Outputs::default();
    let mut text = String::new();
    for st in &steps {
        ctrl.step_into(&st.inputs(), &mut out);
        out.write_canonical_line(&mut text);
    }
    std::io::stdout().lock().write_all(text.as_bytes())?;
    Ok(std::process::ExitCode::SUCCESS)
}
