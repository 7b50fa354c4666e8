//! The LCM node: subscribes to bot_core scans and images, steps the controller on the newest
//! data, publishes `agrinav.drive_command_t`, `agrinav.status_t` and `agrinav.obstacle_list_t`.
//!
//! Timing. The controller is stepped about once per `period_s` (its configured period), in step
//! with the scans: a step runs as soon as a new scan arrives once at least half a period has
//! passed since the previous step (low scan-in to command-out latency, at most twice the
//! period's rate). While scans are flowing (the newest is younger than two periods) a step
//! without a new scan waits 1.5 periods, so a scan arriving a little late is not preceded by a
//! scan-less step that would then hold it back; without recent scans steps run every period, so
//! stale inputs are still noticed and acted on. Time given to the controller is the
//! node's monotonic clock (µs since the node started); sensor stamps are receive times on the
//! same clock, because bot_core `utime`s come from other machines' wall clocks.
//!
//! Safety. When no well-formed scan has arrived within `stale_after_s`, the node publishes a zero
//! command (mode STOP) whatever the controller says, and counts it in `status_t.stale_stops`.
//! On shutdown (SIGINT/SIGTERM set the flag passed in) it publishes a final zero command.
//! Malformed messages (undecodable, or decodable but unusable) are counted and flagged in the
//! status (`FAULT_MALFORMED_MESSAGE`), never fatal.

use super::convert::{FrameBuf, frame_from_lcm, scan_from_lcm};
use super::transport::{Handled, Lcm, LcmError};
use agrinav_controller::Config;
use agrinav_controller::lidar::Scan;
use agrinav_controller::step::{Controller, Inputs, Mode, Outputs, ScanInput, SensorPose};
use agrinav_lcm_types::lcm::LcmType;
use agrinav_lcm_types::lcm::agrinav::{drive_command_t, obstacle_list_t, obstacle_t, status_t};
use agrinav_lcm_types::lcm::bot_core::{image_t, planar_lidar_t};
use std::cell::RefCell;
use std::rc::Rc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Channel names the node uses.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Channels {
    /// bot_core.planar_lidar_t in.
    pub scan: String,
    /// bot_core.image_t in.
    pub camera: String,
    /// agrinav.drive_command_t out.
    pub command: String,
    /// agrinav.status_t out.
    pub status: String,
    /// agrinav.obstacle_list_t out.
    pub obstacles: String,
}

impl Default for Channels {
    fn default() -> Self {
        Channels {
            scan: "LIDAR".into(),
            camera: "CAMERA".into(),
            command: "AGRINAV_CMD".into(),
            status: "AGRINAV_STATUS".into(),
            obstacles: "AGRINAV_OBSTACLES".into(),
        }
    }
}

/// How the node runs (the controller's own parameters come from its [`Config`]).
#[derive(Debug, Clone, PartialEq)]
pub struct NodeOptions {
    /// Channel names.
    pub channels: Channels,
    /// A scan older than this (s, receive time) stops the robot.
    pub stale_after_s: f64,
    /// Smallest valid range (m); bot_core scans carry no limits.
    pub range_min_m: f32,
    /// Largest valid range (m).
    pub range_max_m: f32,
    /// Where the LiDAR sits on the robot; `None` uses the calibrated `[lidar]` pose of the
    /// controller config.
    pub lidar_pose: Option<SensorPose>,
    /// Stop after this many steps (0: run until the shutdown flag is set).
    pub max_steps: u64,
}

impl Default for NodeOptions {
    fn default() -> Self {
        NodeOptions {
            channels: Channels::default(),
            stale_after_s: 0.5,
            range_min_m: 0.05,
            range_max_m: 30.0,
            lidar_pose: None,
            max_steps: 0,
        }
    }
}

/// Why the node cannot run.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// The controller rejected its configuration.
    #[error("controller config: {0}")]
    Config(#[from] agrinav_controller::ConfigError),
    /// An option is out of range.
    #[error("node option {name}: {reason}")]
    Option {
        /// Option name.
        name: &'static str,
        /// What is wrong.
        reason: &'static str,
    },
    /// The LCM transport failed.
    #[error(transparent)]
    Lcm(#[from] LcmError),
}

/// Counters the node keeps (also published in every `status_t`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct NodeStats {
    /// Controller steps run.
    pub steps: u64,
    /// Well-formed scans received.
    pub scans_received: u64,
    /// Well-formed images received.
    pub images_received: u64,
    /// Scans dropped as malformed.
    pub malformed_scans: u64,
    /// Images dropped as malformed.
    pub malformed_images: u64,
    /// Steps that published a zero command because the scan was stale.
    pub stale_stops: u64,
    /// Panics caught in LCM callbacks.
    pub callback_panics: u64,
}

/// The newest message of one input channel and its counters.
struct Latest<T> {
    msg: Option<T>,
    at: Option<Instant>,
    new: bool,
    received: u64,
    malformed: u64,
}

impl<T> Default for Latest<T> {
    fn default() -> Self {
        Latest {
            msg: None,
            at: None,
            new: false,
            received: 0,
            malformed: 0,
        }
    }
}

impl<T> Latest<T> {
    /// The newest message decoded but could not be used: count it as malformed instead.
    fn reject(&mut self) {
        self.received = self.received.saturating_sub(1);
        self.malformed += 1;
    }
}

#[derive(Default)]
struct Inbox {
    scan: Latest<planar_lidar_t>,
    image: Latest<image_t>,
    malformed_since_step: bool,
    steps: u64,
    stale_stops: u64,
}

/// Subscribes to `channel`, keeping the newest well-formed `T` in the slot `slot` picks.
fn subscribe_latest<T: LcmType + 'static>(
    lcm: &mut Lcm,
    channel: &str,
    inbox: &Rc<RefCell<Inbox>>,
    slot: fn(&mut Inbox) -> &mut Latest<T>,
) -> Result<(), LcmError> {
    let inbox = inbox.clone();
    lcm.subscribe(&exact(channel), move |m| {
        let decoded = T::decode(m.data);
        let mut ib = inbox.borrow_mut();
        match decoded {
            Ok(v) => {
                let l = slot(&mut ib);
                l.msg = Some(v);
                l.new = true;
                l.at = Some(Instant::now());
                l.received += 1;
            }
            Err(_) => {
                slot(&mut ib).malformed += 1;
                ib.malformed_since_step = true;
            }
        }
    })?;
    Ok(())
}

/// The node: one LCM instance, one controller, the buffers they share.
pub struct Node {
    lcm: Lcm,
    controller: Controller,
    opts: NodeOptions,
    period: Duration,
    inbox: Rc<RefCell<Inbox>>,
    start: Instant,
    last_step: Option<Instant>,
    last_good_scan: Option<Instant>,
    scan: Scan,
    frame_buf: FrameBuf,
    out: Outputs,
    tx: Vec<u8>,
    cmd: drive_command_t,
    status: status_t,
    obstacles: obstacle_list_t,
}

impl std::fmt::Debug for Node {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Node")
            .field("opts", &self.opts)
            .finish_non_exhaustive()
    }
}

impl Node {
    /// Builds the node on an existing LCM instance and subscribes to the input channels.
    pub fn new(mut lcm: Lcm, cfg: Config, opts: NodeOptions) -> Result<Node, NodeError> {
        let period_s = cfg.step.period_s;
        if !(opts.stale_after_s.is_finite() && opts.stale_after_s > 0.0) {
            return Err(NodeError::Option {
                name: "stale_after_s",
                reason: "must be a positive number of seconds",
            });
        }
        if !(opts.range_min_m >= 0.0 && opts.range_max_m > opts.range_min_m) {
            return Err(NodeError::Option {
                name: "range_min_m/range_max_m",
                reason: "need 0 <= range_min_m < range_max_m",
            });
        }
        let controller = Controller::new(cfg)?;
        let inbox = Rc::new(RefCell::new(Inbox::default()));
        subscribe_latest(&mut lcm, &opts.channels.scan, &inbox, |ib| &mut ib.scan)?;
        subscribe_latest(&mut lcm, &opts.channels.camera, &inbox, |ib| &mut ib.image)?;
        Ok(Node {
            lcm,
            controller,
            period: Duration::from_secs_f64(period_s),
            opts,
            inbox,
            start: Instant::now(),
            last_step: None,
            last_good_scan: None,
            scan: Scan::default(),
            frame_buf: FrameBuf::default(),
            out: Outputs::default(),
            tx: Vec::new(),
            cmd: drive_command_t::default(),
            status: status_t::default(),
            obstacles: obstacle_list_t::default(),
        })
    }

    /// The LCM instance (to publish or subscribe beside the node, e.g. on memq:// in tests).
    pub fn lcm_mut(&mut self) -> &mut Lcm {
        &mut self.lcm
    }

    /// Counters so far.
    pub fn stats(&self) -> NodeStats {
        let ib = self.inbox.borrow();
        NodeStats {
            steps: ib.steps,
            scans_received: ib.scan.received,
            images_received: ib.image.received,
            malformed_scans: ib.scan.malformed,
            malformed_images: ib.image.malformed,
            stale_stops: ib.stale_stops,
            callback_panics: self.lcm.callback_panics(),
        }
    }

    /// The outputs of the latest step.
    pub fn outputs(&self) -> &Outputs {
        &self.out
    }

    /// Dispatches waiting messages (at most `max` of them) without blocking.
    pub fn drain(&mut self, max: usize) -> Result<usize, NodeError> {
        let mut n = 0;
        while n < max {
            match self.lcm.handle_timeout(Duration::ZERO)? {
                Handled::Message => n += 1,
                Handled::Timeout | Handled::EndOfLog => break,
            }
        }
        Ok(n)
    }

    /// True when a step is due at `now`: a new scan after at least half a period; otherwise
    /// after 1.5 periods while scans are flowing, or one period when they are not.
    pub fn step_due(&self, now: Instant) -> bool {
        let Some(last) = self.last_step else {
            return true;
        };
        let since = now.saturating_duration_since(last);
        let inbox = self.inbox.borrow();
        if inbox.scan.new {
            return since >= self.period / 2;
        }
        let flowing = inbox
            .scan
            .at
            .is_some_and(|t| now.saturating_duration_since(t) < self.period * 2);
        since
            >= if flowing {
                self.period * 3 / 2
            } else {
                self.period
            }
    }

    fn next_due(&self, now: Instant) -> Duration {
        let Some(last) = self.last_step else {
            return Duration::ZERO;
        };
        (last + self.period).saturating_duration_since(now)
    }

    /// Runs until `shutdown` is set (or `max_steps` steps), then publishes a zero command.
    pub fn run(&mut self, shutdown: &AtomicBool) -> Result<NodeStats, NodeError> {
        while !shutdown.load(Ordering::Relaxed) {
            if self.opts.max_steps > 0 && self.stats().steps >= self.opts.max_steps {
                break;
            }
            let now = Instant::now();
            if self.step_due(now) {
                // A scan waits: step on it first, the frame's vision work comes after.
                self.step_inner(now, false)?;
                continue;
            }
            if self.prepare_new_frame() {
                continue;
            }
            // Wake when a message waits, at the latest when the period is up (then re-check),
            // and every 50 ms for the shutdown flag.
            let wait = self.next_due(now).max(Duration::from_millis(1));
            if self.lcm.wait_readable(wait.min(Duration::from_millis(50))) {
                self.drain(64)?;
            }
        }
        self.publish_stop("shutdown")?;
        Ok(self.stats())
    }

    /// Hands a newly arrived camera frame to the controller's vision now
    /// ([`Controller::prepare_frame`]), so that the next step, which a scan triggers, does only
    /// the LiDAR work. True if there was one. A frame that cannot be converted is counted as
    /// malformed.
    pub fn prepare_new_frame(&mut self) -> bool {
        let mut inbox = self.inbox.borrow_mut();
        if !std::mem::take(&mut inbox.image.new) {
            return false;
        }
        let Some(img) = inbox.image.msg.as_ref() else {
            return false;
        };
        let at = inbox.image.at.map_or(0, |t| self.micros(t));
        match frame_from_lcm(img, at, &mut self.frame_buf) {
            Ok(frame) => self.controller.prepare_frame(&frame),
            Err(_) => {
                inbox.image.reject();
                inbox.malformed_since_step = true;
            }
        }
        true
    }

    /// Runs one step at `now` on the newest data (a new frame included) and publishes its
    /// outputs.
    pub fn step(&mut self, now: Instant) -> Result<(), NodeError> {
        self.step_inner(now, true)
    }

    fn step_inner(&mut self, now: Instant, with_frame: bool) -> Result<(), NodeError> {
        if with_frame {
            self.prepare_new_frame();
        }
        self.last_step = Some(now);
        let time_us = self.micros(now);
        let mut inbox = self.inbox.borrow_mut();
        let malformed = std::mem::take(&mut inbox.malformed_since_step);
        let scan_ok = std::mem::take(&mut inbox.scan.new) && {
            let at = inbox.scan.at.map_or(time_us, |t| self.micros(t));
            let converted = inbox.scan.msg.as_ref().map(|m| {
                let (lo, hi) = (self.opts.range_min_m, self.opts.range_max_m);
                scan_from_lcm(m, at, lo, hi, &mut self.scan)
            });
            let ok = matches!(converted, Some(Ok(())));
            if !ok {
                inbox.scan.reject();
            }
            ok
        };
        if scan_ok {
            self.last_good_scan = inbox.scan.at;
        }
        let inputs = Inputs {
            time_us,
            scan: scan_ok.then(|| ScanInput {
                scan: self.scan.view(),
                sensor_pose: self.opts.lidar_pose,
            }),
            frame: None,
            odometry: None,
        };
        self.controller.step_into(&inputs, &mut self.out);
        // Stale: no usable scan within the limit (a stream of unusable scans is stale too).
        let scan_stale = self.last_good_scan.is_none_or(|t| {
            now.saturating_duration_since(t).as_secs_f64() > self.opts.stale_after_s
        });
        inbox.steps += 1;
        if scan_stale {
            inbox.stale_stops += 1;
        }
        let scan_utime = inbox.scan.msg.as_ref().map_or(0, |s| s.utime);
        drop(inbox);
        let stats = self.stats();
        let out = &self.out;
        self.cmd = drive_command_t {
            utime: time_us,
            v_mps: out.v_mps,
            omega_radps: out.omega_radps,
            left_wheel_radps: out.wheel_left_radps,
            right_wheel_radps: out.wheel_right_radps,
            left_wheel_rpm: out.wheel_left_rpm,
            right_wheel_rpm: out.wheel_right_rpm,
            mode: out.mode as i8,
        };
        let mut reason = format!("{:?}", out.reason);
        if scan_stale {
            zero(&mut self.cmd);
            reason = format!("node: no scan within {} s", self.opts.stale_after_s);
        }
        let mut faults = out.faults.0 as i32;
        if malformed {
            faults |= status_t::FAULT_MALFORMED_MESSAGE;
        }
        self.fill_status(time_us, reason, faults, &stats);
        self.obstacles.utime = time_us;
        self.obstacles.scan_utime = scan_utime;
        self.obstacles.obstacles.clear();
        self.obstacles
            .obstacles
            .extend(self.out.obstacles.iter().map(|o| obstacle_t {
                x_m: o.x_m,
                y_m: o.y_m,
                danger_radius_m: o.danger_radius_m,
                diameter_m: o.diameter_m,
                point_count: i32::try_from(o.point_count).unwrap_or(i32::MAX),
            }));
        self.obstacles.nobstacles = self.obstacles.obstacles.len() as i32;
        self.publish_all()
    }

    fn fill_status(&mut self, time_us: i64, reason: String, faults: i32, stats: &NodeStats) {
        let out = &self.out;
        let clamp = |v: u64| i64::try_from(v).unwrap_or(i64::MAX);
        self.status = status_t {
            utime: time_us,
            mode: self.cmd.mode,
            reason: out.reason as i32,
            mode_reason: reason,
            input_faults: faults,
            safety_flags: out.safety.0 as i32,
            track_found: out.vision.track_found,
            lateral_offset_m: out.vision.lateral_offset_m,
            track_angle_rad: out.vision.track_angle_rad,
            steps: clamp(stats.steps),
            scans_received: clamp(stats.scans_received),
            images_received: clamp(stats.images_received),
            malformed_scans: clamp(stats.malformed_scans),
            malformed_images: clamp(stats.malformed_images),
            stale_stops: clamp(stats.stale_stops),
        };
    }

    fn publish_all(&mut self) -> Result<(), NodeError> {
        let ch = &self.opts.channels;
        self.lcm.publish_msg(&ch.command, &self.cmd, &mut self.tx)?;
        self.lcm
            .publish_msg(&ch.status, &self.status, &mut self.tx)?;
        self.lcm
            .publish_msg(&ch.obstacles, &self.obstacles, &mut self.tx)?;
        Ok(())
    }

    /// Publishes a zero command (mode STOP) and a status saying why.
    pub fn publish_stop(&mut self, why: &str) -> Result<(), NodeError> {
        let time_us = self.micros(Instant::now());
        zero(&mut self.cmd);
        self.cmd.utime = time_us;
        let stats = self.stats();
        let faults = self.out.faults.0 as i32;
        self.fill_status(time_us, format!("node: {why}"), faults, &stats);
        let ch = &self.opts.channels;
        self.lcm.publish_msg(&ch.command, &self.cmd, &mut self.tx)?;
        self.lcm
            .publish_msg(&ch.status, &self.status, &mut self.tx)?;
        Ok(())
    }

    fn micros(&self, t: Instant) -> i64 {
        i64::try_from(t.saturating_duration_since(self.start).as_micros()).unwrap_or(i64::MAX)
    }
}

fn zero(cmd: &mut drive_command_t) {
    cmd.v_mps = 0.0;
    cmd.omega_radps = 0.0;
    cmd.left_wheel_radps = 0.0;
    cmd.right_wheel_radps = 0.0;
    cmd.left_wheel_rpm = 0.0;
    cmd.right_wheel_rpm = 0.0;
    cmd.mode = Mode::Stop as i8;
}

/// A regex matching exactly `channel` (liblcm subscribes by POSIX regex).
pub(crate) fn exact(channel: &str) -> String {
    let mut s = String::with_capacity(channel.len() + 2);
    for c in channel.chars() {
        if "\\^$.|?*+()[]{}".contains(c) {
            s.push('\\');
        }
        s.push(c);
    }
    s
}

/// A flag that SIGINT and SIGTERM set (for [`Node::run`]).
pub fn shutdown_on_signals() -> std::io::Result<std::sync::Arc<AtomicBool>> {
    let flag = std::sync::Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, flag.clone())?;
    }
    Ok(flag)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// (channel, bytes) of every agrinav output seen on the memq instance.
    type Seen = Rc<RefCell<Vec<(String, Vec<u8>)>>>;

    struct Rig {
        node: Node,
        got: Seen,
    }

    fn rig() -> Rig {
        let mut lcm = Lcm::new("memq://").unwrap();
        let got = Rc::new(RefCell::new(Vec::new()));
        let g = got.clone();
        lcm.subscribe("AGRINAV_.*", move |m| {
            g.borrow_mut()
                .push((m.channel.to_string(), m.data.to_vec()))
        })
        .unwrap();
        let node = Node::new(lcm, Config::default(), NodeOptions::default()).unwrap();
        Rig { node, got }
    }

    impl Rig {
        fn publish(&mut self, ch: &str, data: &[u8]) {
            self.node.lcm_mut().publish(ch, data).unwrap();
            self.node.drain(16).unwrap();
        }
        fn step(&mut self, now: Instant) -> (drive_command_t, status_t, Option<obstacle_list_t>) {
            self.got.borrow_mut().clear();
            self.node.step(now).unwrap();
            self.node.drain(16).unwrap();
            self.last()
        }
        fn last(&self) -> (drive_command_t, status_t, Option<obstacle_list_t>) {
            let got = self.got.borrow();
            let find = |c: &str| {
                got.iter()
                    .rev()
                    .find(|(ch, _)| ch == c)
                    .map(|(_, d)| d.clone())
            };
            (
                drive_command_t::decode(&find("AGRINAV_CMD").unwrap()).unwrap(),
                status_t::decode(&find("AGRINAV_STATUS").unwrap()).unwrap(),
                find("AGRINAV_OBSTACLES").map(|d| obstacle_list_t::decode(&d).unwrap()),
            )
        }
    }

    fn open_field_scan() -> Vec<u8> {
        let n = 720;
        planar_lidar_t {
            utime: 1_700_000_000_000_000,
            nranges: n,
            ranges: vec![8.0; n as usize],
            rad0: -std::f32::consts::PI,
            radstep: 2.0 * std::f32::consts::PI / n as f32,
            ..Default::default()
        }
        .encode()
        .unwrap()
    }

    #[test]
    fn no_scan_means_zero_command_and_a_stale_stop() {
        let mut r = rig();
        let (cmd, st, _) = r.step(Instant::now());
        assert_eq!(
            (cmd.v_mps, cmd.omega_radps, cmd.mode),
            (0.0, 0.0, drive_command_t::MODE_STOP)
        );
        assert_eq!(st.stale_stops, 1);
        assert!(
            st.input_faults & status_t::FAULT_SCAN_MISSING != 0,
            "{st:?}"
        );
        assert!(st.mode_reason.contains("no scan"), "{}", st.mode_reason);
    }

    #[test]
    fn scans_are_counted_and_reach_the_controller() {
        let mut r = rig();
        r.publish("LIDAR", &open_field_scan());
        let (_, st, obs) = r.step(Instant::now());
        assert_eq!(
            (st.scans_received, st.malformed_scans, st.stale_stops),
            (1, 0, 0)
        );
        assert_eq!(
            st.input_faults & (status_t::FAULT_SCAN_MISSING | status_t::FAULT_SCAN_STALE),
            0
        );
        let obs = obs.unwrap();
        assert_eq!(obs.scan_utime, 1_700_000_000_000_000);
        assert_eq!(obs.nobstacles as usize, obs.obstacles.len());
        assert_eq!(
            r.node.outputs().faults.0 as i32 & status_t::FAULT_SCAN_INVALID,
            0
        );
    }

    #[test]
    fn malformed_messages_are_counted_never_fatal() {
        let mut r = rig();
        r.publish("LIDAR", &[1, 2, 3]);
        let mut bad = open_field_scan();
        bad.truncate(bad.len() - 1);
        r.publish("LIDAR", &bad);
        r.publish("CAMERA", b"\xde\xad");
        // Decodes, but is an unsupported pixel format: counted when stepped.
        let yuyv = image_t {
            width: 2,
            height: 1,
            row_stride: 4,
            pixelformat: image_t::PIXEL_FORMAT_YUYV,
            size: 4,
            data: vec![0; 4],
            ..Default::default()
        };
        r.publish("CAMERA", &yuyv.encode().unwrap());
        let (_, st, _) = r.step(Instant::now());
        assert_eq!(
            (st.malformed_scans, st.malformed_images, st.images_received),
            (2, 2, 0)
        );
        assert!(st.input_faults & status_t::FAULT_MALFORMED_MESSAGE != 0);
        // The flag clears on the next step; the counters stay.
        let (_, st, _) = r.step(Instant::now());
        assert_eq!(st.input_faults & status_t::FAULT_MALFORMED_MESSAGE, 0);
        assert_eq!(st.malformed_scans, 2);
    }

    #[test]
    fn stale_scan_stops_the_robot() {
        let mut r = rig();
        r.publish("LIDAR", &open_field_scan());
        let t0 = Instant::now();
        let (_, st, _) = r.step(t0);
        assert_eq!(st.stale_stops, 0);
        let (cmd, st, _) = r.step(t0 + Duration::from_secs(2));
        assert_eq!(
            (cmd.v_mps, cmd.omega_radps, cmd.mode),
            (0.0, 0.0, drive_command_t::MODE_STOP)
        );
        assert_eq!(st.stale_stops, 1);
    }

    #[test]
    fn unusable_scans_count_as_malformed_and_stale() {
        let mut r = rig();
        let empty = planar_lidar_t::default().encode().unwrap();
        let t0 = Instant::now();
        for k in 0..3 {
            r.publish("LIDAR", &empty);
            let (cmd, st, _) = r.step(t0 + Duration::from_millis(100 * k));
            assert_eq!(cmd.mode, drive_command_t::MODE_STOP);
            assert_eq!((st.scans_received, st.malformed_scans), (0, k as i64 + 1));
            assert_eq!(st.stale_stops, k as i64 + 1);
        }
    }

    #[test]
    fn steps_are_due_on_new_scans_or_at_the_period() {
        let mut r = rig();
        let t0 = Instant::now();
        assert!(r.node.step_due(t0));
        r.step(t0);
        // No scans: one step per period.
        assert!(!r.node.step_due(t0 + Duration::from_millis(60)));
        assert!(r.node.step_due(t0 + Duration::from_millis(100)));
        // A new scan: due after half a period.
        r.publish("LIDAR", &open_field_scan());
        assert!(!r.node.step_due(t0 + Duration::from_millis(40)));
        assert!(r.node.step_due(t0 + Duration::from_millis(60)));
        // Scans flowing but none new since the last step: wait 1.5 periods for the next one.
        let t1 = Instant::now();
        r.step(t1);
        assert!(!r.node.step_due(t1 + Duration::from_millis(120)));
        assert!(r.node.step_due(t1 + Duration::from_millis(150)));
    }

    #[test]
    fn shutdown_publishes_a_zero_command() {
        let mut r = rig();
        r.publish("LIDAR", &open_field_scan());
        let flag = AtomicBool::new(true);
        r.got.borrow_mut().clear();
        let stats = r.node.run(&flag).unwrap();
        r.node.drain(16).unwrap();
        let (cmd, st, _) = r.last();
        assert_eq!((cmd.v_mps, cmd.mode), (0.0, drive_command_t::MODE_STOP));
        assert_eq!(st.mode_reason, "node: shutdown");
        assert_eq!(stats.scans_received, 1);
    }

    #[test]
    fn exact_escapes_regex_characters() {
        assert_eq!(exact("A.B"), "A\\.B");
        assert_eq!(exact("LIDAR"), "LIDAR");
    }
}
