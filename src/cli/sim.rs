//! `agrinav sim`: runs scenarios in co-simulation (plant + sensors + the controller's step),
//! prints our results beside the paper's, and writes plots (SVG + PNG), a CSV of every step and
//! a JSON summary. Exit status 1 when any run fails its criteria (a collision, not reaching the
//! goal, or a bound of the scenario's `[criteria]`), so CI can gate on it.

use agrinav_cosim::report;
use agrinav_cosim::scenario::{BUILTIN, PAPER_EXPERIMENTS, Scenario};
use agrinav_cosim::sim;
use anyhow::{Context, Result, bail};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};

/// Arguments of `agrinav sim`.
#[derive(clap::Args)]
pub struct SimArgs {
    /// Built-in scenario names (`track`, `six-obstacles`, `orchard`) or scenario files (TOML).
    /// None: the paper's two experiments (`track`, `six-obstacles`).
    scenarios: Vec<String>,
    /// Directory for the CSV, plots and summary.json.
    #[arg(long, default_value = "sim-out")]
    out: PathBuf,
    /// Print the JSON summary on stdout (the table goes to stderr).
    #[arg(long)]
    json: bool,
    /// Noise seed for every run (overrides each scenario's `seed`).
    #[arg(long)]
    seed: Option<u64>,
    /// Override a scenario key in every scenario, e.g. `--set duration_s=10`,
    /// `--set camera.enabled=false`, `--set controller.arbiter.avoid_distance_m=1.0` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Run only these speeds (m/s) instead of the scenario's `speeds_mps` (repeatable).
    #[arg(long = "speed", value_name = "M_PER_S")]
    speeds: Vec<f64>,
    /// Skip the SVG/PNG plots.
    #[arg(long)]
    no_plots: bool,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
    /// List the built-in scenarios and exit.
    #[arg(long)]
    list: bool,
    /// Print a built-in scenario's TOML (a start for your own) and exit.
    #[arg(long, value_name = "NAME")]
    print: Option<String>,
    /// Run each scenario as two FMUs wired by agrinav's FMI master: the plant FMU and the
    /// controller FMU (FMI 2 by default, `--fmu 3` for FMI 3), packaged into `<out>/fmu/`.
    /// Results are the same as the direct path's.
    #[arg(long, value_name = "FMI", num_args = 0..=1, default_missing_value = "2",
          value_parser = clap::value_parser!(u8).range(2..=3))]
    fmu: Option<u8>,
}

/// Runs one scenario at one speed, directly or as two FMUs packaged into `out/fmu`.
fn run_one(
    sc: &Scenario,
    speed: f64,
    fmi: Option<u8>,
    out: &Path,
    progress: impl FnMut(f64),
) -> Result<sim::RunOutput> {
    let Some(fmi) = fmi else {
        return Ok(sim::run(sc, speed, sc.seed, progress)?);
    };
    use super::fmu::{FmuKind, write_fmu};
    use agrinav_cosim::fmu::{controller::MAX_OBSTACLES, ports::FmiVersion};
    use agrinav_cosim::master::run_sim;
    let version = if fmi == 3 {
        FmiVersion::Fmi3
    } else {
        FmiVersion::Fmi2
    };
    let beams = sc.lidar.beams_per_turn as usize;
    let dir = out.join("fmu");
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let plant = dir.join(format!("agrinav_plant_fmi{fmi}_b{beams}.fmu"));
    let controller = dir.join(format!("agrinav_fmi{fmi}_b{beams}.fmu"));
    write_fmu(FmuKind::Plant, version, beams, 0, &plant, None)?;
    // Every obstacle the controller reports reaches the record (the danger circles).
    write_fmu(
        FmuKind::Controller,
        version,
        beams,
        MAX_OBSTACLES,
        &controller,
        None,
    )?;
    // The system as a file next to the FMUs, for `agrinav fmu run` or another master.
    let mut system = run_sim::two_fmu_system(sc, speed, sc.seed, &plant, &controller)?;
    for f in &mut system.fmu {
        f.path = f.path.file_name().map(PathBuf::from).unwrap_or_default();
    }
    let sys_path = dir.join(format!("{}_{speed:.2}mps.system.toml", sc.name));
    write(&sys_path, toml::to_string(&system)?.as_bytes())?;
    Ok(run_sim::run_fmus(
        sc,
        speed,
        sc.seed,
        &plant,
        &controller,
        progress,
    )?)
}

fn load(arg: &str, overrides: &[String]) -> Result<Scenario> {
    if BUILTIN.iter().any(|(n, _)| *n == arg) {
        return Ok(Scenario::builtin(arg, overrides)?);
    }
    let path = Path::new(arg);
    if !path.exists() {
        let names: Vec<&str> = BUILTIN.iter().map(|(n, _)| *n).collect();
        bail!(
            "`{arg}` is neither a built-in scenario ({}) nor a file",
            names.join(", ")
        );
    }
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    Scenario::from_toml_str(&text, overrides).with_context(|| format!("in {}", path.display()))
}

fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    std::fs::write(path, bytes).with_context(|| format!("writing {}", path.display()))
}

/// Runs `agrinav sim`.
pub fn run(a: SimArgs) -> Result<std::process::ExitCode> {
    if a.list {
        for (name, _) in BUILTIN {
            let s = Scenario::builtin::<&str>(name, &[])?;
            println!("{name:<14} {} (paper §{})", s.description, s.paper_section);
        }
        return Ok(std::process::ExitCode::SUCCESS);
    }
    if let Some(name) = &a.print {
        print!("{}", agrinav_cosim::scenario::builtin_text(name)?);
        return Ok(std::process::ExitCode::SUCCESS);
    }
    let mut overrides = a.set.clone();
    if let Some(seed) = a.seed {
        overrides.push(format!("seed={seed}"));
    }
    let names: Vec<String> = if a.scenarios.is_empty() {
        PAPER_EXPERIMENTS.iter().map(|s| s.to_string()).collect()
    } else {
        a.scenarios.clone()
    };
    let scenarios = names
        .iter()
        .map(|n| load(n, &overrides))
        .collect::<Result<Vec<_>>>()?;
    for v in &a.speeds {
        if !(v.is_finite() && *v > 0.0) {
            bail!("--speed must be finite and > 0, got {v}");
        }
    }
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let tty = std::io::stderr().is_terminal() && !a.quiet;
    let mut rows = Vec::new();
    for sc in &scenarios {
        let speeds = if a.speeds.is_empty() {
            sc.speeds_mps.clone()
        } else {
            a.speeds.clone()
        };
        for &speed in &speeds {
            let label = format!("{} @ {speed} m/s", sc.name);
            let mut last_pct = u32::MAX;
            let t0 = std::time::Instant::now();
            let out = run_one(sc, speed, a.fmu, &a.out, |p| {
                let pct = (p * 100.0) as u32;
                if tty && pct != last_pct {
                    last_pct = pct;
                    let n = (p * 30.0) as usize;
                    eprint!(
                        "\r{label:<28} [{}{}] {pct:>3}%",
                        "#".repeat(n),
                        ".".repeat(30 - n)
                    );
                    let _ = std::io::stderr().flush();
                }
            })
            .with_context(|| format!("running {label}"))?;
            let wall = t0.elapsed().as_secs_f64();
            let s = &out.summary;
            if !a.quiet {
                eprintln!(
                    "{}{label:<28} {} in {:.1} s simulated ({:.2} s wall)",
                    if tty { "\r" } else { "" },
                    if s.passed { "pass" } else { "FAIL" },
                    s.time_s,
                    wall
                );
            }
            let dir = a.out.join(format!("{}_{speed:.2}mps", sc.name));
            std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
            write(&dir.join("steps.csv"), out.csv.as_bytes())?;
            if !a.no_plots {
                let figs = [
                    ("trajectory", report::fig14_trajectory(&out)),
                    ("wheels", report::fig15_wheels(&out)),
                    ("lateral", report::fig16_lateral(&out, &sc.paper)),
                    ("heading", report::fig17_heading(&out, &sc.paper)),
                ];
                for (name, fig) in figs {
                    write(&dir.join(format!("{name}.svg")), fig.to_svg().as_bytes())?;
                    let png = fig.to_png().map_err(anyhow::Error::msg)?;
                    write(&dir.join(format!("{name}.png")), &png)?;
                }
            }
            rows.push((out.summary, sc.paper.clone()));
        }
    }
    let passed = rows.iter().all(|(s, _)| s.passed);
    let summary = serde_json::json!({
        "passed": passed,
        "runs": rows.iter().map(|(s, _)| s).collect::<Vec<_>>(),
    });
    let json = serde_json::to_string_pretty(&summary)? + "\n";
    write(&a.out.join("summary.json"), json.as_bytes())?;
    let table = report::results_table(&rows);
    if a.json {
        print!("{json}");
        eprint!("{table}");
    } else {
        print!("{table}");
        if !a.quiet {
            eprintln!("wrote {}", a.out.display());
        }
    }
    Ok(if passed {
        std::process::ExitCode::SUCCESS
    } else {
        std::process::ExitCode::from(1)
    })
}
