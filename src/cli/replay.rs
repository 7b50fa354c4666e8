//! `agrinav replay FILE.mcap`: feeds a recorded run's inputs through the controller (in order,
//! as fast as possible) and reports every output that differs from the recorded one.

use super::common::ConfigArgs;
use agrinav_bridge::record::RecorderOptions;
use agrinav_bridge::record::run::{self, RunRecorder, SharedRecorder};
use agrinav_controller::Config;
use agrinav_controller::step::Controller;
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// `--record FILE.mcap` of the node subcommands: a shared recorder with the config written.
pub fn start_recording(path: Option<&Path>, cfg: &Config) -> Result<Option<SharedRecorder>> {
    let Some(path) = path else { return Ok(None) };
    let mut r = RunRecorder::create(path, RecorderOptions::default())
        .with_context(|| format!("recording to {}", path.display()))?;
    r.config(cfg)?;
    Ok(Some(SharedRecorder::new(r)))
}

/// Closes what [`start_recording`] opened and says how many steps it holds.
pub fn finish_recording(rec: Option<SharedRecorder>, path: Option<&Path>) -> Result<()> {
    if let (Some(r), Some(path)) = (rec, path) {
        let steps = r
            .finish()
            .with_context(|| format!("recording to {}", path.display()))?;
        eprintln!("agrinav: recorded {steps} steps to {}", path.display());
    }
    Ok(())
}

/// Arguments of `agrinav replay`.
#[derive(clap::Args)]
pub struct ReplayArgs {
    /// A run recorded with `--record` (MCAP; topics /agrinav/step and /agrinav/outputs_canonical).
    file: PathBuf,
    #[command(flatten)]
    cfg: ConfigArgs,
    /// Write the replayed run (same inputs, replayed outputs) to this MCAP file.
    #[arg(long)]
    out: Option<PathBuf>,
    /// How many differing steps to print in full.
    #[arg(long, default_value_t = 5)]
    show: usize,
}

/// Runs `agrinav replay`. Exit status 0: no difference; 1: outputs differ.
pub fn run(a: ReplayArgs) -> Result<std::process::ExitCode> {
    let bytes = std::fs::read(&a.file).with_context(|| format!("reading {}", a.file.display()))?;
    let recorded = run::read_run(&bytes);
    // The recorded configuration unless `--config` names another (`--set` applies to either).
    let cfg = match (&a.cfg.config, &recorded.config_toml) {
        (None, Some(text)) => Config::from_toml_str(text)
            .context("the configuration recorded on /agrinav/config")?
            .with_overrides(&a.cfg.set)?,
        _ => a.cfg.load()?,
    };
    let mut writer = match &a.out {
        Some(p) => {
            let mut w = RunRecorder::create(p, RecorderOptions::default())?;
            w.config(&cfg)?;
            Some(w)
        }
        None => None,
    };
    let mut controller = Controller::new(cfg)?;
    let mut write_err = None;
    let t0 = std::time::Instant::now();
    let report = run::replay(&recorded, &mut controller, |step, out| {
        if let Some(w) = writer.as_mut()
            && write_err.is_none()
            && let Err(e) = w.step(step, out)
        {
            write_err = Some(e);
        }
    });
    let wall_s = t0.elapsed().as_secs_f64();
    if let Some(e) = write_err {
        return Err(e).context("writing the replayed run");
    }
    if let Some(w) = writer {
        w.finish().context("finishing the replayed run")?;
    }
    let sim_s = match (recorded.steps.first(), recorded.steps.last()) {
        (Some(f), Some(l)) => (l.step.time_us - f.step.time_us) as f64 / 1e6,
        _ => 0.0,
    };
    println!(
        "replayed {} steps ({:.3} s of recorded time in {:.3} s), compared {}, {} differ",
        report.steps,
        sim_s,
        wall_s,
        report.compared,
        report.differences.len()
    );
    for d in report.differences.iter().take(a.show) {
        println!(
            "step {} (t = {} us):\n  recorded: {}\n  replayed: {}",
            d.index,
            d.time_us,
            d.recorded.trim_end(),
            d.replayed.trim_end()
        );
    }
    if let Some(damage) = &recorded.damage {
        println!(
            "file damaged: {damage}; the readable prefix ({} steps) was replayed",
            report.steps
        );
    }
    Ok(if report.differences.is_empty() {
        std::process::ExitCode::SUCCESS
    } else {
        std::process::ExitCode::from(1)
    })
}
