//! The co-simulation runner: plant + sensors + the controller's own step function, at the
//! scenario's period (the paper's 10 samples/s).
//!
//! Each step, in this order: the sensors due this step measure the world at the robot's current
//! pose (LiDAR turn, camera frame; faults of the scenario remove or blind them), the
//! [`Controller`] — exactly the component the robot runs — takes them with the encoder odometry
//! and the step time, and its wheel-speed command drives the plant for one period. The record of
//! a step is the state the controller saw (pose, wheel speeds) with the command it gave, so
//! sample `k` of the CSV is sample `k` of Fig. 15.
//!
//! The plant has no contact dynamics: a robot that touches an obstacle drives on through it and
//! the contact is counted, which is all a pass/fail verdict needs.

use crate::metrics::{MetricsAcc, RunSummary, StepRecord, heading_dev_deg, lateral_dev_cm};
use crate::plant::camera::CameraRenderer;
use crate::plant::lidar::Lidar;
use crate::plant::robot::{DiffDrive, Pose2};
use crate::plant::world::World;
use crate::scenario::{FaultKind, Scenario, ScenarioError};
use agrinav_controller::Config;
use agrinav_controller::config::ConfigError;
use agrinav_controller::lidar::Scan;
use agrinav_controller::step::{
    Controller, Inputs, Mode, Odometry, Outputs, Reason, ScanInput, SensorPose,
};
use agrinav_controller::vision::CameraError;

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

/// A run in progress.
pub struct Simulation {
    scenario: Scenario,
    speed_mps: f64,
    seed: u64,
    world: World,
    drive: DiffDrive,
    lidar: Option<Lidar>,
    lidar_pose: SensorPose,
    camera: Option<CameraRenderer>,
    controller: Controller,
    outputs: Outputs,
    scan: Scan,
    metrics: MetricsAcc,
    csv: String,
    trace: Vec<TracePoint>,
    danger: Vec<DangerCircle>,
    step: u64,
    max_steps: u64,
    next_scan_s: f64,
    next_frame_s: f64,
    goal_station_m: f64,
    /// Station of the last projection onto the track (m).
    station_m: f64,
    done: bool,
}

impl Simulation {
    /// Sets up a run of `scenario` at `speed_mps` with noise seed `seed`.
    pub fn new(scenario: &Scenario, speed_mps: f64, seed: u64) -> Result<Self, SimError> {
        scenario.validate()?;
        let world = scenario.world()?;
        let cfg = controller_config(scenario, speed_mps)?;
        let camera = if scenario.camera.enabled {
            let model = cfg
                .vision
                .camera
                .model()?
                .scaled_to(scenario.camera.width_px, scenario.camera.height_px);
            Some(CameraRenderer::new(
                model,
                scenario.camera.noise_sigma,
                seed,
            ))
        } else {
            None
        };
        let controller = Controller::new(cfg)?;
        let track = &world.track;
        let st = &scenario.start;
        let p = track.point_at(st.station_m);
        let (s, c) = p[2].sin_cos();
        let pose = Pose2 {
            x_m: p[0] - s * st.left_offset_m,
            y_m: p[1] + c * st.left_offset_m,
            heading_rad: agrinav_controller::math::wrap_angle_rad(
                p[2] + st.heading_offset_deg.to_radians(),
            ),
        };
        let drive = DiffDrive::new(scenario.robot.clone(), pose, seed).map_err(|e| {
            ScenarioError::Invalid {
                field: format!("robot.{}", e.field),
                reason: e.reason,
            }
        })?;
        let lidar = if scenario.lidar.enabled {
            Some(
                Lidar::new(scenario.lidar.clone(), seed).map_err(|e| ScenarioError::Invalid {
                    field: format!("lidar.{}", e.field),
                    reason: e.reason,
                })?,
            )
        } else {
            None
        };
        let lp = &scenario.lidar;
        let goal_station_m = scenario.goal_station_m(track);
        let max_steps = (scenario.duration_s / scenario.period_s).round().max(1.0) as u64;
        let mut csv = String::with_capacity(120 * (max_steps as usize + 1));
        csv.push_str(StepRecord::CSV_HEADER);
        csv.push('\n');
        Ok(Simulation {
            scenario: scenario.clone(),
            speed_mps,
            seed,
            drive,
            lidar,
            lidar_pose: SensorPose {
                x_m: lp.mount_x_m,
                y_m: lp.mount_y_m,
                yaw_rad: lp.mount_yaw_rad,
            },
            camera,
            controller,
            outputs: Outputs::default(),
            scan: Scan::default(),
            metrics: MetricsAcc::new(scenario.metrics, scenario.period_s),
            csv,
            trace: Vec::with_capacity(max_steps as usize),
            danger: Vec::new(),
            step: 0,
            max_steps,
            next_scan_s: 0.0,
            next_frame_s: 0.0,
            goal_station_m,
            station_m: st.station_m,
            done: false,
            world,
        })
    }

    /// Fraction of the time limit simulated so far (for progress bars).
    pub fn progress(&self) -> f64 {
        self.step as f64 / self.max_steps as f64
    }

    /// True once the goal is reached or the time limit is up.
    pub fn is_done(&self) -> bool {
        self.done
    }

    /// The controller's outputs of the last step.
    pub fn outputs(&self) -> &Outputs {
        &self.outputs
    }

    /// The robot's current pose.
    pub fn pose(&self) -> Pose2 {
        self.drive.pose()
    }

    /// Runs one control step; returns false once the run is over.
    pub fn step(&mut self) -> bool {
        self.step_observed(&mut |_, _| {})
    }

    /// [`Simulation::step`], calling `observe` with exactly the inputs the controller took and
    /// the outputs it gave (to record the run for replay).
    pub fn step_observed(&mut self, observe: &mut dyn FnMut(&Inputs<'_>, &Outputs)) -> bool {
        if self.done {
            return false;
        }
        let sc = &self.scenario;
        let period = sc.period_s;
        let t_s = self.step as f64 * period;
        let t_us = (t_s * 1e6).round() as i64;
        let pose = self.drive.pose();
        let eps = 1e-9;

        // LiDAR turn, if one is due.
        let mut have_scan = false;
        if let Some(lidar) = self.lidar.as_mut()
            && t_s + eps >= self.next_scan_s
        {
            self.next_scan_s += 1.0 / sc.lidar.rate_hz;
            if !sc.fault_active(FaultKind::LidarOff, t_s) {
                lidar.scan(&self.world, pose, t_us, &mut self.scan);
                if sc.fault_active(FaultKind::LidarBlind, t_s) {
                    self.scan.ranges_m.fill(f32::INFINITY);
                    self.scan.intensities.fill(0.0);
                }
                have_scan = true;
            }
        }
        // Camera frame, if one is due.
        let mut have_frame = false;
        if let Some(cam) = self.camera.as_mut()
            && t_s + eps >= self.next_frame_s
        {
            self.next_frame_s += 1.0 / sc.camera.rate_hz;
            if !sc.fault_active(FaultKind::CameraOff, t_s) {
                cam.render(&self.world, pose, sc.lighting_gain(t_s));
                have_frame = true;
            }
        }
        let odom = self.drive.odometry();
        let inputs = Inputs {
            time_us: t_us,
            scan: have_scan.then(|| ScanInput {
                scan: self.scan.view(),
                sensor_pose: Some(self.lidar_pose),
            }),
            frame: if have_frame {
                self.camera.as_ref().map(|c| c.frame_view(t_us))
            } else {
                None
            },
            odometry: Some(Odometry {
                v_mps: odom[0],
                yaw_rate_radps: odom[1],
            }),
        };
        self.controller.step_into(&inputs, &mut self.outputs);
        observe(&inputs, &self.outputs);
        let out = &self.outputs;

        // Record what the controller saw and what it commanded.
        let fp = self.drive.footprint_pose();
        let r = &sc.robot;
        let clearance =
            self.world
                .clearance([fp.x_m, fp.y_m], fp.heading_rad, r.length_m, r.width_m);
        // Project near where the robot was: ±(1 m + 2 periods at top speed) of track.
        let top_mps =
            crate::plant::robot::rpm_to_rad_s(sc.robot.max_wheel_rpm) * sc.robot.wheel_radius_m;
        let window = 1.0 + 2.0 * period * top_mps;
        let proj = self.world.track.project_between(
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
            wheel_rpm: self.drive.wheel_rpm(),
            cmd_v_mps: out.v_mps,
            cmd_omega_rad_s: out.omega_radps,
            mode: mode_label(out.mode),
            reason: reason_label(out.reason),
            tracking: out.mode == Mode::Track,
            clearance_m: clearance.min_m,
            lidar_min_m: if have_scan {
                let view = self.scan.view();
                self.scan
                    .ranges_m
                    .iter()
                    .filter(|r| view.is_valid_range(**r))
                    .fold(f64::INFINITY, |m, r| m.min(*r as f64))
            } else {
                f64::INFINITY
            },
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
            for o in &out.obstacles {
                self.danger.push(DangerCircle {
                    center: [
                        pose.x_m + c * o.x_m - s * o.y_m,
                        pose.y_m + s * o.x_m + c * o.y_m,
                    ],
                    radius_m: o.danger_radius_m,
                });
            }
        }
        if proj.station_m >= self.goal_station_m && proj.left_offset_m.abs() <= sc.goal.max_offset_m
        {
            self.metrics.reached_goal(t_s);
            self.done = true;
        }

        // The plant follows the command for one period.
        self.drive
            .step([out.wheel_left_radps, out.wheel_right_radps], period);
        self.step += 1;
        if self.step >= self.max_steps {
            self.done = true;
        }
        !self.done
    }

    /// Ends the run and returns its results.
    pub fn finish(self) -> RunOutput {
        let sim_time_s = self.step as f64 * self.scenario.period_s;
        let summary = self.metrics.finish(
            &self.scenario.name,
            self.speed_mps,
            self.seed,
            sim_time_s,
            &self.scenario.criteria,
        );
        RunOutput {
            summary,
            csv: self.csv,
            trace: self.trace,
            danger: self.danger,
            world: self.world,
        }
    }
}

/// Runs `scenario` at `speed_mps` with `seed` to the end, calling `progress` with the fraction
/// done after every step.
pub fn run(
    scenario: &Scenario,
    speed_mps: f64,
    seed: u64,
    progress: impl FnMut(f64),
) -> Result<RunOutput, SimError> {
    run_observed(scenario, speed_mps, seed, progress, &mut |_, _| {})
}

/// [`run`], calling `observe` after every step ([`Simulation::step_observed`]).
pub fn run_observed(
    scenario: &Scenario,
    speed_mps: f64,
    seed: u64,
    mut progress: impl FnMut(f64),
    observe: &mut dyn FnMut(&Inputs<'_>, &Outputs),
) -> Result<RunOutput, SimError> {
    let mut sim = Simulation::new(scenario, speed_mps, seed)?;
    while sim.step_observed(observe) {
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
