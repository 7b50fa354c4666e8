//! The controller as an FMU model: ports, and one call of [`Controller::step_into`] per
//! communication step. No control logic lives here; this file only moves values between the
//! FMI value stores and the controller's [`Inputs`]/[`Outputs`].
//!
//! Port list (FMI 2.0; FMI 3.0 differs where noted):
//! - parameters: `config.toml` (String, fixed: a whole TOML config, empty = defaults);
//!   `config.<section>.<key>` (tunable) for every numeric and boolean leaf of the default
//!   [`Config`], overriding `config.toml` when set to a value other than its start value;
//!   `scan.range_min`, `scan.range_max`, `scan.pose.given` (false: the config's calibrated
//!   LiDAR pose), `scan.pose.x`, `scan.pose.y`, `scan.pose.yaw`.
//! - inputs: `scan.valid` (a new scan this step), `scan.range[i]` i = 0..N-1 (FMI 3: one
//!   `Float64` array `scan.range` with `Dimension N`), `scan.angle_min`, `scan.angle_increment`;
//!   `odometry.valid`, `odometry.v`, `odometry.yaw_rate`; the camera frame the ASAM OSMP way,
//!   `camera.base.lo`, `camera.base.hi`, `camera.size` (pointer and length in the master's
//!   process; size 0 = no frame) (FMI 3: a `Binary` `camera.frame`, empty = no frame), plus
//!   `camera.width`, `camera.height`, `camera.stride`, `camera.format` (0 gray8, 1 rgb8, 2 bgr8,
//!   3 rgba8, 4 bgra8).
//! - outputs: `v`, `omega`, `wheel.left`, `wheel.right`, `wheel.left_rpm`, `wheel.right_rpm`,
//!   `mode`, `reason`, `faults`, `safety`, `lidar.direction_valid`, `lidar.direction`,
//!   `obstacles.count`, `obstacle[k].x|y|radius` k = 0..K-1 (FMI 3: arrays `obstacle.x|y|radius`),
//!   `vision.valid`, `vision.track_found`, `vision.geometry_valid`, `vision.lateral_offset`, `vision.track_angle`,
//!   `vision.pc_left`, `vision.pc_right`.
//!
//! Timing: `doStep(t, h)` runs the controller at time `t` (µs = round(t·10⁶)) on the inputs set
//! for `t`; scan and frame stamps are `t`. The outputs hold that command for `[t, t+h)`.
//! Outputs change only in `doStep`, so none depends directly on an input: every output declares
//! `dependencies=""` (no direct feedthrough), which also keeps OMSimulator's set-up fast.

use super::ffi::osmp_bytes;
use super::model::{Model, ModelError};
use super::ports::{FmiVersion, PortList, PortSpec, PortType, Slot, Start, Variability};
use super::sensor_ports::{SensorPorts, Side, add_sensor_ports};
use super::values::{ByteReader, ByteWriter, Values};
use agrinav_controller::Config;
use agrinav_controller::lidar::ScanView;
use agrinav_controller::step::recording::pixel_format_from_code;
use agrinav_controller::step::{
    Controller, ControllerState, Inputs, Odometry, Outputs, ScanInput, SensorPose,
};
use agrinav_controller::vision::FrameView;

/// Packaging choices that shape the port list.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// Beams per scan (N).
    pub beams: usize,
    /// Obstacles reported (K).
    pub obstacles: usize,
}

impl Default for Layout {
    fn default() -> Self {
        Layout {
            beams: 720,
            obstacles: 8,
        }
    }
}

/// Most beams a packaged FMU may declare.
pub const MAX_BEAMS: usize = 20_000;
/// Most obstacles a packaged FMU may report.
pub const MAX_OBSTACLES: usize = 64;

/// A numeric or boolean leaf of the default configuration, exposed as a parameter.
#[derive(Debug, Clone, PartialEq)]
struct ConfigLeaf {
    key: String,
    slot: Slot,
}

#[derive(Debug, Clone, Copy)]
struct Ports {
    config_toml: Slot,
    range_min: Slot,
    range_max: Slot,
    pose_given: Slot,
    pose: [Slot; 3],
    /// The inputs the plant FMU's outputs feed, by name.
    s: SensorPorts,
    v: Slot,
    omega: Slot,
    wheels: [Slot; 4],
    mode: Slot,
    reason: Slot,
    faults: Slot,
    safety: Slot,
    dir_valid: Slot,
    dir: Slot,
    obs_count: Slot,
    /// FMI 2: K scalars each, consecutive in the Real store; FMI 3: one array each.
    obs: [Slot; 3],
    vis_valid: Slot,
    vis_found: Slot,
    vis_geom: Slot,
    vis_offset: Slot,
    vis_angle: Slot,
    vis_pc: [Slot; 2],
}

/// The controller model behind `agrinav.fmu`.
pub struct ControllerModel {
    version: FmiVersion,
    layout: Layout,
    p: Ports,
    leaves: Vec<ConfigLeaf>,
    /// Start values of the config leaves (the default config), to tell "set" from "left alone".
    leaf_starts: Values,
    controller: Controller,
    out: Outputs,
    ranges_buf: Vec<f32>,
}

/// Walks the default config's TOML table: (dotted key, value) for numeric and boolean leaves.
fn config_leaves() -> Vec<(String, toml::Value)> {
    fn walk(prefix: &str, t: &toml::Table, out: &mut Vec<(String, toml::Value)>) {
        for (k, v) in t {
            let key = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match v {
                toml::Value::Table(sub) => walk(&key, sub, out),
                toml::Value::Float(_) | toml::Value::Boolean(_) => out.push((key, v.clone())),
                toml::Value::Integer(i) if i32::try_from(*i).is_ok() => out.push((key, v.clone())),
                _ => {}
            }
        }
    }
    let mut out = Vec::new();
    if let Ok(t) = toml::Table::try_from(Config::default()) {
        walk("", &t, &mut out);
    }
    out
}

fn slot_of(ports: &PortList, vr: u32) -> Slot {
    *ports.slot(vr).expect("VR just added")
}

/// Builds the port list and the slot table together (one source for both).
fn build(
    version: FmiVersion,
    layout: &Layout,
) -> Result<(PortList, Ports, Vec<ConfigLeaf>), ModelError> {
    if layout.beams == 0 || layout.beams > MAX_BEAMS {
        return Err(ModelError::Parameter(format!(
            "beams must be in 1..={MAX_BEAMS}, got {}",
            layout.beams
        )));
    }
    if layout.obstacles > MAX_OBSTACLES {
        return Err(ModelError::Parameter(format!(
            "obstacles must be <= {MAX_OBSTACLES}, got {}",
            layout.obstacles
        )));
    }
    let fmi3 = version == FmiVersion::Fmi3;
    let mut l = PortList::new(version);
    let add = |l: &mut PortList, spec: PortSpec| -> Result<Slot, ModelError> {
        let vr = l.add(spec)?;
        Ok(slot_of(l, vr))
    };
    let real = |x: f64| Start::Real(vec![x]);
    let int = |x: i32| Start::Integer(vec![x]);
    let boolean = |x: bool| Start::Boolean(vec![x]);
    let par = |name: &str, start: Start, d: &str| {
        PortSpec::parameter(name, Variability::Tunable, start, d)
    };

    let config_toml = add(
        &mut l,
        PortSpec::parameter(
            "config.toml",
            Variability::Fixed,
            Start::String(String::new()),
            "Whole controller configuration as TOML (empty: defaults); config.* parameters override it",
        ),
    )?;
    let mut leaves = Vec::new();
    for (key, v) in config_leaves() {
        let start = match v {
            toml::Value::Float(x) => real(x),
            toml::Value::Integer(i) => int(i as i32),
            toml::Value::Boolean(b) => boolean(b),
            _ => continue,
        };
        let slot = add(
            &mut l,
            par(&format!("config.{key}"), start, &format!("Config `{key}`")),
        )?;
        leaves.push(ConfigLeaf { key, slot });
    }
    let range_min = add(
        &mut l,
        par(
            "scan.range_min",
            real(0.05),
            "Smallest valid range (RPLIDAR S2: 0.05 m)",
        )
        .unit("m"),
    )?;
    let range_max = add(
        &mut l,
        par(
            "scan.range_max",
            real(30.0),
            "Largest valid range (RPLIDAR S2: 30 m)",
        )
        .unit("m"),
    )?;
    let pose_given = add(
        &mut l,
        par(
            "scan.pose.given",
            boolean(false),
            "Use scan.pose.* instead of the calibrated [lidar] pose of the config (Eq. 4)",
        ),
    )?;
    let pose = [
        add(
            &mut l,
            par(
                "scan.pose.x",
                real(0.0),
                "LiDAR forward offset on the robot",
            )
            .unit("m"),
        )?,
        add(
            &mut l,
            par(
                "scan.pose.y",
                real(0.0),
                "LiDAR leftward offset on the robot",
            )
            .unit("m"),
        )?,
        add(
            &mut l,
            par("scan.pose.yaw", real(0.0), "LiDAR yaw on the robot (CCW)").unit("rad"),
        )?,
    ];

    let sensors = add_sensor_ports(&mut l, layout.beams, Side::Input)?;
    let v = add(
        &mut l,
        PortSpec::output("v", real(0.0), "Forward speed command").unit("m/s"),
    )?;
    let omega = add(
        &mut l,
        PortSpec::output("omega", real(0.0), "Yaw-rate command (CCW)").unit("rad/s"),
    )?;
    let wheels = [
        add(
            &mut l,
            PortSpec::output("wheel.left", real(0.0), "Left wheel speed").unit("rad/s"),
        )?,
        add(
            &mut l,
            PortSpec::output("wheel.right", real(0.0), "Right wheel speed").unit("rad/s"),
        )?,
        add(
            &mut l,
            PortSpec::output("wheel.left_rpm", real(0.0), "Left wheel speed").unit("r/min"),
        )?,
        add(
            &mut l,
            PortSpec::output("wheel.right_rpm", real(0.0), "Right wheel speed").unit("r/min"),
        )?,
    ];
    let mode = add(
        &mut l,
        PortSpec::output("mode", int(2), "0 track, 1 avoid, 2 stop, 3 fault"),
    )?;
    let reason = add(
        &mut l,
        PortSpec::output(
            "reason",
            int(7),
            "Why the mode was chosen (agrinav.h AGRINAV_REASON_*)",
        ),
    )?;
    let faults = add(
        &mut l,
        PortSpec::output(
            "faults",
            int(0),
            "Input fault bits (agrinav.h AGRINAV_FAULT_*)",
        ),
    )?;
    let safety = add(
        &mut l,
        PortSpec::output(
            "safety",
            int(0),
            "Safety rules that acted (agrinav.h AGRINAV_SAFETY_*)",
        ),
    )?;
    let dir_valid = add(
        &mut l,
        PortSpec::output(
            "lidar.direction_valid",
            boolean(false),
            "The LiDAR planner chose a direction",
        ),
    )?;
    let dir = add(
        &mut l,
        PortSpec::output(
            "lidar.direction",
            real(0.0),
            "Direction chosen by the LiDAR planner (robot frame)",
        )
        .unit("rad"),
    )?;
    let obs_count = add(
        &mut l,
        PortSpec::output(
            "obstacles.count",
            int(0),
            "Obstacles found in the newest scan",
        ),
    )?;
    let k = layout.obstacles;
    let obs = if fmi3 {
        [
            add(
                &mut l,
                PortSpec::output(
                    "obstacle.x",
                    Start::Real(vec![0.0; k]),
                    "Obstacle centres, forward (robot frame)",
                )
                .unit("m")
                .array(k),
            )?,
            add(
                &mut l,
                PortSpec::output(
                    "obstacle.y",
                    Start::Real(vec![0.0; k]),
                    "Obstacle centres, leftward",
                )
                .unit("m")
                .array(k),
            )?,
            add(
                &mut l,
                PortSpec::output(
                    "obstacle.radius",
                    Start::Real(vec![0.0; k]),
                    "Danger-circle radii",
                )
                .unit("m")
                .array(k),
            )?,
        ]
    } else {
        let mut firsts = [None; 3];
        for field in 0..3 {
            for i in 0..k {
                let (name, what) = [
                    ("x", "forward"),
                    ("y", "leftward"),
                    ("radius", "danger radius"),
                ][field];
                let s = add(
                    &mut l,
                    PortSpec::output(
                        format!("obstacle[{i}].{name}"),
                        real(0.0),
                        format!("Obstacle {i}: {what}"),
                    )
                    .unit("m"),
                )?;
                if i == 0 {
                    firsts[field] = Some(s);
                }
            }
        }
        let dummy = Slot {
            ty: PortType::Real,
            offset: 0,
            len: 0,
            ..v
        };
        firsts.map(|f| f.map(|s| Slot { len: k, ..s }).unwrap_or(dummy))
    };
    let vis_valid = add(
        &mut l,
        PortSpec::output(
            "vision.valid",
            boolean(false),
            "A fresh frame stands behind the vision outputs",
        ),
    )?;
    let vis_found = add(
        &mut l,
        PortSpec::output(
            "vision.track_found",
            boolean(false),
            "The guide track was segmented",
        ),
    )?;
    let vis_geom = add(
        &mut l,
        PortSpec::output(
            "vision.geometry_valid",
            boolean(false),
            "The camera model projected the track to the ground (offset and angle are meaningful)",
        ),
    )?;
    let vis_offset = add(
        &mut l,
        PortSpec::output(
            "vision.lateral_offset",
            real(0.0),
            "Lateral offset from the track centre line (+ left)",
        )
        .unit("m"),
    )?;
    let vis_angle = add(
        &mut l,
        PortSpec::output(
            "vision.track_angle",
            real(0.0),
            "Track direction in the robot frame",
        )
        .unit("rad"),
    )?;
    let vis_pc = [
        add(
            &mut l,
            PortSpec::output(
                "vision.pc_left",
                real(0.0),
                "PCLeft, Eq. (26): mean track pixels left of the seed column",
            ),
        )?,
        add(
            &mut l,
            PortSpec::output("vision.pc_right", real(0.0), "PCRight, Eq. (26)"),
        )?,
    ];
    let p = Ports {
        config_toml,
        range_min,
        range_max,
        pose_given,
        pose,
        s: sensors,
        v,
        omega,
        wheels,
        mode,
        reason,
        faults,
        safety,
        dir_valid,
        dir,
        obs_count,
        obs,
        vis_valid,
        vis_found,
        vis_geom,
        vis_offset,
        vis_angle,
        vis_pc,
    };
    Ok((l, p, leaves))
}

impl ControllerModel {
    /// The configuration the parameters describe: `config.toml` (or defaults), then every
    /// `config.*` parameter whose value differs from its start value, as an override.
    fn config_from(&self, v: &Values) -> Result<Config, ModelError> {
        let text = &v.string[self.p.config_toml.offset];
        let base = if text.trim().is_empty() {
            Config::default()
        } else {
            Config::from_toml_str(text)
                .map_err(|e| ModelError::Parameter(format!("config.toml: {e}")))?
        };
        let mut overrides = Vec::new();
        for leaf in &self.leaves {
            let s = leaf.slot;
            let text = match s.ty {
                PortType::Real => {
                    let (now, start) = (v.real[s.offset], self.leaf_starts.real[s.offset]);
                    if now.to_bits() == start.to_bits() {
                        continue;
                    }
                    if !now.is_finite() {
                        return Err(ModelError::Parameter(format!(
                            "config.{} must be finite, got {now}",
                            leaf.key
                        )));
                    }
                    format!("{now:?}")
                }
                PortType::Integer => {
                    let (now, start) = (v.integer[s.offset], self.leaf_starts.integer[s.offset]);
                    if now == start {
                        continue;
                    }
                    now.to_string()
                }
                PortType::Boolean => {
                    let (now, start) = (v.boolean[s.offset], self.leaf_starts.boolean[s.offset]);
                    if now == start {
                        continue;
                    }
                    now.to_string()
                }
                _ => continue,
            };
            overrides.push(format!("{}={text}", leaf.key));
        }
        base.with_overrides(&overrides)
            .map_err(|e| ModelError::Parameter(e.to_string()))
    }

    fn rebuild(&mut self, v: &Values) -> Result<(), ModelError> {
        let cfg = self.config_from(v)?;
        let state = self.controller.snapshot();
        let mut c = Controller::new(cfg).map_err(|e| ModelError::Parameter(e.to_string()))?;
        c.restore(&state);
        self.controller = c;
        Ok(())
    }

    fn write_outputs(&self, v: &mut Values) {
        let o = &self.out;
        let p = &self.p;
        v.real[p.v.offset] = o.v_mps;
        v.real[p.omega.offset] = o.omega_radps;
        for (s, x) in p.wheels.iter().zip([
            o.wheel_left_radps,
            o.wheel_right_radps,
            o.wheel_left_rpm,
            o.wheel_right_rpm,
        ]) {
            v.real[s.offset] = x;
        }
        v.integer[p.mode.offset] = o.mode as i32;
        v.integer[p.reason.offset] = o.reason as i32;
        v.integer[p.faults.offset] = o.faults.0 as i32;
        v.integer[p.safety.offset] = o.safety.0 as i32;
        v.boolean[p.dir_valid.offset] = o.lidar_direction_rad.is_some();
        v.real[p.dir.offset] = o.lidar_direction_rad.unwrap_or(0.0);
        v.integer[p.obs_count.offset] = i32::try_from(o.obstacles.len()).unwrap_or(i32::MAX);
        for k in 0..self.layout.obstacles {
            let ob = o.obstacles.get(k);
            let vals = ob.map_or([0.0; 3], |b| [b.x_m, b.y_m, b.danger_radius_m]);
            for (s, x) in p.obs.iter().zip(vals) {
                v.real[s.offset + k] = x;
            }
        }
        let d = &o.vision;
        v.boolean[p.vis_valid.offset] = d.valid;
        v.boolean[p.vis_found.offset] = d.track_found;
        v.real[p.vis_offset.offset] = d.lateral_offset_m;
        v.real[p.vis_angle.offset] = d.track_angle_rad;
        v.boolean[p.vis_geom.offset] = d.geometry_valid;
        v.real[p.vis_pc[0].offset] = d.pc_left;
        v.real[p.vis_pc[1].offset] = d.pc_right;
    }

    /// The controller inputs the port values describe at time `t_s`, and the step.
    fn step_at(&mut self, t_s: f64, v: &mut Values) -> Result<(), ModelError> {
        let p = self.p;
        let time_us = (t_s * 1e6).round() as i64;
        let scan_given = v.boolean[p.s.scan_valid.offset];
        if scan_given {
            self.ranges_buf.clear();
            self.ranges_buf
                .extend(v.reals(&p.s.ranges).iter().map(|r| *r as f32));
        }
        let scan = scan_given.then(|| ScanInput {
            scan: ScanView {
                stamp_us: time_us,
                angle_min_rad: v.real[p.s.angle_min.offset],
                angle_increment_rad: v.real[p.s.angle_inc.offset],
                range_min_m: v.real[p.range_min.offset] as f32,
                range_max_m: v.real[p.range_max.offset] as f32,
                ranges_m: &self.ranges_buf,
                intensities: None,
            },
            sensor_pose: v.boolean[p.pose_given.offset].then(|| SensorPose {
                x_m: v.real[p.pose[0].offset],
                y_m: v.real[p.pose[1].offset],
                yaw_rad: v.real[p.pose[2].offset],
            }),
        });
        let [w, h, stride, format] = p.s.cam_dims.map(|s| v.integer[s.offset]);
        let data: &[u8] = match (p.s.frame, p.s.osmp) {
            (Some(f), _) => &v.binary[f.offset],
            (None, Some([lo, hi, size])) => {
                let (lo, hi, size) = (
                    v.integer[lo.offset],
                    v.integer[hi.offset],
                    v.integer[size.offset],
                );
                // SAFETY: the ASAM OSMP convention this port set declares: the master passes the
                // address of `size` bytes that stay valid until this doStep returns.
                unsafe { osmp_bytes(lo, hi, size) }.map_err(ModelError::Input)?
            }
            _ => &[],
        };
        let frame = if data.is_empty() {
            None
        } else {
            let dim = |x: i32, name: &str| {
                u32::try_from(x)
                    .map_err(|_| ModelError::Input(format!("camera.{name} is negative ({x})")))
            };
            let format_code = u32::try_from(format)
                .ok()
                .and_then(pixel_format_from_code)
                .ok_or_else(|| ModelError::Input(format!("camera.format {format} is not 0..=4")))?;
            Some(FrameView {
                stamp_us: time_us,
                width: dim(w, "width")?,
                height: dim(h, "height")?,
                stride_bytes: dim(stride, "stride")? as usize,
                format: format_code,
                data,
            })
        };
        let odometry = v.boolean[p.s.odo_valid.offset].then(|| Odometry {
            v_mps: v.real[p.s.odo_v.offset],
            yaw_rate_radps: v.real[p.s.odo_w.offset],
        });
        let inputs = Inputs {
            time_us,
            scan,
            frame,
            odometry,
        };
        self.controller.step_into(&inputs, &mut self.out);
        self.write_outputs(v);
        Ok(())
    }
}

impl Model for ControllerModel {
    type Layout = Layout;
    const MODEL_NAME: &'static str = "agrinav";

    fn encode_layout(l: &Layout) -> String {
        format!("b{}-k{}", l.beams, l.obstacles)
    }

    fn decode_layout(text: &str) -> Option<Layout> {
        let (b, k) = text.split_once('-')?;
        Some(Layout {
            beams: b.strip_prefix('b')?.parse().ok()?,
            obstacles: k.strip_prefix('k')?.parse().ok()?,
        })
    }

    fn ports(version: FmiVersion, layout: &Layout) -> Result<PortList, ModelError> {
        Ok(build(version, layout)?.0)
    }

    fn new(
        version: FmiVersion,
        layout: &Layout,
        ports: &PortList,
        _values: &Values,
    ) -> Result<Self, ModelError> {
        let (_, p, leaves) = build(version, layout)?;
        let controller =
            Controller::new(Config::default()).map_err(|e| ModelError::Parameter(e.to_string()))?;
        Ok(ControllerModel {
            version,
            layout: *layout,
            p,
            leaves,
            leaf_starts: Values::from_ports(ports),
            controller,
            out: Outputs::default(),
            ranges_buf: Vec::with_capacity(layout.beams),
        })
    }

    fn initialize(&mut self, v: &mut Values) -> Result<(), ModelError> {
        let cfg = self.config_from(v)?;
        self.controller = Controller::new(cfg).map_err(|e| ModelError::Parameter(e.to_string()))?;
        self.out = Outputs::default();
        Ok(())
    }

    fn do_step(&mut self, t_s: f64, _h_s: f64, v: &mut Values) -> Result<(), ModelError> {
        self.step_at(t_s, v)
    }

    fn parameters_changed(&mut self, v: &mut Values) -> Result<(), ModelError> {
        self.rebuild(v)
    }

    fn save_state(&self, w: &mut ByteWriter) {
        let state = self.controller.snapshot();
        // ControllerState holds plain numbers, options and vectors: JSON cannot fail on it.
        let json = serde_json::to_vec(&state).unwrap_or_default();
        w.bytes(&json);
        let out = serde_json::to_vec(&self.out).unwrap_or_default();
        w.bytes(&out);
    }

    fn restore_state(
        &mut self,
        r: &mut ByteReader<'_>,
        values: &mut Values,
    ) -> Result<(), ModelError> {
        let bad = |e: serde_json::Error| ModelError::Parameter(format!("FMU state: {e}"));
        let state: ControllerState = serde_json::from_slice(r.bytes()?).map_err(bad)?;
        let out: Outputs = serde_json::from_slice(r.bytes()?).map_err(bad)?;
        let cfg = self.config_from(values)?;
        let mut c = Controller::new(cfg).map_err(|e| ModelError::Parameter(e.to_string()))?;
        c.restore(&state);
        self.controller = c;
        self.out = out;
        let _ = self.version;
        Ok(())
    }
}

/// `modelIdentifier` of the controller FMU: the library is `binaries/<platform>/agrinav.so`.
pub const MODEL_IDENTIFIER: &str = "agrinav";

fn packaging(layout: &Layout) -> super::model::Packaging<'static> {
    super::model::Packaging {
        model_name: "agrinav",
        model_identifier: MODEL_IDENTIFIER,
        description: format!(
            "agrinav navigation and obstacle-avoidance controller (Han et al., Remote Sens. 2023), {} beams, {} obstacles reported",
            layout.beams, layout.obstacles
        ),
        default_step_s: Config::default().step.period_s,
    }
}

/// The controller FMU's `modelDescription.xml` for `version` and `layout`.
pub fn model_description_xml(version: FmiVersion, layout: &Layout) -> Result<String, ModelError> {
    super::model::model_description_of::<ControllerModel>(version, layout, &packaging(layout))
}

pub use super::model::BuildError;

/// The whole `.fmu` archive around `library` (the `libagrinav.so` cdylib bytes).
pub fn fmu_archive(
    version: FmiVersion,
    layout: &Layout,
    library: &[u8],
) -> Result<Vec<u8>, BuildError> {
    super::model::fmu_archive_of::<ControllerModel>(version, layout, &packaging(layout), library)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmu::instance::Instance;
    use crate::fmu::model::instantiation_token;
    use crate::fmu::ports::Causality;

    fn instance(version: FmiVersion) -> Instance<ControllerModel> {
        let layout = Layout {
            beams: 36,
            obstacles: 4,
        };
        let token = instantiation_token::<ControllerModel>(version, &layout).unwrap();
        let mut i = Instance::<ControllerModel>::new("t", version, &token, false, None).unwrap();
        i.enter_initialization().unwrap();
        i.exit_initialization().unwrap();
        i
    }

    /// Every output write lands in its own slot: after steps with all inputs given, every
    /// parameter still holds its start value and every input what was set.
    #[test]
    fn outputs_never_clobber_parameters_or_inputs() {
        for version in [FmiVersion::Fmi2, FmiVersion::Fmi3] {
            let mut i = instance(version);
            let ports = i.ports.clone();
            let set = |i: &mut Instance<ControllerModel>, name: &str, x: f64| {
                let vr = ports.by_name(name).unwrap().vr;
                let n = ports.slot(vr).unwrap().len;
                i.set_real("t", &[vr], &vec![x; n]).unwrap();
            };
            let r0 = if version == FmiVersion::Fmi2 {
                "scan.range[0]"
            } else {
                "scan.range"
            };
            set(&mut i, r0, 2.0);
            set(&mut i, "odometry.v", 0.3);
            let vr_valid = ports.by_name("scan.valid").unwrap().vr;
            i.set_boolean("t", &[vr_valid], &[true]).unwrap();
            let before = i.values.clone();
            for k in 0..3 {
                i.do_step("t", f64::from(k) * 0.1, 0.1).unwrap();
            }
            for p in ports.ports() {
                if !matches!(p.causality, Causality::Parameter | Causality::Input) {
                    continue;
                }
                let s = ports.slot(p.vr).unwrap();
                let r = s.offset..s.offset + s.len;
                let same = match s.ty {
                    PortType::Real => before.real[r.clone()]
                        .iter()
                        .zip(&i.values.real[r])
                        .all(|(a, b)| a.to_bits() == b.to_bits()),
                    PortType::Integer => before.integer[r.clone()] == i.values.integer[r],
                    PortType::Boolean => before.boolean[r.clone()] == i.values.boolean[r],
                    PortType::String => before.string[s.offset] == i.values.string[s.offset],
                    PortType::Binary => before.binary[s.offset] == i.values.binary[s.offset],
                };
                assert!(same, "{version:?}: `{}` changed by a step", p.name);
            }
        }
    }

    #[test]
    fn bad_config_parameter_values_are_refused_with_the_key() {
        let mut i = instance(FmiVersion::Fmi2);
        let ports = i.ports.clone();
        let leaf = ports
            .ports()
            .iter()
            .find(|p| p.name.starts_with("config.") && p.ty == PortType::Real)
            .expect("the default config has numeric values")
            .clone();
        let key = leaf.name.trim_start_matches("config.").to_string();
        // A value the config validation refuses is reported with the key's name.
        i.set_real("t", &[leaf.vr], &[f64::NAN]).unwrap();
        let e = i.do_step("t", 0.0, 0.1).unwrap_err();
        assert!(e.to_string().contains(&key), "{e}");
        assert_eq!(i.phase, crate::fmu::instance::Phase::Error);
        // After a reset the parameters are back at their start values: the default config.
        i.reset().unwrap();
        let cfg = ControllerModel::new(
            FmiVersion::Fmi2,
            &Layout {
                beams: 36,
                obstacles: 4,
            },
            &ports,
            &i.values,
        )
        .unwrap()
        .config_from(&i.values)
        .unwrap();
        assert_eq!(cfg, Config::default());
    }
}
