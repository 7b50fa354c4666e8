//! Recording a controller run into MCAP and replaying it through the controller.
//!
//! Topics of a run recording:
//! * `/agrinav/step` — every step's inputs, bit-exact: one step in the layout of
//!   `agrinav_controller::step::recording` (magic, version, one record) per message, message
//!   encoding `agrinav.step.v1`, log time = step time;
//! * `/agrinav/outputs_canonical` — the step's [`Outputs::write_canonical_line`] (every float as
//!   the hex of its bits), message encoding `agrinav.canonical.v1`: what replay compares;
//! * `/agrinav/outputs` — the same outputs as JSON (message encoding `json`) for Foxglove;
//! * `/scan` (`sensor_msgs/LaserScan`) and `/cmd_vel` (`geometry_msgs/Twist`), ros1, for ROS tools.
//!
//! Replay reads the file as a stream (no summary needed), so a truncated or corrupt file
//! replays its readable prefix and reports where it broke.

use super::{Channel, McapRecorder, RecordError, RecorderOptions};
use agrinav_controller::step::recording::{self, RecordedStep};
use agrinav_controller::step::{Controller, Outputs};
use agrinav_lcm_types::ros1::{LaserScan, Twist, Vector3};
use std::path::Path;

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

/// Records a run: step inputs, outputs, scans and drive commands.
pub struct RunRecorder {
    rec: McapRecorder,
    step: Channel,
    canonical: Channel,
    json: Channel,
    scan: Channel,
    cmd: Channel,
    line: String,
    steps: u64,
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
        let cmd = rec.channel::<Twist>("/cmd_vel")?;
        Ok(RunRecorder {
            rec,
            step,
            canonical,
            json,
            scan,
            cmd,
            line: String::new(),
            steps: 0,
        })
    }

    /// Records a LaserScan on `/scan` (as the sensor driver published it).
    pub fn scan(&mut self, msg: &LaserScan, log_time_us: i64) -> Result<(), RecordError> {
        self.rec
            .write(self.scan, ns(log_time_us), ns(log_time_us), msg)
    }

    /// Records one step: its inputs and what the controller made of them.
    pub fn step(&mut self, step: &RecordedStep, out: &Outputs) -> Result<(), RecordError> {
        let t = ns(step.time_us);
        let bytes = recording::encode(std::slice::from_ref(step));
        self.rec.write_raw(self.step, t, t, &bytes)?;
        self.line.clear();
        out.write_canonical_line(&mut self.line);
        let line = std::mem::take(&mut self.line);
        let r = self.rec.write_raw(self.canonical, t, t, line.as_bytes());
        self.line = line;
        r?;
        let json = serde_json::to_vec(out).unwrap_or_default();
        self.rec.write_raw(self.json, t, t, &json)?;
        let twist = Twist {
            linear: Vector3 {
                x: out.v_mps,
                y: 0.0,
                z: 0.0,
            },
            angular: Vector3 {
                x: 0.0,
                y: 0.0,
                z: out.omega_radps,
            },
        };
        self.rec.write(self.cmd, t, t, &twist)?;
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

/// One recorded step and, when present, the outputs recorded with it.
#[derive(Debug, Clone, PartialEq)]
pub struct RunStep {
    /// The inputs.
    pub step: RecordedStep,
    /// The canonical output line recorded for it.
    pub recorded: Option<String>,
}

/// The readable content of a run recording.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Run {
    /// Steps in file order.
    pub steps: Vec<RunStep>,
    /// Where and why reading stopped early (truncated or corrupt file), if it did.
    pub damage: Option<String>,
}

/// Reads the steps of a run recording from the file's bytes, as a stream: the readable prefix
/// of a damaged file is returned with a description of the damage.
pub fn read_run(bytes: &[u8]) -> Run {
    let mut run = Run::default();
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

/// Feeds the recorded inputs through `controller` in order (no sleeping) and compares each
/// step's canonical output line with the recorded one. `each` sees every step's replayed outputs
/// (to write them elsewhere).
pub fn replay(
    run: &Run,
    controller: &mut Controller,
    mut each: impl FnMut(&RecordedStep, &Outputs),
) -> ReplayReport {
    let mut report = ReplayReport::default();
    let mut out = Outputs::default();
    let mut line = String::new();
    for (index, s) in run.steps.iter().enumerate() {
        controller.step_into(&s.step.inputs(), &mut out);
        each(&s.step, &out);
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
