//! The ROS 1 node: subscriptions, the step on each scan, publications, watchdog and reconnects.
//!
//! Transport is roslibrust's native ROS 1 client through its untyped API
//! (`subscribe_any`/`advertise_any`): bytes on the wire are encoded and decoded by
//! [`agrinav_lcm_types::ros1`], so each message type has one definition and one codec, and a
//! hostile length prefix cannot make the node allocate. Publications advertise our type name
//! and full definition (roslibrust derives the md5sum from it; a test checks it equals ours).
//! Subscriptions register as `*` (any type, like rospy's `AnyMsg`); a publisher of the wrong
//! type shows up as undecodable messages in the counters.
//!
//! Timing: the controller steps once per received scan, with the scan's header stamp as its
//! time (so a bag replay gives the same inputs); a camera frame that arrived since the previous
//! step is passed with it (the controller judges its age), and the newest odometry when its
//! stamp is within `input_stale_ms` of the scan's. A watchdog publishes a zero
//! `cmd_vel` whenever no scan arrived for `scan_stale_ms` (wall clock), and on shutdown.

use super::convert::{
    self, CompressedDecoder, ObstacleMarker, ScanConverter, frame_view, mask_image,
    obstacle_markers, twist,
};
use agrinav_controller::lidar::scan::ScanView;
use agrinav_controller::vision::frame::FrameView;
use agrinav_lcm_types::ros1::{
    CameraInfo, CompressedImage, Header, Image, LaserScan, MarkerArray, Odometry, Ros1Message,
    Time, Twist, std_msgs,
};
use bytes::Bytes;
use roslibrust::ros1::{MasterClient, NodeHandle, PublisherAny, SubscriberAny};
use serde::Serialize;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::{Duration, Instant};
use thiserror::Error;

/// Odometry as the controller takes it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OdomSample {
    /// Stamp, µs.
    pub stamp_us: i64,
    /// Forward speed (m/s), `twist.twist.linear.x`.
    pub v_mps: f64,
    /// Yaw rate (rad/s), `twist.twist.angular.z`.
    pub yaw_rate_radps: f64,
}

/// One step's inputs, borrowed from the latest messages.
#[derive(Debug, Clone, Copy)]
pub struct StepIn<'a> {
    /// Step time, µs (the scan's stamp).
    pub time_us: i64,
    /// The scan that triggered the step.
    pub scan: Option<ScanView<'a>>,
    /// The camera frame that arrived since the previous step, if any.
    pub frame: Option<FrameView<'a>>,
    /// Newest odometry within the staleness window.
    pub odom: Option<OdomSample>,
}

/// An eroded track mask (0/255 per pixel, row-major, `width * height` bytes).
#[derive(Debug, Clone, Copy)]
pub struct MaskView<'a> {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Pixels.
    pub data: &'a [u8],
}

/// One step's outputs as the node publishes them.
#[derive(Debug, Clone)]
pub struct StepOut<'a> {
    /// Forward speed command (m/s).
    pub linear_mps: f64,
    /// Yaw-rate command (rad/s, CCW).
    pub angular_radps: f64,
    /// Obstacles in the robot frame.
    pub obstacles: &'a [ObstacleMarker],
    /// The eroded track mask, when the vision half ran this step.
    pub mask: Option<MaskView<'a>>,
    /// Controller diagnostics for `/agrinav/status` (mode, reason, faults...).
    pub status: serde_json::Value,
}

/// What the node steps: agrinav's controller.
pub trait Brain {
    /// One control step.
    fn step(&mut self, input: &StepIn<'_>) -> StepOut<'_>;
}

/// Node settings (topics, frames, timing). Topic names are global (`image_raw` = `/image_raw`).
#[derive(Debug, Clone, PartialEq)]
pub struct NodeSettings {
    /// Master URI (`ROS_MASTER_URI`).
    pub master_uri: String,
    /// Node name.
    pub node_name: String,
    /// LaserScan input.
    pub scan_topic: String,
    /// Camera input: raw `sensor_msgs/Image` topic, or the `CompressedImage` topic when
    /// `compressed` is set. Empty: no camera.
    pub image_topic: String,
    /// Subscribe `image_topic` as `CompressedImage` (JPEG/PNG).
    pub compressed: bool,
    /// Odometry input (empty: none).
    pub odom_topic: String,
    /// CameraInfo input (empty: none).
    pub camera_info_topic: String,
    /// Twist output.
    pub cmd_vel_topic: String,
    /// MarkerArray output.
    pub obstacles_topic: String,
    /// std_msgs/String (JSON) status output.
    pub status_topic: String,
    /// mono8 Image output of the eroded track mask.
    pub mask_topic: String,
    /// Frame of the markers (the robot frame the controller works in).
    pub base_frame: String,
    /// Zero cmd_vel when no scan arrived for this long (ms, wall clock).
    pub scan_stale_ms: u64,
    /// Odometry further than this from the scan stamp is not used (ms).
    pub input_stale_ms: u64,
    /// Watchdog period (ms).
    pub watchdog_ms: u64,
    /// How often the master is asked whether it still knows this node (ms).
    pub master_check_ms: u64,
    /// Stop after this many seconds (0: run until SIGINT/SIGTERM).
    pub duration_s: f64,
}

impl Default for NodeSettings {
    fn default() -> Self {
        NodeSettings {
            master_uri: "http://localhost:11311".into(),
            node_name: "agrinav".into(),
            scan_topic: "/scan".into(),
            image_topic: "/image_raw".into(),
            compressed: false,
            odom_topic: "/odom".into(),
            camera_info_topic: "/camera_info".into(),
            cmd_vel_topic: "/cmd_vel".into(),
            obstacles_topic: "/agrinav/obstacles".into(),
            status_topic: "/agrinav/status".into(),
            mask_topic: "/agrinav/track_mask".into(),
            base_frame: "base_link".into(),
            scan_stale_ms: 500,
            input_stale_ms: 500,
            watchdog_ms: 100,
            master_check_ms: 1000,
            duration_s: 0.0,
        }
    }
}

/// Why the node could not run.
#[derive(Debug, Error)]
pub enum NodeError {
    /// The tokio runtime could not start.
    #[error("starting the async runtime: {0}")]
    Runtime(#[from] std::io::Error),
    /// The first connection to the master failed.
    #[error("connecting to the ROS master at {uri}: {message}")]
    Master {
        /// Master URI.
        uri: String,
        /// roslibrust's error.
        message: String,
    },
}

/// Counters reported in the status and on exit.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct Counters {
    /// Scans received and decoded.
    pub scans: u64,
    /// Camera frames received and decoded.
    pub frames: u64,
    /// Odometry messages received.
    pub odoms: u64,
    /// CameraInfo messages received.
    pub camera_infos: u64,
    /// Controller steps run.
    pub steps: u64,
    /// Messages that could not be decoded or converted, per input.
    pub bad_scans: u64,
    /// Bad camera messages.
    pub bad_frames: u64,
    /// Bad odometry messages.
    pub bad_odoms: u64,
    /// Bad CameraInfo messages.
    pub bad_camera_infos: u64,
    /// Messages dropped because the node fell behind.
    pub lagged: u64,
    /// Watchdog zero commands sent because the scan was stale.
    pub stale_zero_cmds: u64,
    /// Reconnections to the master after it restarted.
    pub reconnects: u64,
    /// Controller steps that panicked (a zero command was sent instead).
    pub step_panics: u64,
    /// Publish calls that failed.
    pub publish_errors: u64,
}

/// Asks the master whether it still knows a node (to notice a master restart).
pub(crate) struct MasterWatch {
    master: MasterClient,
    /// The node's global name (`/agrinav`).
    pub(crate) node_name: String,
}

impl MasterWatch {
    /// A watch on the node behind `nh`, registered as `node_name`.
    pub(crate) async fn new(
        nh: &NodeHandle,
        master_uri: &str,
        node_name: &str,
    ) -> Result<MasterWatch, String> {
        let client_uri = nh.get_client_uri().await.map_err(|e| e.to_string())?;
        let node_name = if node_name.starts_with('/') {
            node_name.to_owned()
        } else {
            format!("/{node_name}")
        };
        let master = MasterClient::new(master_uri, client_uri, format!("{node_name}_health"))
            .await
            .map_err(|e| e.to_string())?;
        Ok(MasterWatch { master, node_name })
    }

    /// Whether the master still lists this node.
    pub(crate) async fn state(&self) -> MasterState {
        let timeout = Duration::from_millis(500);
        match tokio::time::timeout(timeout, self.master.lookup_node(&self.node_name)).await {
            Ok(Ok(_)) => MasterState::Registered,
            _ => match tokio::time::timeout(timeout, self.master.get_uri()).await {
                Ok(Ok(_)) => MasterState::Forgotten,
                _ => MasterState::Down,
            },
        }
    }
}

struct Session {
    _nh: NodeHandle,
    watch: MasterWatch,
    scan: Option<SubscriberAny>,
    image: Option<SubscriberAny>,
    odom: Option<SubscriberAny>,
    camera_info: Option<SubscriberAny>,
    cmd_vel: PublisherAny,
    obstacles: PublisherAny,
    status: PublisherAny,
    mask: PublisherAny,
}

pub(crate) async fn advertise<M: Ros1Message>(
    nh: &NodeHandle,
    topic: &str,
    latching: bool,
) -> Result<PublisherAny, String> {
    nh.advertise_any(topic, M::ROS_TYPE, M::DEFINITION, 4, latching)
        .await
        .map_err(|e| format!("advertising {topic}: {e}"))
}

pub(crate) async fn subscribe(
    nh: &NodeHandle,
    topic: &str,
) -> Result<Option<SubscriberAny>, String> {
    if topic.is_empty() {
        return Ok(None);
    }
    nh.subscribe_any(topic, 4)
        .await
        .map(Some)
        .map_err(|e| format!("subscribing {topic}: {e}"))
}

impl Session {
    async fn open(s: &NodeSettings) -> Result<Session, String> {
        let nh = NodeHandle::new(&s.master_uri, &s.node_name)
            .await
            .map_err(|e| e.to_string())?;
        let watch = MasterWatch::new(&nh, &s.master_uri, &s.node_name).await?;
        let cmd_vel = advertise::<Twist>(&nh, &s.cmd_vel_topic, false).await?;
        let obstacles = advertise::<MarkerArray>(&nh, &s.obstacles_topic, false).await?;
        let status = advertise::<std_msgs::String>(&nh, &s.status_topic, false).await?;
        let mask = advertise::<Image>(&nh, &s.mask_topic, false).await?;
        let scan = subscribe(&nh, &s.scan_topic).await?;
        let image = subscribe(&nh, &s.image_topic).await?;
        let odom = subscribe(&nh, &s.odom_topic).await?;
        let camera_info = subscribe(&nh, &s.camera_info_topic).await?;
        Ok(Session {
            _nh: nh,
            watch,
            scan,
            image,
            odom,
            camera_info,
            cmd_vel,
            obstacles,
            status,
            mask,
        })
    }
}

/// What the periodic master check found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum MasterState {
    /// The master knows this node.
    Registered,
    /// A master answers but does not know this node: it restarted, so register again.
    Forgotten,
    /// No master answers: keep the existing peer connections (ROS 1 topics work without the
    /// master once connected) and check again later.
    Down,
}

/// Waits for the next message of an optional subscription (forever when absent or closed);
/// `None` when the node lagged behind and messages were dropped.
pub(crate) async fn next_of(sub: &mut Option<SubscriberAny>) -> Option<Bytes> {
    match sub {
        Some(s) => match s.next().await {
            Some(m) => m.ok(),
            None => std::future::pending().await,
        },
        None => std::future::pending().await,
    }
}

/// Decodes a message received through `subscribe_any` (the TCPROS frame: `u32` length + body).
pub(crate) fn decode<M: Ros1Message>(bytes: &[u8]) -> Result<M, String> {
    M::from_framed_bytes(bytes).map_err(|e| format!("{}: {e}", M::ROS_TYPE))
}

/// Rate-limited stderr log of bad messages: the first 5, then every 100th.
pub(crate) fn report_bad(count: u64, what: &str, err: &str) {
    report_bad_as("agrinav ros", count, what, err);
}

/// [`report_bad`] for another program name (`agrinav bridge`).
pub(crate) fn report_bad_as(who: &str, count: u64, what: &str, err: &str) {
    if count <= 5 || count.is_multiple_of(100) {
        eprintln!("{who}: bad {what} #{count}: {err}");
    }
}

/// The latest camera input.
enum Camera {
    None,
    Raw(Box<Image>),
    Compressed(CompressedDecoder),
}

struct State<B: Brain> {
    brain: B,
    settings: NodeSettings,
    counters: Counters,
    scan_conv: ScanConverter,
    camera: Camera,
    frame_pending: bool,
    odom: Option<OdomSample>,
    camera_info: Option<(u32, u32)>,
    last_scan_rx: Option<Instant>,
    markers: MarkerArray,
    mask_msg: Image,
    /// The mask of the last step, copied out of the brain (reused).
    mask_buf: Vec<u8>,
    seq: u32,
    last_mode: String,
}

impl<B: Brain> State<B> {
    fn header(&mut self, stamp: Time) -> Header {
        self.seq = self.seq.wrapping_add(1);
        Header {
            seq: self.seq,
            stamp,
            frame_id: self.settings.base_frame.clone(),
        }
    }

    async fn publish<M: Ros1Message>(&mut self, publisher: &PublisherAny, msg: &M) {
        match msg.to_framed_bytes() {
            Ok(b) => {
                if publisher.publish(&b).await.is_err() {
                    self.counters.publish_errors += 1;
                }
            }
            Err(_) => self.counters.publish_errors += 1,
        }
    }

    async fn publish_status(&mut self, session: &Session, extra: serde_json::Value) {
        let mut doc = serde_json::json!({ "counters": &self.counters });
        if let (Some(obj), serde_json::Value::Object(extra)) = (doc.as_object_mut(), extra) {
            obj.extend(extra);
        }
        let msg = std_msgs::String {
            data: doc.to_string(),
        };
        self.publish(&session.status, &msg).await;
    }

    async fn zero(&mut self, session: &Session) {
        self.publish(&session.cmd_vel, &twist(0.0, 0.0)).await;
    }

    async fn on_scan(&mut self, session: &Session, bytes: &[u8]) {
        let msg = match decode::<LaserScan>(bytes) {
            Ok(m) => m,
            Err(e) => {
                self.counters.bad_scans += 1;
                report_bad(self.counters.bad_scans, "scan", &e);
                return;
            }
        };
        let stamp = msg.header.stamp;
        let view = match self.scan_conv.view(&msg) {
            Ok(v) => v,
            Err(e) => {
                self.counters.bad_scans += 1;
                report_bad(self.counters.bad_scans, "scan", &e.to_string());
                return;
            }
        };
        self.counters.scans += 1;
        self.last_scan_rx = Some(Instant::now());
        let time_us = view.stamp_us;
        let window_us = self.settings.input_stale_ms as i64 * 1000;
        let fresh = |t: i64| (time_us - t).abs() <= window_us;
        // A frame goes to the controller once, at the first step after it arrived; the
        // controller tracks its age itself (camera staleness is its decision).
        let frame = match (&self.camera, std::mem::take(&mut self.frame_pending)) {
            (_, false) | (Camera::None, _) => None,
            (Camera::Raw(img), true) => frame_view(img).ok(),
            (Camera::Compressed(d), true) => d.last(),
        };
        let odom = self.odom.filter(|o| fresh(o.stamp_us));
        let input = StepIn {
            time_us,
            scan: Some(view),
            frame,
            odom,
        };
        let brain = &mut self.brain;
        let mask_buf = &mut self.mask_buf;
        let result = catch_unwind(AssertUnwindSafe(|| {
            let out = brain.step(&input);
            let mask = out.mask.map(|m| {
                mask_buf.clear();
                mask_buf.extend_from_slice(m.data);
                (m.width, m.height)
            });
            (
                out.linear_mps,
                out.angular_radps,
                out.obstacles.to_vec(),
                mask,
                out.status,
            )
        }));
        self.counters.steps += 1;
        let Ok((v, w, obstacles, mask, status)) = result else {
            self.counters.step_panics += 1;
            self.zero(session).await;
            self.publish_status(
                session,
                serde_json::json!({"mode": "fault", "reason": "controller panicked"}),
            )
            .await;
            return;
        };
        let cmd = twist(v, w);
        self.publish(&session.cmd_vel, &cmd).await;
        let header = self.header(stamp);
        let mut markers = std::mem::take(&mut self.markers);
        obstacle_markers(&header, &obstacles, &mut markers);
        self.publish(&session.obstacles, &markers).await;
        self.markers = markers;
        if let Some((mw, mh)) = mask {
            let mut img = std::mem::take(&mut self.mask_msg);
            mask_image(&header, mw, mh, &self.mask_buf, &mut img);
            self.publish(&session.mask, &img).await;
            self.mask_msg = img;
        }
        if let Some(mode) = status.get("mode").and_then(|m| m.as_str()) {
            self.last_mode = mode.to_owned();
        }
        let stamp_us = stamp.as_micros();
        self.publish_status(
            session,
            serde_json::json!({"time_us": stamp_us, "cmd": {"linear_mps": v, "angular_radps": w}, "controller": status}),
        )
        .await;
    }

    fn on_image(&mut self, bytes: &[u8]) {
        let ok = if self.settings.compressed {
            if !matches!(self.camera, Camera::Compressed(_)) {
                self.camera = Camera::Compressed(CompressedDecoder::new());
            }
            match (decode::<CompressedImage>(bytes), &mut self.camera) {
                (Ok(m), Camera::Compressed(dec)) => {
                    dec.decode(&m).map(|_| ()).map_err(|e| e.to_string())
                }
                (Ok(_), _) => Err("camera decoder missing".to_owned()),
                (Err(e), _) => Err(e),
            }
        } else {
            match decode::<Image>(bytes) {
                Ok(m) => match convert::frame_view(&m) {
                    Ok(_) => {
                        self.camera = Camera::Raw(Box::new(m));
                        Ok(())
                    }
                    Err(e) => Err(e.to_string()),
                },
                Err(e) => Err(e),
            }
        };
        match ok {
            Ok(()) => {
                self.counters.frames += 1;
                self.frame_pending = true;
            }
            Err(e) => {
                self.counters.bad_frames += 1;
                report_bad(self.counters.bad_frames, "image", &e);
            }
        }
    }

    fn on_odom(&mut self, bytes: &[u8]) {
        match decode::<Odometry>(bytes) {
            Ok(m) if m.twist.twist.linear.x.is_finite() && m.twist.twist.angular.z.is_finite() => {
                self.counters.odoms += 1;
                self.odom = Some(OdomSample {
                    stamp_us: m.header.stamp.as_micros(),
                    v_mps: m.twist.twist.linear.x,
                    yaw_rate_radps: m.twist.twist.angular.z,
                });
            }
            Ok(_) => {
                self.counters.bad_odoms += 1;
                report_bad(self.counters.bad_odoms, "odom", "non-finite twist");
            }
            Err(e) => {
                self.counters.bad_odoms += 1;
                report_bad(self.counters.bad_odoms, "odom", &e);
            }
        }
    }

    fn on_camera_info(&mut self, bytes: &[u8]) {
        match decode::<CameraInfo>(bytes) {
            Ok(m) => {
                self.counters.camera_infos += 1;
                self.camera_info = Some((m.width, m.height));
            }
            Err(e) => {
                self.counters.bad_camera_infos += 1;
                report_bad(self.counters.bad_camera_infos, "camera_info", &e);
            }
        }
    }

    fn scan_is_stale(&self) -> bool {
        let limit = Duration::from_millis(self.settings.scan_stale_ms);
        self.last_scan_rx.is_none_or(|t| t.elapsed() > limit)
    }
}

/// Connects, retrying every second until `deadline` (none: forever).
async fn connect(s: &NodeSettings, deadline: Option<Instant>) -> Option<Session> {
    loop {
        match Session::open(s).await {
            Ok(session) => return Some(session),
            Err(e) => {
                eprintln!(
                    "agrinav ros: master at {} not usable yet: {e}",
                    s.master_uri
                );
            }
        }
        if deadline.is_some_and(|d| Instant::now() >= d) {
            return None;
        }
        tokio::time::sleep(Duration::from_secs(1)).await;
    }
}

#[cfg(unix)]
pub(crate) async fn terminate_signal() {
    use tokio::signal::unix::{SignalKind, signal};
    match (
        signal(SignalKind::interrupt()),
        signal(SignalKind::terminate()),
    ) {
        (Ok(mut i), Ok(mut t)) => {
            tokio::select! {
                _ = i.recv() => {}
                _ = t.recv() => {}
            }
        }
        _ => std::future::pending().await,
    }
}

#[cfg(not(unix))]
pub(crate) async fn terminate_signal() {
    let _ = tokio::signal::ctrl_c().await;
}

/// Runs the node until SIGINT/SIGTERM (or `duration_s`), then sends a zero command,
/// unregisters and returns the counters.
pub fn run<B: Brain>(settings: NodeSettings, brain: B) -> Result<Counters, NodeError> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    rt.block_on(run_async(settings, brain))
}

async fn run_async<B: Brain>(settings: NodeSettings, brain: B) -> Result<Counters, NodeError> {
    let started = Instant::now();
    let stop_at =
        (settings.duration_s > 0.0).then(|| started + Duration::from_secs_f64(settings.duration_s));
    // The first connection must succeed within 10 s: a wrong ROS_MASTER_URI is an error.
    let first_deadline = Some(stop_at.unwrap_or(started + Duration::from_secs(10)));
    let Some(mut session) = connect(&settings, first_deadline).await else {
        return Err(NodeError::Master {
            uri: settings.master_uri.clone(),
            message: "no master answered within the start-up deadline".into(),
        });
    };
    eprintln!(
        "agrinav ros: node {} up, master {}",
        session.watch.node_name, settings.master_uri
    );
    let mut state = State {
        brain,
        camera: Camera::None,
        frame_pending: false,
        counters: Counters::default(),
        scan_conv: ScanConverter::new(),
        odom: None,
        camera_info: None,
        last_scan_rx: None,
        markers: MarkerArray::default(),
        mask_msg: Image::default(),
        mask_buf: Vec::new(),
        seq: 0,
        last_mode: String::new(),
        settings: settings.clone(),
    };
    let mut watchdog = tokio::time::interval(Duration::from_millis(settings.watchdog_ms.max(10)));
    watchdog.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut last_master_check = Instant::now();
    let shutdown = terminate_signal();
    tokio::pin!(shutdown);
    loop {
        tokio::select! {
            _ = &mut shutdown => break,
            m = next_of(&mut session.scan) => match m {
                Some(b) => state.on_scan(&session, &b).await,
                None => state.counters.lagged += 1,
            },
            m = next_of(&mut session.image) => match m {
                Some(b) => state.on_image(&b),
                None => state.counters.lagged += 1,
            },
            m = next_of(&mut session.odom) => match m {
                Some(b) => state.on_odom(&b),
                None => state.counters.lagged += 1,
            },
            m = next_of(&mut session.camera_info) => match m {
                Some(b) => state.on_camera_info(&b),
                None => state.counters.lagged += 1,
            },
            _ = watchdog.tick() => {
                if stop_at.is_some_and(|t| Instant::now() >= t) {
                    break;
                }
                if state.scan_is_stale() {
                    state.counters.stale_zero_cmds += 1;
                    state.zero(&session).await;
                    if state.counters.stale_zero_cmds % 10 == 1 {
                        state.publish_status(&session, serde_json::json!({"mode": "stale", "reason": "no scan"})).await;
                    }
                }
                if last_master_check.elapsed() >= Duration::from_millis(settings.master_check_ms) {
                    last_master_check = Instant::now();
                    if session.watch.state().await == MasterState::Forgotten {
                        eprintln!("agrinav ros: the master restarted; registering again");
                        // Stop the robot through the existing peer connections first.
                        state.zero(&session).await;
                        match Session::open(&settings).await {
                            Ok(s) => {
                                session = s;
                                state.counters.reconnects += 1;
                                eprintln!("agrinav ros: registered again");
                            }
                            Err(e) => eprintln!("agrinav ros: registering again failed ({e}); retrying"),
                        }
                    }
                }
            }
        }
    }
    state.zero(&session).await;
    state
        .publish_status(
            &session,
            serde_json::json!({"mode": "shutdown", "reason": "node stopping"}),
        )
        .await;
    // Give the TCPROS writer tasks a moment to flush the zero command.
    tokio::time::sleep(Duration::from_millis(200)).await;
    drop(session);
    tokio::time::sleep(Duration::from_millis(100)).await;
    Ok(state.counters)
}

/// A `name:=value` command-line argument the node does not understand.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error(
    "unknown ROS remapping {0:?}: remap one of the node's topics (scan, image_raw, odom, camera_info, cmd_vel, ...) or __name/__ns/__log/__master/__ip/__hostname"
)]
pub struct RemapError(pub String);

impl NodeSettings {
    /// Applies roslaunch/rosrun style arguments: `__name:=N`, `__ns:=NS` (prefixes relative
    /// topic names), `__master:=URI`, `__log:=F` (ignored), `__ip`/`__hostname` (exported as
    /// ROS_IP/ROS_HOSTNAME by the caller, ignored here), and topic remaps `from:=to`, where
    /// `from` is one of the node's topic names with or without the leading `/`.
    pub fn apply_ros_args(&mut self, args: &[String]) -> Result<(), RemapError> {
        for arg in args {
            let Some((from, to)) = arg.split_once(":=") else {
                return Err(RemapError(arg.clone()));
            };
            match from {
                "__name" => self.node_name = to.to_owned(),
                "__master" => self.master_uri = to.to_owned(),
                "__log" | "__ip" | "__hostname" => {}
                "__ns" => {
                    let ns = to.trim_end_matches('/');
                    for t in self.topics_mut() {
                        if !t.is_empty() && !t.starts_with('/') {
                            *t = format!("{ns}/{t}");
                        }
                    }
                }
                _ => {
                    let key = from.trim_start_matches('/');
                    let mut hit = false;
                    for t in self.topics_mut() {
                        if t.trim_start_matches('/') == key {
                            *t = to.to_owned();
                            hit = true;
                        }
                    }
                    if !hit {
                        return Err(RemapError(arg.clone()));
                    }
                }
            }
        }
        Ok(())
    }

    fn topics_mut(&mut self) -> [&mut String; 8] {
        [
            &mut self.scan_topic,
            &mut self.image_topic,
            &mut self.odom_topic,
            &mut self.camera_info_topic,
            &mut self.cmd_vel_topic,
            &mut self.obstacles_topic,
            &mut self.status_topic,
            &mut self.mask_topic,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// roslibrust derives the md5sum it advertises from our definition text: it must be ours.
    #[test]
    fn advertised_md5sums_equal_ours() {
        fn check<M: Ros1Message>() {
            let md5 = roslibrust::md5sum::from_message_definition(M::ROS_TYPE, M::DEFINITION)
                .expect("definition parses");
            assert_eq!(md5, M::MD5SUM, "{}", M::ROS_TYPE);
        }
        check::<Twist>();
        check::<MarkerArray>();
        check::<std_msgs::String>();
        check::<Image>();
        check::<LaserScan>();
        check::<CompressedImage>();
        check::<Odometry>();
        check::<CameraInfo>();
    }

    #[test]
    fn roslaunch_args_rename_node_and_remap_topics() {
        let mut s = NodeSettings::default();
        let args: Vec<String> = [
            "__name:=nav",
            "__log:=/tmp/x.log",
            "scan:=/front/scan",
            "/cmd_vel:=/mobile_base/cmd_vel",
        ]
        .iter()
        .map(|a| a.to_string())
        .collect();
        s.apply_ros_args(&args).unwrap();
        assert_eq!(s.node_name, "nav");
        assert_eq!(s.scan_topic, "/front/scan");
        assert_eq!(s.cmd_vel_topic, "/mobile_base/cmd_vel");
        assert_eq!(
            s.apply_ros_args(&["lidar:=/x".to_string()]),
            Err(RemapError("lidar:=/x".into()))
        );
        assert!(s.apply_ros_args(&["plain".to_string()]).is_err());
    }
}
