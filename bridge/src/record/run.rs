//! Recording a controller run into MCAP and replaying it through the controller.
//!
//! Topics of a run recording:
//! * `/agrinav/step` — every step's inputs, bit-exact: one step in the layout of
//!   `agrinav_controller::step::recording` (magic, version, one record) per message, message
//!   encoding `agrinav.step.v1`, log time = step time;
//! * `/agrinav/outputs_canonical` — the step's [`Outputs::write_canonical_line`] (every float as
//!   the hex of its bits), message encoding `agrinav.canonical.v1`: what replay compares;
//! * `/agrinav/outputs` — the same outputs as JSON (message encoding `json`) for Foxglove;
//! * `/scan` (`sensor_msgs/LaserScan`) and `/cmd_vel` (`geometry_msgs/Twist`), ros1, for ROS tools;
//! * `/camera/image_raw` (`sensor_msgs/Image`) with every camera frame a step took (recorded by
//!   [`RunRecorder::sensors`]) and `/agrinav/obstacles` (`visualization_msgs/MarkerArray`, the
//!   danger circles of each step as RViz/Foxglove cylinders in `base_link`);
//! * `/agrinav/config` — the controller configuration of the run as TOML (message encoding
//!   `agrinav.config.toml`, one message), so replay runs the same controller without `--config`.
//!
//! Replay reads the file as a stream (no summary needed), so a truncated or corrupt file
//! replays its readable prefix and reports where it broke.

use super::{Channel, McapRecorder, RecordError, RecorderOptions};
use crate::ros1::convert::{ObstacleMarker, obstacle_markers, twist};
use agrinav_controller::Config;
use agrinav_controller::step::recording::{self, RecordedStep};
use agrinav_controller::step::{Controller, Inputs, Outputs};
use agrinav_controller::vision::{FrameView, PixelFormat};
use agrinav_lcm_types::ros1::{Header, Image, LaserScan, MarkerArray, Time};
use std::path::Path;
use std::sync::{Arc, Mutex};

/// Topic of the step inputs.
pub const TOPIC_STEP: &str = "/agrinav/step";
/// Topic of the canonical output lines.
pub const TOPIC_CANONICAL: &str = "/agrinav/outputs_canonical";
/// Topic of the JSON outputs.
pub const TOPIC_OUTPUTS_JSON: &str = "/agrinav/outputs";
/// Message encoding of step inputs.
pub const STEP_ENCODING: &str = "agrinav.step.v1";
/// Message encoding of canonical lines.
pub const CANONICAL_ENCODING: &str = "agrinav.canonical.v1";
/// Topic of frames handed to `Controller::prepare_frame` between steps (the LCM node does).
pub const TOPIC_PREPARED: &str = "/agrinav/prepared_frame";
/// Message encoding of prepared frames: a step recording of one step holding only the frame.
pub const PREPARED_ENCODING: &str = "agrinav.prepared_frame.v1";
/// Topic of the run's controller configuration.
pub const TOPIC_CONFIG: &str = "/agrinav/config";
/// Message encoding of the configuration (TOML text).
pub const CONFIG_ENCODING: &str = "agrinav.config.toml";
/// Topic of the camera frames.
pub const TOPIC_IMAGE: &str = "/camera/image_raw";
/// Topic of the obstacle markers.
pub const TOPIC_OBSTACLES: &str = "/agrinav/obstacles";
/// Frame of recorded scans.
pub const LASER_FRAME: &str = "laser";
/// Frame of recorded camera images.
pub const CAMERA_FRAME: &str = "camera";
/// Frame of the obstacle markers (the controller's robot frame).
pub const BASE_FRAME: &str = "base_link";

/// The ROS image encoding of a pixel format.
pub fn ros_encoding(format: PixelFormat) -> &'static str {
    match format {
        PixelFormat::Gray8 => "mono8",
        PixelFormat::Rgb8 => "rgb8",
        PixelFormat::Bgr8 => "bgr8",
        PixelFormat::Rgba8 => "rgba8",
        PixelFormat::Bgra8 => "bgra8",
    }
}

/// Records a run: step inputs, outputs, scans and drive commands.
pub struct RunRecorder {
    rec: McapRecorder,
    step: Channel,
    canonical: Channel,
    json: Channel,
    scan: Channel,
    cmd: Channel,
    image: Channel,
    markers: Channel,
    config: Channel,
    prepared: Channel,
    line: String,
    steps: u64,
    step_buf: Vec<u8>,
    scan_msg: LaserScan,
    image_msg: Image,
    marker_msg: MarkerArray,
    marker_in: Vec<ObstacleMarker>,
}

fn ns(us: i64) -> u64 {
    (us.max(0) as u64).saturating_mul(1000)
}

impl RunRecorder {
    /// Creates `path` with all run channels.
    pub fn create(path: &Path, opts: RecorderOptions) -> Result<Self, RecordError> {
        let mut rec = McapRecorder::create(path, opts)?;
        let step = rec.raw_channel(TOPIC_STEP, STEP_ENCODING, None)?;
        let canonical = rec.raw_channel(TOPIC_CANONICAL, CANONICAL_ENCODING, None)?;
        let json = rec.raw_channel(TOPIC_OUTPUTS_JSON, "json", None)?;
        let scan = rec.channel::<LaserScan>("/scan")?;
        let cmd = rec.channel::<agrinav_lcm_types::ros1::Twist>("/cmd_vel")?;
        let image = rec.channel::<Image>(TOPIC_IMAGE)?;
        let markers = rec.channel::<MarkerArray>(TOPIC_OBSTACLES)?;
        let config = rec.raw_channel(TOPIC_CONFIG, CONFIG_ENCODING, None)?;
        let prepared = rec.raw_channel(TOPIC_PREPARED, PREPARED_ENCODING, None)?;
        Ok(RunRecorder {
            rec,
            step,
            canonical,
            json,
            scan,
            cmd,
            image,
            markers,
            config,
            prepared,
            line: String::new(),
            steps: 0,
            step_buf: Vec::new(),
            scan_msg: LaserScan::default(),
            image_msg: Image::default(),
            marker_msg: MarkerArray::default(),
            marker_in: Vec::new(),
        })
    }

    /// Records the run's controller configuration (once, before the first step), so that
    /// `agrinav replay` builds the same controller without being told.
    pub fn config(&mut self, cfg: &Config) -> Result<(), RecordError> {
        let text = cfg.to_toml_string();
        self.rec.write_raw(self.config, 0, 0, text.as_bytes())
    }

    /// Records the sensor data of `inputs` as ROS messages: the scan on `/scan` (frame
    /// `laser`), the camera frame on `/camera/image_raw` (frame `camera`), each stamped with
    /// its own time and logged at the step's time.
    pub fn sensors(&mut self, inputs: &Inputs<'_>) -> Result<(), RecordError> {
        let t = ns(inputs.time_us);
        if let Some(si) = &inputs.scan {
            let s = &si.scan;
            let m = &mut self.scan_msg;
            m.header.seq = self.steps as u32;
            m.header.stamp = Time::from_micros(s.stamp_us);
            LASER_FRAME.clone_into(&mut m.header.frame_id);
            m.angle_min = s.angle_min_rad as f32;
            m.angle_increment = s.angle_increment_rad as f32;
            m.angle_max = (s.angle_min_rad
                + s.angle_increment_rad * s.ranges_m.len().saturating_sub(1) as f64)
                as f32;
            m.range_min = s.range_min_m;
            m.range_max = s.range_max_m;
            m.ranges.clear();
            m.ranges.extend_from_slice(s.ranges_m);
            m.intensities.clear();
            m.intensities
                .extend_from_slice(s.intensities.unwrap_or(&[]));
            let msg = std::mem::take(&mut self.scan_msg);
            let r = self.rec.write(self.scan, t, t, &msg);
            self.scan_msg = msg;
            r?;
        }
        if let Some(f) = &inputs.frame {
            let m = &mut self.image_msg;
            m.header.seq = self.steps as u32;
            m.header.stamp = Time::from_micros(f.stamp_us);
            CAMERA_FRAME.clone_into(&mut m.header.frame_id);
            m.width = f.width;
            m.height = f.height;
            ros_encoding(f.format).clone_into(&mut m.encoding);
            m.is_bigendian = 0;
            m.step = f.stride_bytes as u32;
            m.data.clear();
            m.data.extend_from_slice(f.data);
            let msg = std::mem::take(&mut self.image_msg);
            let r = self.rec.write(self.image, t, t, &msg);
            self.image_msg = msg;
            r?;
        }
        Ok(())
    }

    /// Records a frame handed to `Controller::prepare_frame` before the next step (bit-exact on
    /// `/agrinav/prepared_frame`, and as an Image on `/camera/image_raw`), so replay prepares it
    /// too.
    pub fn prepared_frame(&mut self, frame: &FrameView<'_>) -> Result<(), RecordError> {
        let inputs = Inputs {
            time_us: frame.stamp_us,
            scan: None,
            frame: Some(*frame),
            odometry: None,
        };
        let t = ns(frame.stamp_us);
        let mut bytes = std::mem::take(&mut self.step_buf);
        bytes.clear();
        recording::encode_header_into(&mut bytes);
        recording::encode_step_into(&inputs, &mut bytes);
        let r = self.rec.write_raw(self.prepared, t, t, &bytes);
        self.step_buf = bytes;
        r?;
        self.sensors(&inputs)
    }

    /// Records one step from the inputs as the caller passed them to the controller: the
    /// sensor messages ([`RunRecorder::sensors`]) and the step ([`RunRecorder::step_inputs`]).
    pub fn observe(&mut self, inputs: &Inputs<'_>, out: &Outputs) -> Result<(), RecordError> {
        self.sensors(inputs)?;
        self.step_inputs(inputs, out)
    }

    /// Records a LaserScan on `/scan` (as the sensor driver published it).
    pub fn scan(&mut self, msg: &LaserScan, log_time_us: i64) -> Result<(), RecordError> {
        self.rec
            .write(self.scan, ns(log_time_us), ns(log_time_us), msg)
    }

    /// Records one step: its inputs and what the controller made of them.
    pub fn step(&mut self, step: &RecordedStep, out: &Outputs) -> Result<(), RecordError> {
        self.step_inputs(&step.inputs(), out)
    }

    /// [`RunRecorder::step`] from borrowed inputs: the step record, the canonical and JSON
    /// outputs, `/cmd_vel` and the obstacle markers.
    pub fn step_inputs(&mut self, inputs: &Inputs<'_>, out: &Outputs) -> Result<(), RecordError> {
        let t = ns(inputs.time_us);
        let mut bytes = std::mem::take(&mut self.step_buf);
        bytes.clear();
        recording::encode_header_into(&mut bytes);
        recording::encode_step_into(inputs, &mut bytes);
        let r = self.rec.write_raw(self.step, t, t, &bytes);
        self.step_buf = bytes;
        r?;
        self.line.clear();
        out.write_canonical_line(&mut self.line);
        let line = std::mem::take(&mut self.line);
        let r = self.rec.write_raw(self.canonical, t, t, line.as_bytes());
        self.line = line;
        r?;
        let json = serde_json::to_vec(out).unwrap_or_default();
        self.rec.write_raw(self.json, t, t, &json)?;
        self.rec
            .write(self.cmd, t, t, &twist(out.v_mps, out.omega_radps))?;
        self.marker_in.clear();
        self.marker_in
            .extend(out.obstacles.iter().map(|o| ObstacleMarker {
                x_m: o.x_m,
                y_m: o.y_m,
                radius_m: o.danger_radius_m,
            }));
        let header = Header {
            seq: self.steps as u32,
            stamp: Time::from_micros(inputs.time_us),
            frame_id: BASE_FRAME.into(),
        };
        obstacle_markers(&header, &self.marker_in, &mut self.marker_msg);
        let msg = std::mem::take(&mut self.marker_msg);
        let r = self.rec.write(self.markers, t, t, &msg);
        self.marker_msg = msg;
        r?;
        self.steps += 1;
        Ok(())
    }

    /// Steps recorded.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Writes the summary and closes the file.
    pub fn finish(self) -> Result<(), RecordError> {
        self.rec.finish()
    }
}

/// A [`RunRecorder`] shared between a node's step hook (which may run on another thread) and
/// the code that finishes the recording when the node stops. The first write error stops the
/// recording (the node runs on) and is returned by [`SharedRecorder::finish`].
#[derive(Clone)]
pub struct SharedRecorder(Arc<Mutex<SharedSlot>>);

struct SharedSlot {
    rec: Option<RunRecorder>,
    error: Option<RecordError>,
}

impl SharedRecorder {
    /// Shares `rec`.
    pub fn new(rec: RunRecorder) -> Self {
        SharedRecorder(Arc::new(Mutex::new(SharedSlot {
            rec: Some(rec),
            error: None,
        })))
    }

    fn slot(&self) -> std::sync::MutexGuard<'_, SharedSlot> {
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Records one step ([`RunRecorder::observe`]); a no-op after an error or `finish`.
    pub fn observe(&self, inputs: &Inputs<'_>, out: &Outputs) {
        let mut slot = self.slot();
        if slot.error.is_some() {
            return;
        }
        if let Some(r) = slot.rec.as_mut()
            && let Err(e) = r.observe(inputs, out)
        {
            slot.error = Some(e);
        }
    }

    /// A step hook for [`crate::lcm::node::Node::set_observer`] and
    /// [`crate::ros1::controller::ControllerBrain::set_observer`].
    pub fn observer(&self) -> super::StepObserver {
        super::StepObserver(Box::new(self.clone()))
    }

    /// Records a prepared frame ([`RunRecorder::prepared_frame`]); a no-op after an error.
    pub fn prepared_frame(&self, frame: &FrameView<'_>) {
        let mut slot = self.slot();
        if slot.error.is_some() {
            return;
        }
        if let Some(r) = slot.rec.as_mut()
            && let Err(e) = r.prepared_frame(frame)
        {
            slot.error = Some(e);
        }
    }

    /// Closes the recording; the steps recorded, or the first error.
    pub fn finish(&self) -> Result<u64, RecordError> {
        let mut slot = self.slot();
        let rec = slot.rec.take();
        if let Some(e) = slot.error.take() {
            return Err(e);
        }
        match rec {
            Some(r) => {
                let steps = r.steps();
                r.finish()?;
                Ok(steps)
            }
            None => Ok(0),
        }
    }
}

impl super::StepHook for SharedRecorder {
    fn step(&mut self, inputs: &Inputs<'_>, out: &Outputs) {
        self.observe(inputs, out)
    }
    fn frame(&mut self, frame: &FrameView<'_>) {
        self.prepared_frame(frame)
    }
}

/// One recorded step and, when present, the outputs recorded with it.
#[derive(Debug, Clone, PartialEq)]
pub struct RunStep {
    /// The inputs.
    pub step: RecordedStep,
    /// The canonical output line recorded for it.
    pub recorded: Option<String>,
    /// Frames handed to `Controller::prepare_frame` since the previous step, in order.
    pub prepared: Vec<recording::RecordedFrame>,
}

/// The readable content of a run recording.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Run {
    /// Steps in file order.
    pub steps: Vec<RunStep>,
    /// Where and why reading stopped early (truncated or corrupt file), if it did.
    pub damage: Option<String>,
    /// The controller configuration recorded on `/agrinav/config` (TOML), if any.
    pub config_toml: Option<String>,
}

/// Reads the steps of a run recording from the file's bytes, as a stream: the readable prefix
/// of a damaged file is returned with a description of the damage.
pub fn read_run(bytes: &[u8]) -> Run {
    let mut run = Run::default();
    let mut prepared = Vec::new();
    use mcap::read::Options;
    // A truncated file has no end magic; chunk CRCs catch corrupt chunks.
    let options = Options::IgnoreEndMagic | Options::ValidateChunkCrcs;
    let stream = match mcap::MessageStream::new_with_options(bytes, options) {
        Ok(s) => s,
        Err(e) => {
            run.damage = Some(format!("not a readable MCAP file: {e}"));
            return run;
        }
    };
    for (i, item) in stream.enumerate() {
        let msg = match item {
            Ok(m) => m,
            Err(e) if i == 0 => {
                run.damage = Some(format!("not a readable MCAP file: {e}"));
                break;
            }
            Err(e) => {
                run.damage = Some(format!("stopped after {i} messages: {e}"));
                break;
            }
        };
        match msg.channel.message_encoding.as_str() {
            STEP_ENCODING => match recording::decode(&msg.data) {
                Ok(mut steps) if steps.len() == 1 => run.steps.push(RunStep {
                    step: steps.remove(0),
                    recorded: None,
                    prepared: std::mem::take(&mut prepared),
                }),
                Ok(steps) => {
                    run.damage = Some(format!(
                        "message {i} on {TOPIC_STEP} holds {} steps, expected 1",
                        steps.len()
                    ));
                    break;
                }
                Err(e) => {
                    run.damage = Some(format!("message {i} on {TOPIC_STEP}: {e}"));
                    break;
                }
            },
            PREPARED_ENCODING => match recording::decode(&msg.data) {
                Ok(mut steps) if steps.len() == 1 && steps[0].frame.is_some() => {
                    prepared.extend(steps.remove(0).frame);
                }
                Ok(_) => {
                    run.damage = Some(format!("message {i} on {TOPIC_PREPARED} is not one frame"));
                    break;
                }
                Err(e) => {
                    run.damage = Some(format!("message {i} on {TOPIC_PREPARED}: {e}"));
                    break;
                }
            },
            CONFIG_ENCODING if run.config_toml.is_none() => {
                run.config_toml = Some(String::from_utf8_lossy(&msg.data).into_owned());
            }
            CANONICAL_ENCODING => {
                if let Some(last) = run.steps.last_mut()
                    && last.recorded.is_none()
                {
                    last.recorded = Some(String::from_utf8_lossy(&msg.data).into_owned());
                }
            }
            _ => {}
        }
    }
    run
}

/// One output that differs between the recording and the replay.
#[derive(Debug, Clone, PartialEq)]
pub struct Difference {
    /// Step index.
    pub index: usize,
    /// Step time (µs).
    pub time_us: i64,
    /// Recorded canonical line.
    pub recorded: String,
    /// Replayed canonical line.
    pub replayed: String,
}

/// What a replay found.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ReplayReport {
    /// Steps replayed.
    pub steps: usize,
    /// Steps that had recorded outputs to compare with.
    pub compared: usize,
    /// Steps whose outputs differ.
    pub differences: Vec<Difference>,
}

/// Feeds the recorded inputs through `controller` in order (no sleeping): each step's prepared
/// frames (`Controller::prepare_frame`), then the step; compares each step's canonical output
/// line with the recorded one. `each` sees every step with its replayed outputs (to write them
/// elsewhere).
pub fn replay(
    run: &Run,
    controller: &mut Controller,
    mut each: impl FnMut(&RunStep, &Outputs),
) -> ReplayReport {
    let mut report = ReplayReport::default();
    let mut out = Outputs::default();
    let mut line = String::new();
    for (index, s) in run.steps.iter().enumerate() {
        for f in &s.prepared {
            controller.prepare_frame(&f.view());
        }
        controller.step_into(&s.step.inputs(), &mut out);
        each(s, &out);
        report.steps += 1;
        if let Some(rec) = &s.recorded {
            report.compared += 1;
            line.clear();
            out.write_canonical_line(&mut line);
            if &line != rec {
                report.differences.push(Difference {
                    index,
                    time_us: s.step.time_us,
                    recorded: rec.clone(),
                    replayed: line.clone(),
                });
            }
        }
    }
    report
}
