//! The controller's one entry point: [`Controller::step`], called at a fixed period (default
//! 0.1 s, the paper's 10 samples/s, Table 4).
//!
//! Each step takes the caller's time, an optional new LiDAR scan (with the sensor's pose on the
//! robot), an optional new camera frame and optional odometry; it runs the LiDAR and vision
//! pipelines on what is new, lets the [`arbiter`](crate::control::arbiter) choose who steers,
//! applies the heading law and the [`safety`](crate::control::safety) layer, and writes the drive
//! command, mode, obstacles, passable intervals, vision diagnostics and input faults into an
//! [`Outputs`] the caller owns. A missing, stale or malformed sensor is an input like any other:
//! it is reported in [`Outputs::faults`] and the arbiter and safety layer decide what follows.
//!
//! Pure and deterministic: no clock (time is `Inputs::time_us`), no I/O, no threads, no hash
//! iteration; after the first steps (warm-up) [`Controller::step_into`] allocates nothing.
//! The same config and input sequence give bit-identical outputs, whatever the caller.

pub mod recording;

use crate::config::{Config, ConfigError, Validate, require_positive};
use crate::control::arbiter::{Arbiter, ArbiterState, LidarSummary, VisionSummary};
pub use crate::control::arbiter::{Mode, Reason};
use crate::control::heading::{eq14_dead_reckoning, eq18_pursuit_yaw_rate};
pub use crate::control::safety::SafetyFlags;
use crate::control::safety::{Safety, SafetyInput, SafetyState};
use crate::control::wheel_speeds;
use crate::lidar::ScanView;
use crate::math::wrap_angle_rad;
use crate::pipeline::lidar::{LidarPipeline, PlannerRequest};
use crate::pipeline::vision::VisionPipeline;
use crate::vision::FrameView;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// Step timing (`[step]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StepConfig {
    /// Nominal step period (s): the paper samples at 10 S/s (Table 4). Used for Δt of the heading
    /// law when the caller's clock gives none (first step, or a repeated time).
    pub period_s: f64,
}

impl Default for StepConfig {
    fn default() -> Self {
        StepConfig { period_s: 0.1 }
    }
}

impl Validate for StepConfig {
    fn validate(&self, prefix: &str) -> Result<(), ConfigError> {
        require_positive(&format!("{prefix}.period_s"), self.period_s)
    }
}

/// Pose of a sensor on the robot (robot frame: x forward, y left, yaw CCW), Eq. (3).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct SensorPose {
    /// Forward offset (m).
    pub x_m: f64,
    /// Leftward offset (m).
    pub y_m: f64,
    /// Rotation of the sensor's x axis from the robot's (rad, CCW).
    pub yaw_rad: f64,
}

/// A new scan for this step and where the LiDAR sits on the robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanInput<'a> {
    /// The scan (borrowed; the controller copies what it keeps).
    pub scan: ScanView<'a>,
    /// The LiDAR's pose on the robot, when the caller knows it (a plant model, a tf tree);
    /// `None` uses the calibrated pose of the `[lidar]` config section (Eq. 4).
    pub sensor_pose: Option<SensorPose>,
}

/// Odometry as measured by the wheels and gyro (Eq. 13: v_A, θ_A).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Odometry {
    /// Forward speed (m/s).
    pub v_mps: f64,
    /// Yaw rate (rad/s, CCW).
    pub yaw_rate_radps: f64,
}

/// Everything one step takes. `None` means "nothing new this step".
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Inputs<'a> {
    /// The caller's time (µs since its epoch); must not decrease from step to step.
    pub time_us: i64,
    /// A new LiDAR scan, if one arrived since the previous step.
    pub scan: Option<ScanInput<'a>>,
    /// A new camera frame, if one arrived since the previous step.
    pub frame: Option<FrameView<'a>>,
    /// The latest odometry, if the robot has it.
    pub odometry: Option<Odometry>,
}

/// Problems with the inputs (a bit set; the values are part of the C ABI).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(transparent)]
pub struct InputFaults(pub u32);

impl InputFaults {
    /// `time_us` is smaller than the previous step's: the step was not run.
    pub const TIME_BACKWARDS: InputFaults = InputFaults(1 << 0);
    /// The scan given this step was malformed (see the LiDAR pipeline's error) and was dropped.
    pub const SCAN_INVALID: InputFaults = InputFaults(1 << 1);
    /// The newest valid scan is older than `safety.scan_timeout_s`.
    pub const SCAN_STALE: InputFaults = InputFaults(1 << 2);
    /// No valid scan has arrived yet.
    pub const SCAN_MISSING: InputFaults = InputFaults(1 << 3);
    /// The frame given this step was malformed and was dropped.
    pub const CAMERA_INVALID: InputFaults = InputFaults(1 << 4);
    /// The newest valid frame is older than `safety.camera_timeout_s`.
    pub const CAMERA_STALE: InputFaults = InputFaults(1 << 5);
    /// No valid frame has arrived yet.
    pub const CAMERA_MISSING: InputFaults = InputFaults(1 << 6);
    /// Odometry was given but not finite; it was ignored.
    pub const ODOMETRY_INVALID: InputFaults = InputFaults(1 << 7);
    /// A sensor stamp lies further in the future than its timeout; the message was dropped.
    pub const STAMP_IN_FUTURE: InputFaults = InputFaults(1 << 8);

    /// No fault.
    pub const fn empty() -> Self {
        InputFaults(0)
    }
    /// True when every bit of `other` is set.
    pub const fn contains(self, other: InputFaults) -> bool {
        self.0 & other.0 == other.0
    }
    /// True when any bit of `other` is set.
    pub const fn intersects(self, other: InputFaults) -> bool {
        self.0 & other.0 != 0
    }
    /// Sets the bits of `other`.
    pub fn insert(&mut self, other: InputFaults) {
        self.0 |= other.0;
    }
}

/// One obstacle as reported in the outputs (robot frame).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ObstacleReport {
    /// Centre, forward (m).
    pub x_m: f64,
    /// Centre, leftward (m).
    pub y_m: f64,
    /// Danger-circle radius (m), §3.2.
    pub danger_radius_m: f64,
    /// Largest cluster diameter from rotating calipers (m).
    pub diameter_m: f64,
    /// Scan points in the cluster.
    pub point_count: u32,
}

/// One passable interval (robot frame, CCW from `start_rad` to `end_rad`), Eq. (12).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct IntervalReport {
    /// First passable direction (rad).
    pub start_rad: f64,
    /// Last passable direction (rad).
    pub end_rad: f64,
}

/// What the vision pipeline saw in the newest fresh frame (§4).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct VisionDiagnostics {
    /// A fresh, valid frame stands behind these numbers.
    pub valid: bool,
    /// The guide track was segmented.
    pub track_found: bool,
    /// Otsu threshold on the H channel (Eq. 24), normalised to [0, 1].
    pub hue_threshold: f64,
    /// The camera model projected the track to the ground: `lateral_offset_m` and
    /// `track_angle_rad` are meaningful (Eq. 15-18 can be used).
    pub geometry_valid: bool,
    /// Track pixels after erosion.
    pub track_pixels: u64,
    /// PCLeft of Eq. (26): mean track pixels left of the seed column over the scan lines.
    pub pc_left: f64,
    /// PCRight of Eq. (26).
    pub pc_right: f64,
    /// Fuzzy speed output v (m/s), Table 3.
    pub v_vis_mps: f64,
    /// Fuzzy angle output θ (deg), Table 3.
    pub theta_vis_deg: f64,
    /// Lateral offset of the robot from the track centre line (m, + left), τ_rows of Eq. (13).
    pub lateral_offset_m: f64,
    /// Track direction in the robot frame (rad, CCW), β_rows of Eq. (15).
    pub track_angle_rad: f64,
}

/// Everything one step produces. Reuse one `Outputs` across steps: its vectors keep their
/// capacity, so [`Controller::step_into`] does not allocate after warm-up.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Outputs {
    /// The step's time (µs), copied from the inputs.
    pub time_us: i64,
    /// Forward speed command (m/s).
    pub v_mps: f64,
    /// Yaw-rate command (rad/s, CCW).
    pub omega_radps: f64,
    /// Left wheel speed (rad/s).
    pub wheel_left_radps: f64,
    /// Right wheel speed (rad/s).
    pub wheel_right_radps: f64,
    /// Left wheel speed (r/min), as Figure 15 plots it.
    pub wheel_left_rpm: f64,
    /// Right wheel speed (r/min).
    pub wheel_right_rpm: f64,
    /// Who drives.
    pub mode: Mode,
    /// Why.
    pub reason: Reason,
    /// Problems with the inputs.
    pub faults: InputFaults,
    /// Safety rules that acted.
    pub safety: SafetyFlags,
    /// Direction chosen by the LiDAR planner (rad, robot frame), if any.
    pub lidar_direction_rad: Option<f64>,
    /// Obstacles of the newest fresh scan.
    pub obstacles: Vec<ObstacleReport>,
    /// Passable intervals of the newest fresh scan.
    pub intervals: Vec<IntervalReport>,
    /// Vision diagnostics of the newest fresh frame.
    pub vision: VisionDiagnostics,
}

fn hex(out: &mut String, v: f64) {
    let _ = write!(out, " {:016x}", v.to_bits());
}

impl Outputs {
    /// Appends one canonical text line (every float as the hex of its bits) to `out`. This line
    /// is what the determinism tests compare, and what `examples/c/agrinav_example.c` and the
    /// Python ctypes test print, so the three paths can be compared bit for bit.
    pub fn write_canonical_line(&self, out: &mut String) {
        let _ = write!(
            out,
            "t={} mode={} reason={} faults={:x} safety={:x}",
            self.time_us, self.mode as u32, self.reason as u32, self.faults.0, self.safety.0
        );
        for v in [
            self.v_mps,
            self.omega_radps,
            self.wheel_left_radps,
            self.wheel_right_radps,
            self.wheel_left_rpm,
            self.wheel_right_rpm,
        ] {
            hex(out, v);
        }
        match self.lidar_direction_rad {
            Some(d) => hex(out, d),
            None => out.push_str(" -"),
        }
        let _ = write!(out, " obs={}", self.obstacles.len());
        for o in &self.obstacles {
            for v in [o.x_m, o.y_m, o.danger_radius_m, o.diameter_m] {
                hex(out, v);
            }
            let _ = write!(out, " {}", o.point_count);
        }
        let _ = write!(out, " int={}", self.intervals.len());
        for i in &self.intervals {
            hex(out, i.start_rad);
            hex(out, i.end_rad);
        }
        let d = &self.vision;
        let _ = write!(
            out,
            " vis={} {} {} {}",
            d.valid as u32, d.track_found as u32, d.geometry_valid as u32, d.track_pixels
        );
        for v in [
            d.pc_left,
            d.pc_right,
            d.hue_threshold,
            d.v_vis_mps,
            d.theta_vis_deg,
            d.lateral_offset_m,
            d.track_angle_rad,
        ] {
            hex(out, v);
        }
        out.push('\n');
    }
}

/// The step function's memory between steps, apart from the arbiter's and safety layer's.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct StepState {
    /// Time of the previous step (µs); `None` before the first.
    pub last_time_us: Option<i64>,
    /// Stamp of the newest valid scan (µs).
    pub scan_stamp_us: Option<i64>,
    /// Stamp of the newest valid frame (µs).
    pub frame_stamp_us: Option<i64>,
    /// LiDAR result of the newest valid scan.
    pub lidar: LidarSummaryState,
    /// Obstacles of the newest valid scan.
    pub obstacles: Vec<ObstacleReport>,
    /// Passable intervals of the newest valid scan.
    pub intervals: Vec<IntervalReport>,
    /// Vision result of the newest valid frame.
    pub vision: VisionDiagnostics,
    /// Heading θ_v,k (rad) in the controller's own odometry frame, integrated with Eq. (14)
    /// from the measured yaw rate (or, without odometry, the commanded one).
    pub heading_rad: f64,
    /// θ when the newest valid scan was processed: directions the planner gave then are turned
    /// into the current robot frame with it.
    pub heading_at_scan_rad: f64,
    /// β_rows of the newest frame with track geometry, in the odometry frame (rad).
    pub track_angle_odom_rad: Option<f64>,
    /// The last β_rows ever seen, in the odometry frame (rad): kept when the track leaves the
    /// view (as it does while the robot swerves round an obstacle), so that the avoidance
    /// planner keeps aiming along the track instead of along wherever the robot points now.
    #[serde(default)]
    pub last_track_angle_odom_rad: Option<f64>,
    /// A point of the last seen track centre line in the odometry frame (m): with
    /// `last_track_angle_odom_rad` it fixes the line the robot returns to after avoiding.
    #[serde(default)]
    pub last_track_point_odom_m: Option<[f64; 2]>,
    /// Dead-reckoned position in the odometry frame (m), integrated from v and θ each step.
    #[serde(default)]
    pub odom_xy_m: [f64; 2],
    /// τ_rows of that frame (m, + = track centre line on the left).
    pub track_offset_m: f64,
    /// The navigation point C of that frame (Fig. 7) in the odometry frame (m); `None` while no
    /// track is in view.
    #[serde(default)]
    pub nav_point_odom_m: Option<[f64; 2]>,
    /// Yaw rate commanded last step (rad/s), the fallback for Eq. (14) without odometry.
    pub last_omega_radps: f64,
    /// The VFH+ planner's previous direction (state of the LiDAR pipeline).
    pub planner_previous_rad: Option<f64>,
    /// Mean filtered H of the track class in the newest frame with a track (state of the vision
    /// pipeline: the memory of `track_polarity = auto`).
    #[serde(default)]
    pub track_hue_level: Option<f64>,
    /// Steps run.
    pub steps: u64,
}

/// The parts of a LiDAR result the arbiter and safety layer use (serialisable copy).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct LidarSummaryState {
    /// See [`LidarSummary::nearest_ahead_m`].
    pub nearest_ahead_m: Option<f64>,
    /// See [`LidarSummary::direction_rad`].
    pub direction_rad: Option<f64>,
    /// Planner speed for the chosen direction (m/s); 0 when it turns on the spot.
    pub speed_mps: f64,
}

/// The whole controller state: what FMI's get/set FMU state and replays save and restore.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ControllerState {
    /// Step bookkeeping, the newest sensor results and the heading.
    pub step: StepState,
    /// The mode arbiter's memory.
    pub arbiter: ArbiterState,
    /// The safety layer's memory.
    pub safety: SafetyState,
    /// The LiDAR pose the pipeline is built for (`None`: the `[lidar]` config's).
    pub lidar_pose: Option<SensorPose>,
}

/// The controller: create once from a [`Config`], then call [`Controller::step_into`] (or
/// [`Controller::step`]) at the configured period.
#[derive(Debug, Clone)]
pub struct Controller {
    cfg: Config,
    lidar: LidarPipeline,
    /// The LiDAR pose `lidar` was built for; `None`: the config's calibrated pose.
    lidar_pose: Option<SensorPose>,
    vision: VisionPipeline,
    arbiter: Arbiter,
    safety: Safety,
    state: StepState,
    /// A frame whose vision work [`Controller::prepare_frame`] did ahead of the next step.
    prepared: Option<PreparedFrame>,
}

/// What [`Controller::prepare_frame`] leaves for the next step: the frame's stamp and whether
/// the vision pipeline accepted it (its result waits in the pipeline).
#[derive(Debug, Clone, Copy, PartialEq)]
struct PreparedFrame {
    stamp_us: i64,
    ok: bool,
}

impl Controller {
    /// A controller for `cfg` (validated again here, so a hand-built config cannot slip by).
    pub fn new(cfg: Config) -> Result<Controller, ConfigError> {
        cfg.validate("")?;
        Ok(Controller {
            lidar: LidarPipeline::new(&cfg),
            lidar_pose: None,
            vision: VisionPipeline::new(&cfg),
            arbiter: Arbiter::new(&cfg.arbiter),
            safety: Safety::new(&cfg),
            state: StepState::default(),
            prepared: None,
            cfg,
        })
    }

    /// The configuration this controller runs with.
    pub fn config(&self) -> &Config {
        &self.cfg
    }

    /// The eroded track mask (Eq. 25; 1 = track, 0 = ground, row-major `width·height`) of the
    /// newest camera frame the vision pipeline accepted, as `(width, height, pixels)`; `None`
    /// before the first one. Read-only, for viewers (the ROS node's mono8 mask topic).
    pub fn track_mask(&self) -> Option<(u32, u32, &[u8])> {
        self.vision.eroded_mask_view()
    }

    /// Forgets all history, as if just created (buffers keep their capacity).
    pub fn reset(&mut self) {
        self.set_lidar_pose(None);
        self.lidar.reset();
        self.vision.set_track_level(None);
        self.arbiter.reset();
        self.safety.reset();
        self.state = StepState::default();
        self.prepared = None;
    }

    /// Runs the vision pipeline on a frame now, between steps, and hands its result to the next
    /// step as if the frame had come in that step's [`Inputs::frame`] (same checks, same faults,
    /// same outputs). A message loop calls this when a frame arrives, so that the step a scan
    /// triggers only does the LiDAR work: scan-in to command-out latency then excludes the
    /// camera's. A later frame replaces an earlier unstepped one, as a newer frame in `Inputs`
    /// would; a step with its own `Inputs::frame` discards it. Not part of snapshots: take
    /// them after a step.
    pub fn prepare_frame(&mut self, frame: &FrameView<'_>) {
        let ok = self.vision.process(frame).is_ok();
        self.prepared = Some(PreparedFrame {
            stamp_us: frame.stamp_us,
            ok,
        });
    }

    /// A copy of the whole state (serde-serialisable), for FMI get-state and replays. The
    /// pipelines' buffers are not state: they are rewritten by every scan and frame.
    pub fn snapshot(&self) -> ControllerState {
        let mut step = self.state.clone();
        step.planner_previous_rad = self.lidar.previous_direction_rad();
        step.track_hue_level = self.vision.track_level();
        ControllerState {
            step,
            arbiter: self.arbiter.state.clone(),
            safety: self.safety.state,
            lidar_pose: self.lidar_pose,
        }
    }

    /// Restores a state taken with [`Controller::snapshot`] (from a controller of the same config).
    pub fn restore(&mut self, state: &ControllerState) {
        self.set_lidar_pose(state.lidar_pose);
        self.state.clone_from(&state.step);
        self.lidar
            .set_previous_direction_rad(state.step.planner_previous_rad);
        self.vision.set_track_level(state.step.track_hue_level);
        self.arbiter.state.clone_from(&state.arbiter);
        self.safety.state = state.safety;
    }

    /// Runs one step and returns fresh outputs (allocates; see [`Controller::step_into`]).
    pub fn step(&mut self, inputs: &Inputs<'_>) -> Outputs {
        let mut out = Outputs::default();
        self.step_into(inputs, &mut out);
        out
    }

    /// Runs one step, writing into `out` (all fields overwritten; vectors reuse their capacity).
    pub fn step_into(&mut self, inputs: &Inputs<'_>, out: &mut Outputs) {
        let mut faults = InputFaults::empty();
        // The frame of this step, or the one prepared since the last step: (stamp, accepted).
        // The pipeline runs on every frame first (also one this step then refuses), so that
        // `prepare_frame` and `Inputs::frame` give identical results.
        let prepared = self.prepared.take();
        let frame = match &inputs.frame {
            Some(f) => Some((f.stamp_us, self.vision.process(f).is_ok())),
            None => prepared.map(|p| (p.stamp_us, p.ok)),
        };
        out.time_us = inputs.time_us;
        if self
            .state
            .last_time_us
            .is_some_and(|last| inputs.time_us < last)
        {
            // Time ran backwards: run nothing, change no state but the command, stand still.
            faults.insert(InputFaults::TIME_BACKWARDS);
            self.write_stopped(out, faults);
            return;
        }
        let dt_s = match self.state.last_time_us {
            Some(last) => (inputs.time_us - last) as f64 * 1e-6,
            None => 0.0,
        };
        self.state.last_time_us = Some(inputs.time_us);
        self.state.steps = self.state.steps.wrapping_add(1);

        // Eq. (14): dead-reckon the heading over the last period with the measured yaw rate
        // θ_A of Eq. (13), or the rate we commanded when the robot reports none.
        let odometry = inputs
            .odometry
            .filter(|o| o.v_mps.is_finite() && o.yaw_rate_radps.is_finite());
        if inputs.odometry.is_some() && odometry.is_none() {
            faults.insert(InputFaults::ODOMETRY_INVALID);
        }
        let yaw_rate = odometry.map_or(self.state.last_omega_radps, |o| o.yaw_rate_radps);
        let v_mps = odometry.map_or(self.safety.state.last_v_mps, |o| o.v_mps);
        let heading_before = self.state.heading_rad;
        self.state.heading_rad = eq14_dead_reckoning(self.state.heading_rad, yaw_rate, dt_s);
        // Position by the same dead reckoning (midpoint heading), only to remember where the
        // track was while it is out of the camera's view.
        let mid = 0.5 * (heading_before + self.state.heading_rad);
        self.state.odom_xy_m[0] += v_mps * dt_s * mid.cos();
        self.state.odom_xy_m[1] += v_mps * dt_s * mid.sin();

        let mut malformed = false;
        if let Some(scan) = &inputs.scan {
            if stamp_in_future(
                inputs.time_us,
                scan.scan.stamp_us,
                self.cfg.safety.scan_timeout_s,
            ) {
                faults.insert(InputFaults::STAMP_IN_FUTURE);
            } else if !self.process_scan(scan) {
                faults.insert(InputFaults::SCAN_INVALID);
                malformed = true;
            }
        }
        if let Some((stamp_us, ok)) = frame {
            if stamp_in_future(inputs.time_us, stamp_us, self.cfg.safety.camera_timeout_s) {
                faults.insert(InputFaults::STAMP_IN_FUTURE);
            } else if ok {
                self.apply_vision(stamp_us);
            } else {
                faults.insert(InputFaults::CAMERA_INVALID);
                malformed = true;
            }
        }

        let age = |stamp: Option<i64>| stamp.map(|s| (inputs.time_us - s).max(0) as f64 * 1e-6);
        let scan_age_s = age(self.state.scan_stamp_us);
        let camera_age_s = age(self.state.frame_stamp_us);
        let scan_fresh = self.cfg.safety.scan_fresh(scan_age_s);
        let camera_fresh = self.cfg.safety.camera_fresh(camera_age_s);
        match scan_age_s {
            None => faults.insert(InputFaults::SCAN_MISSING),
            Some(_) if !scan_fresh => faults.insert(InputFaults::SCAN_STALE),
            _ => {}
        }
        match camera_age_s {
            None => faults.insert(InputFaults::CAMERA_MISSING),
            Some(_) if !camera_fresh => faults.insert(InputFaults::CAMERA_STALE),
            _ => {}
        }

        let lidar = scan_fresh.then_some(LidarSummary {
            nearest_ahead_m: self.state.lidar.nearest_ahead_m,
            direction_rad: self.state.lidar.direction_rad,
        });
        let vision = camera_fresh.then_some(VisionSummary {
            track_found: self.state.vision.track_found,
        });
        let decision = self.arbiter.decide(lidar.as_ref(), vision.as_ref());
        let (v_cmd, w_cmd) = self.command(decision.mode);
        let safe = self.safety.apply(&SafetyInput {
            decision,
            v_mps: v_cmd,
            omega_radps: w_cmd,
            scan_age_s,
            camera_age_s,
            nearest_ahead_m: self.state.lidar.nearest_ahead_m,
            input_fault: false,
            dt_s: if self.state.steps == 1 {
                self.cfg.step.period_s
            } else {
                dt_s
            },
        });
        let (mode, reason) = if malformed && matches!(safe.mode, Mode::Stop) {
            // A stop that a malformed input caused or shares: report it as a fault.
            (Mode::Fault, Reason::InvalidInput)
        } else {
            (safe.mode, safe.reason)
        };
        self.state.last_omega_radps = safe.omega_radps;
        out.v_mps = safe.v_mps;
        out.omega_radps = safe.omega_radps;
        self.write_wheels(out);
        out.mode = mode;
        out.reason = reason;
        out.faults = faults;
        out.safety = safe.flags;
        if scan_fresh {
            out.lidar_direction_rad = self.state.lidar.direction_rad;
            out.obstacles.clone_from(&self.state.obstacles);
            out.intervals.clone_from(&self.state.intervals);
        } else {
            out.lidar_direction_rad = None;
            out.obstacles.clear();
            out.intervals.clear();
        }
        out.vision = if camera_fresh {
            self.state.vision
        } else {
            VisionDiagnostics::default()
        };
    }

    /// Rebuilds the LiDAR pipeline when the sensor pose changes (expected once at most: a pose
    /// is a property of the robot). The VFH+ memory survives the rebuild.
    fn set_lidar_pose(&mut self, pose: Option<SensorPose>) {
        if pose == self.lidar_pose {
            return;
        }
        let previous = self.lidar.previous_direction_rad();
        let mut cfg = self.cfg.clone();
        if let Some(p) = pose {
            cfg.lidar.pose_x_m = p.x_m;
            cfg.lidar.pose_y_m = p.y_m;
            cfg.lidar.pose_yaw_rad = p.yaw_rad;
        }
        self.lidar = LidarPipeline::new(&cfg);
        self.lidar.set_previous_direction_rad(previous);
        self.lidar_pose = pose;
    }

    /// Runs the LiDAR pipeline on a new scan and keeps its result; false if it was refused.
    fn process_scan(&mut self, scan: &ScanInput<'_>) -> bool {
        if let Some(p) = scan.sensor_pose {
            if !(p.x_m.is_finite() && p.y_m.is_finite() && p.yaw_rad.is_finite()) {
                return false;
            }
            // Identical to the config's calibrated pose: no need for a second pipeline.
            let l = &self.cfg.lidar;
            let same = p.x_m == l.pose_x_m && p.y_m == l.pose_y_m && p.yaw_rad == l.pose_yaw_rad;
            self.set_lidar_pose(if same { None } else { Some(p) });
        } else {
            self.set_lidar_pose(None);
        }
        let heading = self.state.heading_rad;
        // The planner's target: the guide track's direction when we know it (§3.3.1 plans
        // "according to the distribution of obstacles ... on the guiding track"), else ahead.
        let target_rad = avoidance_target_rad(&self.state, heading, self.cfg.planner.lookahead_m);
        let req = PlannerRequest {
            target_rad,
            rotation_since_last_rad: wrap_angle_rad(heading - self.state.heading_at_scan_rad),
        };
        let Ok(o) = self.lidar.process(&scan.scan, &req) else {
            return false;
        };
        let st = &mut self.state;
        st.scan_stamp_us = Some(scan.scan.stamp_us);
        st.heading_at_scan_rad = heading;
        st.lidar = LidarSummaryState {
            nearest_ahead_m: o.nearest_ahead_m,
            direction_rad: o.direction_rad,
            speed_mps: o.speed_mps,
        };
        st.obstacles.clear();
        st.obstacles
            .extend(o.obstacles.iter().map(|b| ObstacleReport {
                x_m: b.center.x,
                y_m: b.center.y,
                danger_radius_m: b.danger_radius_m,
                diameter_m: b.diameter_m,
                point_count: u32::try_from(b.point_count).unwrap_or(u32::MAX),
            }));
        st.intervals.clear();
        st.intervals
            .extend(o.intervals.iter().map(|i| IntervalReport {
                start_rad: i.start_rad,
                end_rad: i.end_rad,
            }));
        true
    }

    /// Keeps the vision pipeline's result of the frame stamped `stamp_us` (just processed).
    fn apply_vision(&mut self, stamp_us: i64) {
        let o = self.vision.outcome();
        let st = &mut self.state;
        st.frame_stamp_us = Some(stamp_us);
        st.vision = VisionDiagnostics {
            valid: true,
            track_found: o.track_found,
            geometry_valid: o.geometry_valid,
            hue_threshold: o.hue_threshold,
            track_pixels: o.track_pixels,
            pc_left: o.pc_left,
            pc_right: o.pc_right,
            v_vis_mps: o.v_vis,
            theta_vis_deg: o.theta_vis_deg,
            lateral_offset_m: o.lateral_offset_m,
            track_angle_rad: o.track_angle_rad,
        };
        if o.track_found && o.geometry_valid {
            st.track_angle_odom_rad = Some(wrap_angle_rad(st.heading_rad + o.track_angle_rad));
            st.last_track_angle_odom_rad = st.track_angle_odom_rad;
            // R(θ)·(0, τ): the line's point beside the robot (τ > 0: line on the left).
            let (sin_h, cos_h) = st.heading_rad.sin_cos();
            st.last_track_point_odom_m = Some([
                st.odom_xy_m[0] - sin_h * o.lateral_offset_m,
                st.odom_xy_m[1] + cos_h * o.lateral_offset_m,
            ]);
            st.track_offset_m = o.lateral_offset_m;
            st.nav_point_odom_m = o.nav_point_m.map(|c| {
                [
                    st.odom_xy_m[0] + cos_h * c[0] - sin_h * c[1],
                    st.odom_xy_m[1] + sin_h * c[0] + cos_h * c[1],
                ]
            });
        } else if !o.track_found {
            st.track_angle_odom_rad = None;
            st.nav_point_odom_m = None;
        }
    }

    /// The command (v, ω) before the safety layer for the arbiter's mode.
    ///
    /// Track (α_rows = 1): v is the fuzzy controller's v (Eq. 29); ω steers towards the
    /// navigation point C of the newest frame (Eq. 16, C measured on the centre line, see
    /// `track_geometry::navigation_point`), kept in the odometry frame so that the robot's motion
    /// since the frame is accounted for (the role of Eq. 17's `v Δt`), with the pure-pursuit law
    /// of `control::heading::eq18_pursuit_yaw_rate` (our reading of Eq. 15/18, see there).
    /// Without ground geometry (no camera model fit) the fuzzy angle θ (Table 3) steers instead,
    /// turning there in one period. Avoid (α_rows = 0): Eq. (14) with the yaw rate that turns
    /// the robot to the planner's direction in one period, at the planner's speed. Both are then
    /// limited by the safety layer.
    fn command(&self, mode: Mode) -> (f64, f64) {
        let st = &self.state;
        let period = self.cfg.step.period_s;
        match mode {
            Mode::Track => {
                let v_vis = if st.vision.track_found {
                    st.vision.v_vis_mps
                } else {
                    0.0
                };
                let omega = match st.nav_point_odom_m {
                    Some(c) => {
                        let (dx, dy) = (c[0] - st.odom_xy_m[0], c[1] - st.odom_xy_m[1]);
                        let alpha = wrap_angle_rad(dy.atan2(dx) - st.heading_rad);
                        eq18_pursuit_yaw_rate(v_vis, alpha, dx.hypot(dy))
                    }
                    None if st.vision.track_found => {
                        (st.vision.theta_vis_deg - 90.0).to_radians() / period
                    }
                    None => 0.0,
                };
                (v_vis, omega)
            }
            Mode::Avoid => {
                let Some(d) = st.lidar.direction_rad else {
                    return (0.0, 0.0);
                };
                // The direction was planned in the robot frame of the scan; turn it into ours.
                let turn = wrap_angle_rad(d - (st.heading_rad - st.heading_at_scan_rad));
                (st.lidar.speed_mps, turn / period)
            }
            Mode::Stop | Mode::Fault => (0.0, 0.0),
        }
    }

    fn write_wheels(&self, out: &mut Outputs) {
        let c = &self.cfg.control;
        let w = wheel_speeds(out.v_mps, out.omega_radps, c.wheel_radius_m, c.track_m);
        out.wheel_left_radps = w.left_rad_s;
        out.wheel_right_radps = w.right_rad_s;
        out.wheel_left_rpm = w.left_rpm;
        out.wheel_right_rpm = w.right_rpm;
    }

    fn write_stopped(&mut self, out: &mut Outputs, faults: InputFaults) {
        self.safety.reset();
        self.state.last_omega_radps = 0.0;
        out.v_mps = 0.0;
        out.omega_radps = 0.0;
        self.write_wheels(out);
        out.mode = Mode::Fault;
        out.reason = Reason::InvalidInput;
        out.faults = faults;
        out.safety = SafetyFlags::STOP_INPUT_FAULT;
        out.lidar_direction_rad = None;
        out.obstacles.clear();
        out.intervals.clear();
        out.vision = VisionDiagnostics::default();
    }
}

/// The avoidance planner's target direction in the robot frame (rad).
///
/// §3.3.1 plans "according to the distribution of obstacles ... on the guiding track", so the
/// target is the track: along β_rows while the camera sees it; once it is out of view (the robot
/// is swerving round an obstacle), a carrot `lookahead_m` ahead on the last seen centre line,
/// pure-pursuit style, so that the robot comes back onto the track and the camera can re-acquire
/// it. Without any track seen yet, straight ahead. The paper does not say how the robot returns;
/// this is our choice.
fn avoidance_target_rad(st: &StepState, heading_rad: f64, lookahead_m: f64) -> f64 {
    if let Some(beta) = st.track_angle_odom_rad {
        return wrap_angle_rad(beta - heading_rad);
    }
    match (st.last_track_angle_odom_rad, st.last_track_point_odom_m) {
        (Some(beta), Some(p)) => {
            let (dy, dx) = beta.sin_cos();
            let (rx, ry) = (st.odom_xy_m[0] - p[0], st.odom_xy_m[1] - p[1]);
            let along = rx * dx + ry * dy;
            let carrot = [
                p[0] + (along + lookahead_m) * dx,
                p[1] + (along + lookahead_m) * dy,
            ];
            let bearing = (carrot[1] - st.odom_xy_m[1]).atan2(carrot[0] - st.odom_xy_m[0]);
            wrap_angle_rad(bearing - heading_rad)
        }
        (Some(beta), None) => wrap_angle_rad(beta - heading_rad),
        _ => 0.0,
    }
}

/// True when a sensor stamp lies further ahead of the step time than the sensor's timeout.
fn stamp_in_future(now_us: i64, stamp_us: i64, timeout_s: f64) -> bool {
    (stamp_us.saturating_sub(now_us)) as f64 * 1e-6 > timeout_s
}
