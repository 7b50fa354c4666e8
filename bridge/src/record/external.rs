//! Replay of recordings other tools made: ROS 1 bags ([`super::bag`]) and LCM event logs
//! ([`crate::lcm::eventlog`]). Their sensor messages are fed through the controller in recorded
//! order, as fast as possible: one step per scan, at the scan's record time (µs since the first
//! message of the file), with the newest camera frame that arrived since the previous step and
//! the newest odometry — the way the LCM node steps on a new scan. Messages are stamped with
//! their record (receive) time, as the live nodes stamp them.
//!
//! When the file holds the robot's drive commands (`/cmd_vel` Twists, `AGRINAV_CMD`
//! `drive_command_t`), each step is compared with the first command recorded at or after it and
//! before the next step: the report gives how many were compared and the largest and mean
//! differences. A recorded command is another controller's (or another configuration's)
//! output, so differences are information, not failure.
//!
//! Damaged files replay their readable prefix; the damage is in [`ExternalReport::damage`].

use super::bag::{Bag, read_bag};
use crate::lcm::convert::{FrameBuf, frame_from_lcm, scan_from_lcm};
use crate::lcm::eventlog::EventLogReader;
use crate::ros1::convert::{CompressedDecoder, ScanConverter, frame_view};
use agrinav_controller::lidar::Scan;
use agrinav_controller::step::recording::RecordedFrame;
use agrinav_controller::step::{Controller, Inputs, Odometry, Outputs, ScanInput};
use agrinav_controller::vision::{FrameView, PixelFormat};
use agrinav_lcm_types::lcm::LcmType;
use agrinav_lcm_types::lcm::agrinav::drive_command_t;
use agrinav_lcm_types::lcm::bot_core::{image_t, planar_lidar_t};
use agrinav_lcm_types::ros1::{
    CompressedImage, Image, LaserScan, Odometry as RosOdometry, Ros1Message, Twist,
};

/// Topics of a bag replay.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagTopics {
    /// `sensor_msgs/LaserScan` topic.
    pub scan: String,
    /// Camera topic: `sensor_msgs/Image` here, or `sensor_msgs/CompressedImage` here or on
    /// `<image>/compressed` (image_transport's name). Empty: no camera.
    pub image: String,
    /// `nav_msgs/Odometry` topic (empty: none).
    pub odom: String,
    /// `geometry_msgs/Twist` drive commands to compare with (empty: none).
    pub cmd: String,
}

impl Default for BagTopics {
    fn default() -> Self {
        BagTopics {
            scan: "/scan".into(),
            image: "/camera/image_raw".into(),
            odom: "/odom".into(),
            cmd: "/cmd_vel".into(),
        }
    }
}

/// Channels of an LCM log replay.
#[derive(Debug, Clone, PartialEq)]
pub struct LcmChannels {
    /// `bot_core.planar_lidar_t` channel.
    pub scan: String,
    /// `bot_core.image_t` channel (empty: none).
    pub camera: String,
    /// `agrinav.drive_command_t` channel to compare with (empty: none).
    pub cmd: String,
    /// Smallest valid range of the scans (m); planar_lidar_t does not carry it.
    pub range_min_m: f32,
    /// Largest valid range (m).
    pub range_max_m: f32,
}

impl Default for LcmChannels {
    fn default() -> Self {
        LcmChannels {
            scan: "LIDAR".into(),
            camera: "CAMERA".into(),
            cmd: "AGRINAV_CMD".into(),
            range_min_m: 0.05,
            range_max_m: 30.0,
        }
    }
}

/// Replayed vs recorded drive commands.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct CommandComparison {
    /// Steps compared with a recorded command.
    pub compared: usize,
    /// Largest |v_replayed − v_recorded| (m/s).
    pub max_abs_dv_mps: f64,
    /// Largest |ω_replayed − ω_recorded| (rad/s).
    pub max_abs_domega_radps: f64,
    /// Mean |Δv| (m/s).
    pub mean_abs_dv_mps: f64,
    /// Mean |Δω| (rad/s).
    pub mean_abs_domega_radps: f64,
    /// Steps whose command differs (either component, bit for bit).
    pub differing: usize,
}

/// What a replay of a foreign recording did.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize)]
pub struct ExternalReport {
    /// Controller steps (one per usable scan).
    pub steps: usize,
    /// Recorded time from the first to the last step (µs).
    pub span_us: i64,
    /// Scans, frames and odometry messages used.
    pub scans: usize,
    /// See `scans`.
    pub frames: usize,
    /// See `scans`.
    pub odometry: usize,
    /// Recorded drive commands found.
    pub commands: usize,
    /// Messages on the chosen topics that could not be used, and the first reason.
    pub rejected: usize,
    /// The first rejection.
    pub first_rejection: Option<String>,
    /// The comparison with recorded commands.
    pub comparison: CommandComparison,
    /// Why the file could not be read to its end, if it could not.
    pub damage: Option<String>,
}

/// The controller driven by a foreign recording's messages.
struct Stepper<'c, F> {
    controller: &'c mut Controller,
    out: Outputs,
    scan: Scan,
    frame: RecordedFrame,
    frame_new: bool,
    odom: Option<Odometry>,
    t0_us: Option<i64>,
    first_step_us: Option<i64>,
    awaiting_cmd: bool,
    sum_dv: f64,
    sum_domega: f64,
    report: ExternalReport,
    each: F,
}

impl<'c, F: FnMut(&Inputs<'_>, &Outputs)> Stepper<'c, F> {
    fn new(controller: &'c mut Controller, each: F) -> Self {
        Stepper {
            controller,
            out: Outputs::default(),
            scan: Scan::default(),
            frame: RecordedFrame {
                stamp_us: 0,
                width: 0,
                height: 0,
                stride_bytes: 0,
                format: PixelFormat::Rgb8,
                data: Vec::new(),
            },
            frame_new: false,
            odom: None,
            t0_us: None,
            first_step_us: None,
            awaiting_cmd: false,
            sum_dv: 0.0,
            sum_domega: 0.0,
            report: ExternalReport::default(),
            each,
        }
    }

    /// Record time `abs_us` relative to the file's first message.
    fn time(&mut self, abs_us: i64) -> i64 {
        abs_us - *self.t0_us.get_or_insert(abs_us)
    }

    fn reject(&mut self, what: &str, why: impl std::fmt::Display) {
        self.report.rejected += 1;
        if self.report.first_rejection.is_none() {
            self.report.first_rejection = Some(format!("{what}: {why}"));
        }
    }

    /// Steps on `self.scan` (already filled and stamped) at `t_us`.
    fn step(&mut self, t_us: i64) {
        self.report.scans += 1;
        let inputs = Inputs {
            time_us: t_us,
            scan: Some(ScanInput {
                scan: self.scan.view(),
                sensor_pose: None,
            }),
            frame: self.frame_new.then(|| self.frame.view()),
            odometry: self.odom,
        };
        self.controller.step_into(&inputs, &mut self.out);
        (self.each)(&inputs, &self.out);
        self.frame_new = false;
        self.report.steps += 1;
        let first = *self.first_step_us.get_or_insert(t_us);
        self.report.span_us = t_us - first;
        self.awaiting_cmd = true;
    }

    fn frame(&mut self, t_us: i64, f: &FrameView<'_>) {
        self.report.frames += 1;
        self.frame.stamp_us = t_us;
        self.frame.width = f.width;
        self.frame.height = f.height;
        self.frame.stride_bytes = f.stride_bytes as u32;
        self.frame.format = f.format;
        self.frame.data.clear();
        self.frame.data.extend_from_slice(f.data);
        self.frame_new = true;
    }

    fn command(&mut self, v_mps: f64, omega_radps: f64) {
        self.report.commands += 1;
        if !std::mem::take(&mut self.awaiting_cmd) {
            return;
        }
        let c = &mut self.report.comparison;
        let dv = (self.out.v_mps - v_mps).abs();
        let dw = (self.out.omega_radps - omega_radps).abs();
        c.compared += 1;
        if self.out.v_mps.to_bits() != v_mps.to_bits()
            || self.out.omega_radps.to_bits() != omega_radps.to_bits()
        {
            c.differing += 1;
        }
        c.max_abs_dv_mps = c.max_abs_dv_mps.max(dv);
        c.max_abs_domega_radps = c.max_abs_domega_radps.max(dw);
        self.sum_dv += dv;
        self.sum_domega += dw;
        c.mean_abs_dv_mps = self.sum_dv / c.compared as f64;
        c.mean_abs_domega_radps = self.sum_domega / c.compared as f64;
    }
}

fn decode<M: Ros1Message>(data: &[u8]) -> Result<M, String> {
    M::from_bytes(data).map_err(|e| e.to_string())
}

/// Copies a converted scan view into the stepper's owned scan, stamped `t_us`.
fn own_scan(dst: &mut Scan, v: &agrinav_controller::lidar::ScanView<'_>, t_us: i64) {
    dst.stamp_us = t_us;
    dst.angle_min_rad = v.angle_min_rad;
    dst.angle_increment_rad = v.angle_increment_rad;
    dst.range_min_m = v.range_min_m;
    dst.range_max_m = v.range_max_m;
    dst.ranges_m.clear();
    dst.ranges_m.extend_from_slice(v.ranges_m);
    dst.intensities.clear();
    dst.intensities
        .extend_from_slice(v.intensities.unwrap_or(&[]));
}

/// Replays a ROS 1 bag (its bytes) through `controller`; `each` sees every step's inputs and
/// outputs. Only a file that is not a bag at all is an error.
pub fn replay_bag(
    bytes: &[u8],
    topics: &BagTopics,
    controller: &mut Controller,
    each: impl FnMut(&Inputs<'_>, &Outputs),
) -> Result<ExternalReport, super::bag::BagError> {
    let bag: Bag<'_> = read_bag(bytes)?;
    let compressed_topic = format!("{}/compressed", topics.image);
    let mut st = Stepper::new(controller, each);
    let mut scans = ScanConverter::new();
    let mut jpeg = CompressedDecoder::new();
    for m in &bag.messages {
        let Some(conn) = bag.connections.get(&m.conn) else {
            st.reject("message", format!("unknown connection {}", m.conn));
            continue;
        };
        let (topic, ty) = (conn.topic.as_str(), conn.msg_type.as_str());
        let wanted = topic == topics.scan
            || (!topics.image.is_empty() && (topic == topics.image || topic == compressed_topic))
            || (!topics.odom.is_empty() && topic == topics.odom)
            || (!topics.cmd.is_empty() && topic == topics.cmd);
        if !wanted {
            continue;
        }
        let t = st.time((m.time_ns / 1000) as i64);
        let r: Result<(), String> = match ty {
            LaserScan::ROS_TYPE if topic == topics.scan => {
                decode::<LaserScan>(m.data).and_then(|msg| {
                    let v = scans.view(&msg).map_err(|e| e.to_string())?;
                    own_scan(&mut st.scan, &v, t);
                    st.step(t);
                    Ok(())
                })
            }
            Image::ROS_TYPE => decode::<Image>(m.data).and_then(|msg| {
                let f = frame_view(&msg).map_err(|e| e.to_string())?;
                st.frame(t, &f);
                Ok(())
            }),
            CompressedImage::ROS_TYPE => decode::<CompressedImage>(m.data).and_then(|msg| {
                let f = jpeg.decode(&msg).map_err(|e| e.to_string())?;
                st.frame(t, &f);
                Ok(())
            }),
            RosOdometry::ROS_TYPE => decode::<RosOdometry>(m.data).map(|msg| {
                st.report.odometry += 1;
                st.odom = Some(Odometry {
                    v_mps: msg.twist.twist.linear.x,
                    yaw_rate_radps: msg.twist.twist.angular.z,
                });
            }),
            Twist::ROS_TYPE if topic == topics.cmd => {
                decode::<Twist>(m.data).map(|msg| st.command(msg.linear.x, msg.angular.z))
            }
            other => Err(format!("unexpected type {other}")),
        };
        if let Err(e) = r {
            st.reject(topic, e);
        }
    }
    let mut report = st.report;
    report.damage = bag.damage.map(|e| e.to_string());
    Ok(report)
}

/// Replays an LCM event log from `reader` through `controller`; `each` sees every step.
pub fn replay_lcm_log<R: std::io::Read>(
    reader: EventLogReader<R>,
    channels: &LcmChannels,
    controller: &mut Controller,
    each: impl FnMut(&Inputs<'_>, &Outputs),
) -> ExternalReport {
    let mut st = Stepper::new(controller, each);
    let mut frame_buf = FrameBuf::default();
    let mut damage = None;
    for (i, ev) in reader.enumerate() {
        let ev = match ev {
            Ok(ev) => ev,
            Err(e) => {
                damage = Some(format!("after {i} events: {e}"));
                break;
            }
        };
        let ch = ev.channel.as_str();
        let wanted = ch == channels.scan
            || (!channels.camera.is_empty() && ch == channels.camera)
            || (!channels.cmd.is_empty() && ch == channels.cmd);
        if !wanted {
            continue;
        }
        let t = st.time(ev.timestamp_us);
        let r: Result<(), String> = if ch == channels.scan {
            planar_lidar_t::decode(&ev.data)
                .map_err(|e| e.to_string())
                .and_then(|m| {
                    let (lo, hi) = (channels.range_min_m, channels.range_max_m);
                    scan_from_lcm(&m, t, lo, hi, &mut st.scan).map_err(|e| e.to_string())?;
                    st.step(t);
                    Ok(())
                })
        } else if ch == channels.camera {
            image_t::decode(&ev.data)
                .map_err(|e| e.to_string())
                .and_then(|m| {
                    let f = frame_from_lcm(&m, t, &mut frame_buf).map_err(|e| e.to_string())?;
                    st.frame(t, &f);
                    Ok(())
                })
        } else {
            drive_command_t::decode(&ev.data)
                .map(|m| st.command(m.v_mps, m.omega_radps))
                .map_err(|e| e.to_string())
        };
        if let Err(e) = r {
            st.reject(ch, e);
        }
    }
    let mut report = st.report;
    report.damage = damage;
    report
}
