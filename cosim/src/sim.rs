//! The co-simulation runner: plant + sensors ([`PlantRig`]) + the controller's own step function,
//! at the scenario's period (the paper's 10 samples/s).
//!
//! Each step, in this order: the sensors due this step measure the world at the robot's current
//! pose (LiDAR turn, camera frame; faults of the scenario remove or blind them), the
//! [`Controller`] — exactly the component the robot runs — takes them with the encoder odometry
//! and the step time, the [`Recorder`] keeps the step, and the wheel-speed command drives the
//! plant for one period. The two-FMU path ([`crate::master::run_sim::run_fmus`]) runs the same
//! `PlantRig` and `Recorder` with an FMI master in between. The record of
//! a step is the state the controller saw (pose, wheel speeds) with the command it gave, so
//! sample `k` of the CSV is sample `k` of Fig. 15.
//!
//! The plant has no contact dynamics: a robot that touches an obstacle drives on through it and
//! the contact is counted, which is all a pass/fail verdict needs.

use crate::metrics::{MetricsAcc, RunSummary, StepRecord, heading_dev_deg, lateral_dev_cm};
use crate::plant::rig::{Observation, PlantRig};
use crate::plant::robot::Pose2;
use crate::plant::world::World;
use crate::scenario::{Scenario, ScenarioError};
use agrinav_controller::Config;
use agrinav_controller::config::ConfigError;
use agrinav_controller::step::{Controller, Mode, Outputs, Reason};
use agrinav_controller::vision::{CameraError, CameraModel};

/// Why a run could not start.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The scenario is unusable.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The scenario's `[controller]` table is not a valid controller config.
    #[error("scenario `[controller]`: {0}")]
    Config(#[from] ConfigError),
    /// The controller's camera model is invalid.
    #[error("camera model: {0}")]
    Camera(#[from] CameraError),
}

/// The label of a controller mode, as the CSV, JSON and plots write it.
pub fn mode_label(m: Mode) -> &'static str {
    match m {
        Mode::Track => "track",
        Mode::Avoid => "avoid",
        Mode::Stop => "stop",
        Mode::Fault => "fault",
    }
}

/// The label of a controller reason (snake case, as its serde name).
pub fn reason_label(r: Reason) -> &'static str {
    match r {
        Reason::FollowingTrack => "following_track",
        Reason::ObstacleAhead => "obstacle_ahead",
        Reason::Reacquiring => "reacquiring",
        Reason::TrackLost => "track_lost",
        Reason::CameraUnavailable => "camera_unavailable",
        Reason::ObstacleInStopDistance => "obstacle_in_stop_distance",
        Reason::NoPassableDirection => "no_passable_direction",
        Reason::ScanStale => "scan_stale",
        Reason::CameraStale => "camera_stale",
        Reason::InvalidInput => "invalid_input",
    }
}

/// Sets `table.path = value` unless the scenario already set it (`force` = false), creating
/// intermediate tables.
fn set_key(table: &mut toml::Table, path: &[&str], value: toml::Value, force: bool) {
    let mut t = table;
    for part in &path[..path.len() - 1] {
        let e = t
            .entry((*part).to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        if !e.is_table() {
            *e = toml::Value::Table(toml::Table::new());
        }
        t = e.as_table_mut().expect("just made a table");
    }
    let last = path[path.len() - 1].to_string();
    if force || !t.contains_key(&last) {
        t.insert(last, value);
    }
}

/// The controller configuration for a run of `scenario` at `speed_mps`: the scenario's
/// `[controller]` table, plus what the controller must know about this robot and run unless the
/// scenario says otherwise — the plant's wheel radius, wheel separation and footprint, the
/// step period — and the run's speed (always): cruise and maximum speed, and the fuzzy gain.
pub fn controller_config(scenario: &Scenario, speed_mps: f64) -> Result<Config, SimError> {
    let mut t = scenario.controller.clone();
    let r = &scenario.robot;
    let f = |v: f64| toml::Value::Float(v);
    set_key(
        &mut t,
        &["control", "wheel_radius_m"],
        f(r.wheel_radius_m),
        false,
    );
    set_key(
        &mut t,
        &["control", "track_m"],
        f(r.wheel_separation_m),
        false,
    );
    set_key(&mut t, &["control", "robot_length_m"], f(r.length_m), false);
    set_key(&mut t, &["control", "robot_width_m"], f(r.width_m), false);
    set_key(&mut t, &["step", "period_s"], f(scenario.period_s), false);
    // The run's speed is the experiment's variable: the planner cruises at it, the safety layer
    // caps every mode at it, and the fuzzy track controller's gain K puts its centred-on-track
    // output (0.9 K, Table 3) on it.
    set_key(&mut t, &["control", "cruise_speed_mps"], f(speed_mps), true);
    set_key(&mut t, &["control", "max_speed_mps"], f(speed_mps), true);
    set_key(
        &mut t,
        &["vision", "speed_gain_mps"],
        f(speed_mps / 0.9),
        false,
    );
    let text = toml::to_string(&t).map_err(|e| ConfigError::Parse(e.to_string()))?;
    Ok(Config::from_toml_str(&text)?)
}

/// One sample of a run kept for the figures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TracePoint {
    /// Sample number.
    pub step: u64,
    /// Time (s).
    pub t_s: f64,
    /// Axle-centre position (m).
    pub x_m: f64,
    /// See `x_m`.
    pub y_m: f64,
    /// ΔS (cm).
    pub lateral_dev_cm: f64,
    /// Δψ (deg).
    pub heading_dev_deg: f64,
    /// Wheel speeds (r/min).
    pub wheel_rpm: [f64; 2],
    /// Controller mode.
    pub mode: &'static str,
}

/// A danger circle the controller reported, in world coordinates (Fig. 14).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DangerCircle {
    /// Centre (m, world).
    pub center: [f64; 2],
    /// Danger radius (m).
    pub radius_m: f64,
}

/// Everything a finished run produced.
#[derive(Debug, Clone)]
pub struct RunOutput {
    /// Metrics and verdict.
    pub summary: RunSummary,
    /// CSV of every step (header included).
    pub csv: String,
    /// Samples for the figures.
    pub trace: Vec<TracePoint>,
    /// Danger circles reported along the way (one set per simulated second).
    pub danger: Vec<DangerCircle>,
    /// The world the run drove in.
    pub world: World,
}

/// What the controller commanded in one period, as the record keeps it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// Forward speed command (m/s).
    pub v_mps: f64,
    /// Yaw-rate command (rad/s).
    pub omega_radps: f64,
    /// Mode.
    pub mode: Mode,
    /// Reason for the mode.
    pub reason: Reason,
}

impl Command {
    /// The record-relevant part of the controller's outputs.
    pub fn of(out: &Outputs) -> Self {
        Command {
            v_mps: out.v_mps,
            omega_radps: out.omega_radps,
            mode: out.mode,
            reason: out.reason,
        }
    }
}

/// The run's record: each period's ground truth with the controller's command, scored by the
/// metrics, written as CSV and kept for the figures; decides when the run is over. Shared by the
/// direct path ([`Simulation`]) and the two-FMU path ([`crate::master::run_sim::run_fmus`]).
pub struct Recorder {
    scenario: Scenario,
    metrics: MetricsAcc,
    csv: String,
    trace: Vec<TracePoint>,
    danger: Vec<DangerCircle>,
    step: u64,
    max_steps: u64,
    goal_station_m: f64,
    /// Station of the last projection onto the track (m).
    station_m: f64,
    done: bool,
}

/// Periods the time limit of `scenario` allows.
pub fn max_steps(scenario: &Scenario) -> u64 {
    (scenario.duration_s / scenario.period_s).round().max(1.0) as u64
}

impl Recorder {
    /// An empty record of a run of `scenario` in `world`.
    pub fn new(scenario: &Scenario, world: &World) -> Self {
        let max_steps = max_steps(scenario);
        let mut csv = String::with_capacity(120 * (max_steps as usize + 1));
        csv.push_str(StepRecord::CSV_HEADER);
        csv.push('\n');
        Recorder {
            scenario: scenario.clone(),
            metrics: MetricsAcc::new(scenario.metrics, scenario.period_s),
            csv,
            trace: Vec::with_capacity(max_steps as usize),
            danger: Vec::new(),
            step: 0,
            max_steps,
            goal_station_m: scenario.goal_station_m(&world.track),
            station_m: scenario.start.station_m,
            done: false,
        }
    }

    /// Periods recorded so far.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// Periods the time limit allows.
    pub fn max_steps(&self) -> u64 {
        self.max_steps
    }

    /// True once the goal is reached or the time limit is up.
    pub fn is_done(&self) -> bool {
        self.done
    }

    /// Records one period: what the plant was (`obs`) and what the controller commanded, with
    /// the obstacles it reported (robot frame: x, y, danger radius). Call [`Recorder::end_step`]
    /// after the plant has moved.
    pub fn record(
        &mut self,
        world: &World,
        obs: &Observation,
        cmd: &Command,
        obstacles: impl IntoIterator<Item = [f64; 3]>,
    ) {
        let sc = &self.scenario;
        let period = sc.period_s;
        let t_s = self.step as f64 * period;
        let pose = obs.pose;
        // Project near where the robot was: ±(1 m + 2 periods at top speed) of track.
        let top_mps =
            crate::plant::robot::rpm_to_rad_s(sc.robot.max_wheel_rpm) * sc.robot.wheel_radius_m;
        let window = 1.0 + 2.0 * period * top_mps;
        let proj = world.track.project_between(
            [pose.x_m, pose.y_m],
            self.station_m - window,
            self.station_m + window,
        );
        self.station_m = proj.station_m;
        let rec = StepRecord {
            step: self.step,
            t_s,
            x_m: pose.x_m,
            y_m: pose.y_m,
            heading_rad: pose.heading_rad,
            proj,
            wheel_rpm: obs.wheel_rpm,
            cmd_v_mps: cmd.v_mps,
            cmd_omega_rad_s: cmd.omega_radps,
            mode: mode_label(cmd.mode),
            reason: reason_label(cmd.reason),
            tracking: cmd.mode == Mode::Track,
            clearance_m: obs.clearance_m,
            lidar_min_m: obs.lidar_min_m,
        };
        self.metrics.push(&rec);
        rec.write_csv(&mut self.csv);
        self.trace.push(TracePoint {
            step: self.step,
            t_s,
            x_m: pose.x_m,
            y_m: pose.y_m,
            lateral_dev_cm: lateral_dev_cm(&proj),
            heading_dev_deg: heading_dev_deg(&proj, pose.heading_rad),
            wheel_rpm: rec.wheel_rpm,
            mode: rec.mode,
        });
        let per_second = (1.0 / period).round().max(1.0) as u64;
        if self.step.is_multiple_of(per_second) && self.danger.len() < 4096 {
            let (s, c) = pose.heading_rad.sin_cos();
            for [x, y, r] in obstacles {
                self.danger.push(DangerCircle {
                    center: [pose.x_m + c * x - s * y, pose.y_m + s * x + c * y],
                    radius_m: r,
                });
            }
        }
        if proj.station_m >= self.goal_station_m && proj.left_offset_m.abs() <= sc.goal.max_offset_m
        {
            self.metrics.reached_goal(t_s);
            self.done = true;
        }
    }

    /// Closes the period recorded last (the plant has moved); ends the run at the time limit.
    pub fn end_step(&mut self) {
        self.step += 1;
        if self.step >= self.max_steps {
            self.done = true;
        }
    }

    /// Ends the run and returns its results.
    pub fn finish(self, speed_mps: f64, seed: u64, world: World) -> RunOutput {
        let sim_time_s = self.step as f64 * self.scenario.period_s;
        let summary = self.metrics.finish(
            &self.scenario.name,
            speed_mps,
            seed,
            sim_time_s,
            &self.scenario.criteria,
        );
        RunOutput {
            summary,
            csv: self.csv,
            trace: self.trace,
            danger: self.danger,
            world,
        }
    }
}

/// The camera geometry the plant renders with: the controller's calibrated camera of
/// `scenario` (the renderer and the controller share one camera model), `None` without camera.
pub fn plant_camera_model(
    scenario: &Scenario,
    speed_mps: f64,
) -> Result<Option<CameraModel>, SimError> {
    if !scenario.camera.enabled {
        return Ok(None);
    }
    let cfg = controller_config(scenario, speed_mps)?;
    Ok(Some(cfg.vision.camera.model()?))
}

/// A run in progress: the plant and sensors ([`PlantRig`]), the controller's step between its
/// measurements and its motion, and the [`Recorder`].
pub struct Simulation {
    speed_mps: f64,
    seed: u64,
    rig: PlantRig,
    controller: Controller,
    outputs: Outputs,
    recorder: Recorder,
}

impl Simulation {
    /// Sets up a run of `scenario` at `speed_mps` with noise seed `seed`.
    pub fn new(scenario: &Scenario, speed_mps: f64, seed: u64) -> Result<Self, SimError> {
        scenario.validate()?;
        let cfg = controller_config(scenario, speed_mps)?;
        let camera = if scenario.camera.enabled {
            Some(cfg.vision.camera.model()?)
        } else {
            None
        };
        let rig = PlantRig::new(scenario, camera, seed)?;
        let controller = Controller::new(cfg)?;
        let recorder = Recorder::new(scenario, rig.world());
        Ok(Simulation {
            speed_mps,
            seed,
            rig,
            controller,
            outputs: Outputs::default(),
            recorder,
        })
    }

    /// Fraction of the time limit simulated so far (for progress bars).
    pub fn progress(&self) -> f64 {
        self.recorder.steps() as f64 / self.recorder.max_steps() as f64
    }

    /// True once the goal is reached or the time limit is up.
    pub fn is_done(&self) -> bool {
        self.recorder.is_done()
    }

    /// The controller's outputs of the last step.
    pub fn outputs(&self) -> &Outputs {
        &self.outputs
    }

    /// The robot's current pose.
    pub fn pose(&self) -> Pose2 {
        self.rig.pose()
    }

    /// Runs one control step; returns false once the run is over.
    pub fn step(&mut self) -> bool {
        if self.recorder.is_done() {
            return false;
        }
        self.rig.sense();
        self.controller
            .step_into(&self.rig.inputs(), &mut self.outputs);
        let out = &self.outputs;
        self.recorder.record(
            self.rig.world(),
            &self.rig.observe(),
            &Command::of(out),
            out.obstacles
                .iter()
                .map(|o| [o.x_m, o.y_m, o.danger_radius_m]),
        );
        // The plant follows the command for one period.
        self.rig
            .advance([out.wheel_left_radps, out.wheel_right_radps]);
        self.recorder.end_step();
        !self.recorder.is_done()
    }

    /// Ends the run and returns its results.
    pub fn finish(self) -> RunOutput {
        let world = self.rig.world().clone();
        self.recorder.finish(self.speed_mps, self.seed, world)
    }
}

/// Runs `scenario` at `speed_mps` with `seed` to the end, calling `progress` with the fraction
/// done after every step.
pub fn run(
    scenario: &Scenario,
    speed_mps: f64,
    seed: u64,
    mut progress: impl FnMut(f64),
) -> Result<RunOutput, SimError> {
    let mut sim = Simulation::new(scenario, speed_mps, seed)?;
    while sim.step() {
        progress(sim.progress());
    }
    progress(1.0);
    Ok(sim.finish())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn straight(overrides: &[&str]) -> Scenario {
        let mut ov = vec!["track.points=[[0.0,0.0],[20.0,0.0]]"];
        ov.extend_from_slice(overrides);
        Scenario::builtin("six-obstacles", &ov).unwrap()
    }

    #[test]
    fn controller_config_carries_the_robot_and_the_run_speed() {
        let sc = straight(&[
            "robot.wheel_radius_m=0.12",
            "controller.control.track_m=0.38",
        ]);
        let cfg = controller_config(&sc, 0.5).unwrap();
        assert_eq!(cfg.control.wheel_radius_m, 0.12);
        // The scenario's own controller setting wins over the plant's.
        assert_eq!(cfg.control.track_m, 0.38);
        assert_eq!(cfg.control.cruise_speed_mps, 0.5);
        assert_eq!(cfg.control.max_speed_mps, 0.5);
        assert!((cfg.vision.speed_gain_mps - 0.5 / 0.9).abs() < 1e-12);
        assert_eq!(cfg.step.period_s, 0.1);
        let bad = straight(&["controller.control.bogus=1"]);
        let e = controller_config(&bad, 0.5).unwrap_err().to_string();
        assert!(e.contains("bogus"), "{e}");
    }

    /// The rendered frame, seen through the controller's own vision pipeline, gives back the
    /// robot's true offset from the tape and its true heading error: the renderer and the
    /// controller share one camera geometry.
    #[test]
    fn vision_reads_back_the_true_offset_and_angle() {
        use crate::plant::camera::CameraRenderer;
        use agrinav_controller::pipeline::vision::VisionPipeline;
        let sc = straight(&["obstacles=[]"]);
        let cfg = controller_config(&sc, 0.25).unwrap();
        let model = cfg.vision.camera.model().unwrap().scaled_to(320, 240);
        let world = sc.world().unwrap();
        let mut cam = CameraRenderer::new(model, 0.0, 1);
        let mut vision = VisionPipeline::new(&cfg);
        for (left_m, heading_deg) in [(0.0f64, 0.0f64), (0.05, 0.0), (-0.04, 0.0), (0.0, 5.0)] {
            let pose = Pose2 {
                x_m: 1.0,
                y_m: left_m,
                heading_rad: heading_deg.to_radians(),
            };
            cam.render(&world, pose, 1.0);
            let o = vision.process(&cam.frame_view(0)).unwrap();
            assert!(o.track_found && o.geometry_valid, "{o:?}");
            // τ_rows is the track line's offset from the robot, + = line on the left: a robot
            // `left_m` to the left of the tape sees it at −left_m.
            assert!(
                (o.lateral_offset_m + left_m).abs() < 0.01,
                "{left_m}: {o:?}"
            );
            // The track direction in the robot frame is minus the heading offset.
            let want = -heading_deg.to_radians();
            assert!(
                (o.track_angle_rad - want).abs() < 0.6f64.to_radians(),
                "{heading_deg}: {o:?}"
            );
        }
    }

    #[test]
    fn lidar_blind_and_off_reach_the_controller_as_faults() {
        use agrinav_controller::step::InputFaults;
        let sc = straight(&[
            "camera.enabled=false",
            "faults=[{kind=\"lidar_off\",start_s=0.0,end_s=1.0}]",
        ]);
        let mut sim = Simulation::new(&sc, 0.25, 1).unwrap();
        sim.step();
        assert!(sim.outputs().faults.contains(InputFaults::SCAN_MISSING));
        assert_eq!(sim.outputs().v_mps, 0.0);
        let sc = straight(&[
            "camera.enabled=false",
            "faults=[{kind=\"lidar_blind\",start_s=0.0,end_s=1.0}]",
        ]);
        let mut sim = Simulation::new(&sc, 0.25, 1).unwrap();
        sim.step();
        assert!(!sim.outputs().faults.contains(InputFaults::SCAN_MISSING));
        assert!(sim.outputs().obstacles.is_empty());
    }
}
