//! A scenario run as two FMUs wired by our master (`agrinav sim --fmu`): the plant FMU
//! (`agrinav_plant.fmu`, [`crate::fmu::plant`]) and the controller FMU (`agrinav.fmu`), coupled
//! Gauss-Seidel with the controller first, so each step the controller takes the plant's
//! measurements of that step and the plant then drives with the command just computed — the
//! order of [`crate::sim::Simulation::step`]. The same [`Recorder`] scores and writes the run,
//! from the plant's `truth.*` outputs and the controller's outputs, so both paths give the same
//! CSV and summary.

use super::import::{Slave, Value};
use super::system::{Connection, Coupling, FmuEntry, Record, System, SystemFile};
use super::{MasterError, description::Variable};
use crate::plant::rig::Observation;
use crate::plant::robot::Pose2;
use crate::scenario::{Scenario, ScenarioError};
use crate::sim::{Command, Recorder, RunOutput, SimError, controller_config};
use agrinav_controller::step::{Mode, Reason};
use std::collections::BTreeMap;
use std::path::Path;

/// Why a two-FMU run failed.
#[derive(Debug, thiserror::Error)]
pub enum FmuSimError {
    /// The scenario or the controller configuration is unusable.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// Loading or stepping an FMU failed.
    #[error(transparent)]
    Master(#[from] MasterError),
    /// An FMU output did not hold what this runner expects.
    #[error("{0}")]
    Output(String),
}

impl From<ScenarioError> for FmuSimError {
    fn from(e: ScenarioError) -> Self {
        FmuSimError::Sim(SimError::Scenario(e))
    }
}

const MODES: [Mode; 4] = [Mode::Track, Mode::Avoid, Mode::Stop, Mode::Fault];
const REASONS: [Reason; 10] = [
    Reason::FollowingTrack,
    Reason::ObstacleAhead,
    Reason::Reacquiring,
    Reason::TrackLost,
    Reason::CameraUnavailable,
    Reason::ObstacleInStopDistance,
    Reason::NoPassableDirection,
    Reason::ScanStale,
    Reason::CameraStale,
    Reason::InvalidInput,
];

fn reals(s: &mut Slave, v: &Variable) -> Result<Vec<f64>, FmuSimError> {
    match s.get(v)? {
        Value::Real(x) => Ok(x),
        other => Err(FmuSimError::Output(format!(
            "`{}.{}` is not Real: {other:?}",
            s.name, v.name
        ))),
    }
}

fn real(s: &mut Slave, v: &Variable) -> Result<f64, FmuSimError> {
    reals(s, v)?
        .first()
        .copied()
        .ok_or_else(|| FmuSimError::Output(format!("`{}.{}` has no value", s.name, v.name)))
}

fn integer(s: &mut Slave, v: &Variable) -> Result<i32, FmuSimError> {
    match s.get(v)? {
        Value::Integer(x) if !x.is_empty() => Ok(x[0]),
        other => Err(FmuSimError::Output(format!(
            "`{}.{}` is not an Integer: {other:?}",
            s.name, v.name
        ))),
    }
}

/// The controller outputs the record needs, resolved once.
struct ControllerVars {
    v: Variable,
    omega: Variable,
    mode: Variable,
    reason: Variable,
    count: Variable,
    /// FMI 2: K scalars per coordinate; FMI 3: one array per coordinate.
    obstacles: [Vec<Variable>; 3],
}

impl ControllerVars {
    fn resolve(s: &Slave) -> Result<Self, MasterError> {
        let fmi3 = s.variable("obstacle.x").is_ok();
        let coord = |c: &str| -> Result<Vec<Variable>, MasterError> {
            if fmi3 {
                return Ok(vec![s.variable(&format!("obstacle.{c}"))?]);
            }
            let mut v = Vec::new();
            while let Ok(var) = s.variable(&format!("obstacle[{}].{c}", v.len())) {
                v.push(var);
            }
            Ok(v)
        };
        Ok(ControllerVars {
            v: s.variable("v")?,
            omega: s.variable("omega")?,
            mode: s.variable("mode")?,
            reason: s.variable("reason")?,
            count: s.variable("obstacles.count")?,
            obstacles: [coord("x")?, coord("y")?, coord("radius")?],
        })
    }

    fn read(&self, s: &mut Slave) -> Result<(Command, Vec<[f64; 3]>), FmuSimError> {
        let mode_code = integer(s, &self.mode)?;
        let reason_code = integer(s, &self.reason)?;
        let cmd = Command {
            v_mps: real(s, &self.v)?,
            omega_radps: real(s, &self.omega)?,
            mode: MODES
                .into_iter()
                .find(|m| *m as i32 == mode_code)
                .ok_or_else(|| FmuSimError::Output(format!("unknown mode {mode_code}")))?,
            reason: REASONS
                .into_iter()
                .find(|r| *r as i32 == reason_code)
                .ok_or_else(|| FmuSimError::Output(format!("unknown reason {reason_code}")))?,
        };
        let count = usize::try_from(integer(s, &self.count)?).unwrap_or(0);
        let mut coords: [Vec<f64>; 3] = Default::default();
        for (out, vars) in coords.iter_mut().zip(&self.obstacles) {
            for v in vars {
                out.extend(reals(s, v)?);
            }
        }
        let n = count.min(coords[0].len());
        let obstacles = (0..n)
            .map(|k| [coords[0][k], coords[1][k], coords[2][k]])
            .collect();
        Ok((cmd, obstacles))
    }
}

/// The two-FMU system of a run of `scenario` at `speed_mps` with `seed`: the controller FMU
/// (first: Gauss-Seidel) configured with the run's controller configuration and the scenario's
/// LiDAR mount and range limits, the plant FMU with the scenario's TOML and the seed, wired by
/// name both ways. `agrinav fmu run` and other masters (libcosim) can run the same system.
pub fn two_fmu_system(
    scenario: &Scenario,
    speed_mps: f64,
    seed: u64,
    plant_fmu: &Path,
    controller_fmu: &Path,
) -> Result<SystemFile, FmuSimError> {
    scenario.validate()?;
    let cfg = controller_config(scenario, speed_mps)?;
    let cfg_toml = toml::to_string(&cfg)
        .map_err(|e| FmuSimError::Output(format!("controller config as TOML: {e}")))?;
    let seed_i32 = i32::try_from(seed).map_err(|_| {
        FmuSimError::Output(format!(
            "seed {seed} does not fit the plant FMU's Integer `seed` (0..=2147483647)"
        ))
    })?;
    let period = scenario.period_s;
    let max_steps = crate::sim::max_steps(scenario) as f64;
    let lp = &scenario.lidar;
    let f = toml::Value::Float;
    let controller_start: BTreeMap<String, toml::Value> = [
        ("config.toml", toml::Value::String(cfg_toml)),
        ("scan.pose.given", toml::Value::Boolean(true)),
        ("scan.pose.x", f(lp.mount_x_m)),
        ("scan.pose.y", f(lp.mount_y_m)),
        ("scan.pose.yaw", f(lp.mount_yaw_rad)),
        ("scan.range_min", f(lp.range_min_m)),
        ("scan.range_max", f(lp.range_max_m)),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    let plant_start: BTreeMap<String, toml::Value> = [
        (
            "scenario".to_string(),
            toml::Value::String(scenario.to_toml_string()),
        ),
        (
            "seed".to_string(),
            toml::Value::Integer(i64::from(seed_i32)),
        ),
    ]
    .into_iter()
    .collect();
    let conn = |from: &str, to: &str| Connection {
        from: from.into(),
        to: to.into(),
    };
    let file = SystemFile {
        step_s: period,
        stop_s: max_steps * period,
        start_s: 0.0,
        coupling: Coupling::GaussSeidel,
        fmu: vec![
            FmuEntry {
                name: "controller".into(),
                path: controller_fmu.to_path_buf(),
                start: controller_start,
            },
            FmuEntry {
                name: "plant".into(),
                path: plant_fmu.to_path_buf(),
                start: plant_start,
            },
        ],
        // By name: the plant's sensor outputs are the controller's inputs, the controller's
        // wheel outputs the plant's inputs.
        connection: vec![
            conn("plant.*", "controller.*"),
            conn("controller.*", "plant.*"),
        ],
        // What `agrinav fmu run` records of this system.
        record: Record {
            signals: [
                "plant.truth.x",
                "plant.truth.y",
                "plant.truth.heading",
                "plant.truth.clearance",
                "controller.v",
                "controller.omega",
                "controller.mode",
            ]
            .map(String::from)
            .to_vec(),
        },
    };
    Ok(file)
}

/// Runs `scenario` at `speed_mps` with `seed` as two FMUs: `plant_fmu` (built for the
/// scenario's beam count) and `controller_fmu` (the same beam count), calling `progress` with
/// the fraction done after every step. Returns the same [`RunOutput`] as [`crate::sim::run`].
pub fn run_fmus(
    scenario: &Scenario,
    speed_mps: f64,
    seed: u64,
    plant_fmu: &Path,
    controller_fmu: &Path,
    mut progress: impl FnMut(f64),
) -> Result<RunOutput, FmuSimError> {
    let file = two_fmu_system(scenario, speed_mps, seed, plant_fmu, controller_fmu)?;
    let world = scenario.world()?;
    let mut recorder = Recorder::new(scenario, &world);
    let period = scenario.period_s;
    let mut system = System::load(file, Path::new("."))?;
    let truth_names = [
        "truth.x",
        "truth.y",
        "truth.heading",
        "truth.wheel_left_rpm",
        "truth.wheel_right_rpm",
        "truth.clearance",
        "truth.lidar_min",
    ];
    let truth: Vec<Variable> = {
        let p = system.slave_mut("plant")?;
        truth_names
            .iter()
            .map(|n| p.variable(n))
            .collect::<Result<_, _>>()?
    };
    let cvars = ControllerVars::resolve(system.slave_mut("controller")?)?;
    system.initialize()?;
    // Bounded by the recorder's time limit (max_steps).
    while !recorder.is_done() {
        let obs = {
            let p = system.slave_mut("plant")?;
            let mut t = [0.0f64; 7];
            for (x, v) in t.iter_mut().zip(&truth) {
                *x = real(p, v)?;
            }
            Observation {
                pose: Pose2 {
                    x_m: t[0],
                    y_m: t[1],
                    heading_rad: t[2],
                },
                wheel_rpm: [t[3], t[4]],
                clearance_m: t[5],
                lidar_min_m: t[6],
            }
        };
        let t_s = recorder.steps() as f64 * period;
        system.step(t_s, period)?;
        let (cmd, obstacles) = cvars.read(system.slave_mut("controller")?)?;
        recorder.record(&world, &obs, &cmd, obstacles);
        recorder.end_step();
        progress(recorder.steps() as f64 / recorder.max_steps() as f64);
    }
    system.terminate()?;
    progress(1.0);
    Ok(recorder.finish(speed_mps, seed, world))
}
