//! `agrinav bridge`: a transport that translates between ROS 1 and LCM both ways, so that a
//! mixed stack can run the controller on either bus. The field mapping is [`super::lcm_map`]'s.
//!
//! | from | to | default names |
//! |---|---|---|
//! | ROS `sensor_msgs/LaserScan` | LCM `bot_core.planar_lidar_t` | `/scan` -> `LIDAR` |
//! | ROS `sensor_msgs/Image` | LCM `bot_core.image_t` (raw) | `/image_raw` -> `CAMERA` |
//! | ROS `sensor_msgs/CompressedImage` | LCM `bot_core.image_t` (MJPEG; PNG decoded) | `/image_raw/compressed` -> `CAMERA` |
//! | LCM `bot_core.planar_lidar_t` | ROS `LaserScan` | `LIDAR` -> `/scan` |
//! | LCM `bot_core.image_t` raw / MJPEG | ROS `Image` / `CompressedImage` | `CAMERA` -> `/image_raw` / `/image_raw/compressed` |
//! | LCM `agrinav.drive_command_t` | ROS `geometry_msgs/Twist` | `AGRINAV_CMD` -> `/cmd_vel` |
//!
//! An empty topic or channel name switches the mappings that use it off; [`BridgeSettings`]
//! also switches whole directions off.
//!
//! Loops. With both directions on the same names, what the bridge publishes on one bus comes
//! back to its own subscriptions on that bus (udpm loops multicast back to the host; a ROS
//! node's subscription connects to its own publication too). The bridge remembers a hash of
//! every message it published (per topic/channel, the last [`ECHO_MEMORY`] messages of the
//! last [`ECHO_TTL`]) and drops a received message that equals one of them (counted in
//! [`BridgeCounters::echoes_dropped`]) instead of translating it back.
//!
//! Threads. ROS runs on a tokio runtime (roslibrust). LCM runs on two threads that own their
//! own `Lcm` instance each (liblcm handles are not `Send`): a receiver that handles messages and
//! hands their bytes to the ROS side through a bounded queue (overflow is counted as
//! `lagged`), and a publisher that publishes what the ROS side queues. Malformed messages on
//! either bus are counted, never fatal. SIGINT/SIGTERM end the bridge cleanly. When the ROS master
//! restarts, the bridge registers again (checked every second, as `agrinav ros` does).

use super::convert::CompressedDecoder;
use super::lcm_map::{
    LcmScanDefaults, MapError, RosImage, command_to_twist, compressed_to_lcm, image_from_lcm,
    image_to_lcm, scan_from_lcm, scan_to_lcm,
};
use super::node::{
    MasterState, MasterWatch, advertise, decode, next_of, report_bad_as, subscribe,
    terminate_signal,
};
use crate::lcm::node::exact;
use crate::lcm::{Handled, Lcm, LcmError};
use agrinav_lcm_types::lcm::LcmType;
use agrinav_lcm_types::lcm::agrinav::drive_command_t;
use agrinav_lcm_types::lcm::bot_core::{image_t, planar_lidar_t};
use agrinav_lcm_types::ros1::{CompressedImage, Image, LaserScan, Ros1Message, Twist};
use roslibrust::ros1::{NodeHandle, PublisherAny, SubscriberAny};
use serde::Serialize;
use std::collections::VecDeque;
use std::hash::{DefaultHasher, Hash, Hasher};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};
use thiserror::Error;

/// How many published messages per bus the loop filter remembers.
pub const ECHO_MEMORY: usize = 256;
/// How long the loop filter remembers a published message.
pub const ECHO_TTL: Duration = Duration::from_secs(2);
/// How often the master is asked whether it still knows the bridge.
const MASTER_CHECK: Duration = Duration::from_secs(1);
/// Messages from LCM waiting for the ROS side before new ones are dropped.
const LCM_QUEUE: usize = 64;

/// Topic and channel names, directions and the fields one bus has and the other lacks.
#[derive(Debug, Clone, PartialEq)]
pub struct BridgeSettings {
    /// ROS master URI.
    pub master_uri: String,
    /// ROS node name.
    pub node_name: String,
    /// LCM provider URL (`""`: liblcm's default).
    pub lcm_url: String,
    /// Translate ROS messages to LCM.
    pub ros_to_lcm: bool,
    /// Translate LCM messages to ROS.
    pub lcm_to_ros: bool,
    /// `sensor_msgs/LaserScan` topic.
    pub scan_topic: String,
    /// `bot_core.planar_lidar_t` channel.
    pub scan_channel: String,
    /// `sensor_msgs/Image` topic.
    pub image_topic: String,
    /// `sensor_msgs/CompressedImage` topic.
    pub compressed_topic: String,
    /// `bot_core.image_t` channel.
    pub camera_channel: String,
    /// `agrinav.drive_command_t` channel (LCM -> ROS only).
    pub cmd_channel: String,
    /// `geometry_msgs/Twist` topic the LCM command goes to.
    pub cmd_vel_topic: String,
    /// Frame and range limits of scans that come from LCM (planar_lidar_t carries none).
    pub scan_defaults: LcmScanDefaults,
    /// `header.frame_id` of images that come from LCM.
    pub camera_frame: String,
    /// Stop after this many seconds (0: until SIGINT/SIGTERM).
    pub duration_s: f64,
}

impl Default for BridgeSettings {
    fn default() -> Self {
        BridgeSettings {
            master_uri: "http://localhost:11311".into(),
            node_name: "agrinav_bridge".into(),
            lcm_url: String::new(),
            ros_to_lcm: true,
            lcm_to_ros: true,
            scan_topic: "/scan".into(),
            scan_channel: "LIDAR".into(),
            image_topic: "/image_raw".into(),
            compressed_topic: "/image_raw/compressed".into(),
            camera_channel: "CAMERA".into(),
            cmd_channel: "AGRINAV_CMD".into(),
            cmd_vel_topic: "/cmd_vel".into(),
            scan_defaults: LcmScanDefaults::default(),
            camera_frame: "camera".into(),
            duration_s: 0.0,
        }
    }
}

/// What the bridge did (printed as JSON on exit).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct BridgeCounters {
    /// ROS scans published on LCM.
    pub scans_to_lcm: u64,
    /// ROS images (raw and compressed) published on LCM.
    pub images_to_lcm: u64,
    /// LCM scans published on ROS.
    pub scans_to_ros: u64,
    /// LCM images published on ROS.
    pub images_to_ros: u64,
    /// LCM drive commands published as Twist.
    pub cmds_to_ros: u64,
    /// ROS scans that could not be decoded or translated.
    pub bad_ros_scans: u64,
    /// ROS images that could not be decoded or translated.
    pub bad_ros_images: u64,
    /// LCM scans that could not be decoded or translated.
    pub bad_lcm_scans: u64,
    /// LCM images that could not be decoded or translated.
    pub bad_lcm_images: u64,
    /// LCM drive commands that could not be decoded.
    pub bad_lcm_cmds: u64,
    /// Received messages dropped because the bridge itself had published them.
    pub echoes_dropped: u64,
    /// Messages dropped because a queue was full (the other side fell behind).
    pub lagged: u64,
    /// Publish calls that failed.
    pub publish_errors: u64,
    /// Panics caught in LCM callbacks.
    pub callback_panics: u64,
    /// Registrations again after the ROS master restarted.
    pub reconnects: u64,
}

/// Why the bridge could not run.
#[derive(Debug, Error)]
pub enum BridgeError {
    /// The tokio runtime or a thread could not start.
    #[error("starting the bridge: {0}")]
    Io(#[from] std::io::Error),
    /// LCM could not be opened or subscribed.
    #[error("LCM at {url:?}: {source}")]
    Lcm {
        /// Provider URL.
        url: String,
        /// The transport's error.
        source: LcmError,
    },
    /// The ROS master could not be reached, or a topic not advertised/subscribed.
    #[error("ROS master at {uri}: {message}")]
    Ros {
        /// Master URI.
        uri: String,
        /// roslibrust's error.
        message: String,
    },
}

/// Why one message could not be translated.
#[derive(Debug, Error)]
pub enum TranslateError {
    /// The ROS bytes are not a message of the topic's type.
    #[error("{0}")]
    RosDecode(String),
    /// The LCM bytes are not a message of the channel's type.
    #[error(transparent)]
    LcmDecode(#[from] agrinav_lcm_types::lcm::DecodeError),
    /// The fields do not map (see [`MapError`]).
    #[error(transparent)]
    Map(#[from] MapError),
    /// The translated message could not be encoded.
    #[error("encoding: {0}")]
    Encode(String),
}

/// Which ROS image topic an LCM image goes to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageTopic {
    /// `sensor_msgs/Image`.
    Raw,
    /// `sensor_msgs/CompressedImage`.
    Compressed,
}

/// The translations themselves, bytes in, bytes out (ROS bytes as TCPROS frames: `u32` length
/// + body, the way roslibrust's untyped API carries them). No I/O: unit-testable.
#[derive(Debug, Default)]
pub struct Translator {
    scan_defaults: LcmScanDefaults,
    camera_frame: String,
    decoder: CompressedDecoder,
    seq_scan: u32,
    seq_image: u32,
}

fn ros_bytes<M: Ros1Message>(msg: &M) -> Result<Vec<u8>, TranslateError> {
    msg.to_framed_bytes()
        .map_err(|e| TranslateError::Encode(e.to_string()))
}

fn lcm_bytes<M: LcmType>(msg: &M) -> Result<Vec<u8>, TranslateError> {
    msg.encode()
        .map_err(|e| TranslateError::Encode(e.to_string()))
}

impl Translator {
    /// A translator filling the ROS-only fields from `scan_defaults` and `camera_frame`.
    pub fn new(scan_defaults: LcmScanDefaults, camera_frame: &str) -> Self {
        Translator {
            scan_defaults,
            camera_frame: camera_frame.to_owned(),
            ..Translator::default()
        }
    }

    /// ROS LaserScan -> LCM planar_lidar_t.
    pub fn ros_scan_to_lcm(&mut self, framed: &[u8]) -> Result<Vec<u8>, TranslateError> {
        let msg = decode::<LaserScan>(framed).map_err(TranslateError::RosDecode)?;
        lcm_bytes(&scan_to_lcm(&msg)?)
    }

    /// ROS Image -> LCM image_t.
    pub fn ros_image_to_lcm(&mut self, framed: &[u8]) -> Result<Vec<u8>, TranslateError> {
        let msg = decode::<Image>(framed).map_err(TranslateError::RosDecode)?;
        lcm_bytes(&image_to_lcm(&msg)?)
    }

    /// ROS CompressedImage -> LCM image_t.
    pub fn ros_compressed_to_lcm(&mut self, framed: &[u8]) -> Result<Vec<u8>, TranslateError> {
        let msg = decode::<CompressedImage>(framed).map_err(TranslateError::RosDecode)?;
        lcm_bytes(&compressed_to_lcm(&msg, &mut self.decoder)?)
    }

    /// LCM planar_lidar_t -> ROS LaserScan.
    pub fn lcm_scan_to_ros(&mut self, data: &[u8]) -> Result<Vec<u8>, TranslateError> {
        let msg = planar_lidar_t::decode(data)?;
        let mut scan = scan_from_lcm(&msg, &self.scan_defaults);
        self.seq_scan = self.seq_scan.wrapping_add(1);
        scan.header.seq = self.seq_scan;
        ros_bytes(&scan)
    }

    /// LCM image_t -> ROS Image or CompressedImage.
    pub fn lcm_image_to_ros(
        &mut self,
        data: &[u8],
    ) -> Result<(ImageTopic, Vec<u8>), TranslateError> {
        let msg = image_t::decode(data)?;
        self.seq_image = self.seq_image.wrapping_add(1);
        match image_from_lcm(&msg, &self.camera_frame)? {
            RosImage::Raw(mut img) => {
                img.header.seq = self.seq_image;
                Ok((ImageTopic::Raw, ros_bytes(&img)?))
            }
            RosImage::Compressed(mut img) => {
                img.header.seq = self.seq_image;
                Ok((ImageTopic::Compressed, ros_bytes(&img)?))
            }
        }
    }

    /// LCM drive_command_t -> ROS Twist.
    pub fn lcm_cmd_to_ros(&mut self, data: &[u8]) -> Result<Vec<u8>, TranslateError> {
        let msg = drive_command_t::decode(data)?;
        ros_bytes(&command_to_twist(&msg))
    }
}

/// Remembers what the bridge published on one bus, to drop it when it comes back.
#[derive(Debug, Default)]
pub struct EchoFilter {
    recent: VecDeque<(u64, Instant)>,
}

fn echo_key(name: &str, bytes: &[u8]) -> u64 {
    let mut h = DefaultHasher::new();
    name.hash(&mut h);
    bytes.hash(&mut h);
    h.finish()
}

impl EchoFilter {
    /// Notes that `bytes` were published on `name` at `now`.
    pub fn published(&mut self, name: &str, bytes: &[u8], now: Instant) {
        self.expire(now);
        if self.recent.len() == ECHO_MEMORY {
            self.recent.pop_front();
        }
        self.recent.push_back((echo_key(name, bytes), now));
    }

    /// True (and forgotten) when `bytes` on `name` are a message published here recently.
    pub fn is_echo(&mut self, name: &str, bytes: &[u8], now: Instant) -> bool {
        self.expire(now);
        let key = echo_key(name, bytes);
        match self.recent.iter().position(|(k, _)| *k == key) {
            Some(i) => {
                self.recent.remove(i);
                true
            }
            None => false,
        }
    }

    fn expire(&mut self, now: Instant) {
        while self
            .recent
            .front()
            .is_some_and(|(_, t)| now.duration_since(*t) > ECHO_TTL)
        {
            self.recent.pop_front();
        }
    }
}

/// What arrived on LCM.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum LcmKind {
    Scan,
    Image,
    Cmd,
}

struct LcmIn {
    kind: LcmKind,
    data: Vec<u8>,
}

/// Counters the LCM threads update.
#[derive(Debug, Default)]
struct LcmShared {
    stop: AtomicBool,
    lagged: AtomicU64,
    publish_errors: AtomicU64,
    callback_panics: AtomicU64,
}

/// The LCM receiver thread: subscribes `subs`, queues what arrives until `shared.stop`.
fn spawn_lcm_receiver(
    url: String,
    subs: Vec<(String, LcmKind)>,
    tx: tokio::sync::mpsc::Sender<LcmIn>,
    shared: Arc<LcmShared>,
) -> Result<std::thread::JoinHandle<()>, BridgeError> {
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let handle = std::thread::Builder::new()
        .name("lcm-rx".into())
        .spawn(move || {
            let mut lcm = match Lcm::new(&url) {
                Ok(l) => l,
                Err(e) => {
                    let _ = ready_tx.send(Err(e));
                    return;
                }
            };
            for (channel, kind) in subs {
                let tx = tx.clone();
                let sh = shared.clone();
                let sub = lcm.subscribe(&exact(&channel), move |m| {
                    let msg = LcmIn {
                        kind,
                        data: m.data.to_vec(),
                    };
                    if tx.try_send(msg).is_err() {
                        sh.lagged.fetch_add(1, Ordering::Relaxed);
                    }
                });
                if let Err(e) = sub {
                    let _ = ready_tx.send(Err(e));
                    return;
                }
            }
            let _ = ready_tx.send(Ok(()));
            while !shared.stop.load(Ordering::Relaxed) {
                match lcm.handle_timeout(Duration::from_millis(50)) {
                    Ok(Handled::Message | Handled::Timeout) => {}
                    Ok(Handled::EndOfLog) | Err(_) => break,
                }
            }
            shared
                .callback_panics
                .store(lcm.callback_panics(), Ordering::Relaxed);
        })?;
    wait_ready(&ready_rx)?;
    Ok(handle)
}

/// (channel, encoded message) for the LCM publisher thread.
type LcmOut = std::sync::mpsc::Sender<(Arc<str>, Vec<u8>)>;

/// The LCM publisher thread: publishes what arrives on the returned sender until it is dropped.
fn spawn_lcm_publisher(
    url: String,
    shared: Arc<LcmShared>,
) -> Result<(LcmOut, std::thread::JoinHandle<()>), BridgeError> {
    let (tx, rx) = std::sync::mpsc::channel::<(Arc<str>, Vec<u8>)>();
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let handle = std::thread::Builder::new()
        .name("lcm-tx".into())
        .spawn(move || {
            let lcm = match Lcm::new(&url) {
                Ok(l) => l,
                Err(e) => {
                    let _ = ready_tx.send(Err(e));
                    return;
                }
            };
            let _ = ready_tx.send(Ok(()));
            for (channel, data) in rx {
                if lcm.publish(&channel, &data).is_err() {
                    shared.publish_errors.fetch_add(1, Ordering::Relaxed);
                }
            }
        })?;
    wait_ready(&ready_rx)?;
    Ok((tx, handle))
}

fn wait_ready(rx: &std::sync::mpsc::Receiver<Result<(), LcmError>>) -> Result<(), BridgeError> {
    match rx.recv() {
        Ok(Ok(())) => Ok(()),
        Ok(Err(source)) => Err(BridgeError::Lcm {
            url: String::new(),
            source,
        }),
        Err(_) => Err(BridgeError::Io(std::io::Error::other(
            "LCM thread ended before it was ready",
        ))),
    }
}

/// A ROS publication, or none when its topic is empty.
async fn maybe_advertise<M: Ros1Message>(
    nh: &NodeHandle,
    topic: &str,
) -> Result<Option<PublisherAny>, String> {
    if topic.is_empty() {
        return Ok(None);
    }
    advertise::<M>(nh, topic, false).await.map(Some)
}

struct RosSide {
    _nh: NodeHandle,
    watch: MasterWatch,
    scan_in: Option<SubscriberAny>,
    image_in: Option<SubscriberAny>,
    compressed_in: Option<SubscriberAny>,
    scan_out: Option<PublisherAny>,
    image_out: Option<PublisherAny>,
    compressed_out: Option<PublisherAny>,
    cmd_out: Option<PublisherAny>,
}

impl RosSide {
    async fn open(s: &BridgeSettings) -> Result<RosSide, String> {
        let nh = NodeHandle::new(&s.master_uri, &s.node_name)
            .await
            .map_err(|e| e.to_string())?;
        let on = |dir: bool, a: &str, b: &str| -> String {
            if dir && !a.is_empty() && !b.is_empty() {
                a.to_owned()
            } else {
                String::new()
            }
        };
        let (r2l, l2r) = (s.ros_to_lcm, s.lcm_to_ros);
        Ok(RosSide {
            watch: MasterWatch::new(&nh, &s.master_uri, &s.node_name).await?,
            scan_out: maybe_advertise::<LaserScan>(&nh, &on(l2r, &s.scan_topic, &s.scan_channel))
                .await?,
            image_out: maybe_advertise::<Image>(&nh, &on(l2r, &s.image_topic, &s.camera_channel))
                .await?,
            compressed_out: maybe_advertise::<CompressedImage>(
                &nh,
                &on(l2r, &s.compressed_topic, &s.camera_channel),
            )
            .await?,
            cmd_out: maybe_advertise::<Twist>(&nh, &on(l2r, &s.cmd_vel_topic, &s.cmd_channel))
                .await?,
            scan_in: subscribe(&nh, &on(r2l, &s.scan_topic, &s.scan_channel)).await?,
            image_in: subscribe(&nh, &on(r2l, &s.image_topic, &s.camera_channel)).await?,
            compressed_in: subscribe(&nh, &on(r2l, &s.compressed_topic, &s.camera_channel)).await?,
            _nh: nh,
        })
    }
}

/// Runs the bridge until SIGINT/SIGTERM (or `duration_s`) and returns its counters.
pub fn run(settings: BridgeSettings) -> Result<BridgeCounters, BridgeError> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    rt.block_on(run_async(settings))
}

struct Bridge {
    s: BridgeSettings,
    tr: Translator,
    counters: BridgeCounters,
    ros_echo: EchoFilter,
    lcm_echo: EchoFilter,
    lcm_tx: LcmOut,
    scan_channel: Arc<str>,
    camera_channel: Arc<str>,
    cmd_channel: Arc<str>,
}

const WHO: &str = "agrinav bridge";

impl Bridge {
    fn publish_lcm(&mut self, channel: &Arc<str>, bytes: Vec<u8>) {
        self.lcm_echo.published(channel, &bytes, Instant::now());
        if self.lcm_tx.send((channel.clone(), bytes)).is_err() {
            self.counters.publish_errors += 1;
        }
    }

    async fn publish_ros(&mut self, publisher: &Option<PublisherAny>, topic: &str, bytes: Vec<u8>) {
        let Some(p) = publisher else { return };
        self.ros_echo.published(topic, &bytes, Instant::now());
        if p.publish(&bytes).await.is_err() {
            self.counters.publish_errors += 1;
        }
    }

    /// A message from ROS topic `topic` of kind `kind` (0 scan, 1 image, 2 compressed).
    fn on_ros(&mut self, topic: &str, kind: u8, bytes: &[u8]) {
        if self.ros_echo.is_echo(topic, bytes, Instant::now()) {
            self.counters.echoes_dropped += 1;
            return;
        }
        let result = match kind {
            0 => self.tr.ros_scan_to_lcm(bytes),
            1 => self.tr.ros_image_to_lcm(bytes),
            _ => self.tr.ros_compressed_to_lcm(bytes),
        };
        match (result, kind) {
            (Ok(out), 0) => {
                self.counters.scans_to_lcm += 1;
                let ch = self.scan_channel.clone();
                self.publish_lcm(&ch, out);
            }
            (Ok(out), _) => {
                self.counters.images_to_lcm += 1;
                let ch = self.camera_channel.clone();
                self.publish_lcm(&ch, out);
            }
            (Err(e), 0) => {
                self.counters.bad_ros_scans += 1;
                report_bad_as(WHO, self.counters.bad_ros_scans, "ROS scan", &e.to_string());
            }
            (Err(e), _) => {
                self.counters.bad_ros_images += 1;
                report_bad_as(
                    WHO,
                    self.counters.bad_ros_images,
                    "ROS image",
                    &e.to_string(),
                );
            }
        }
    }

    async fn on_lcm(&mut self, ros: &RosSide, m: LcmIn) {
        let channel = match m.kind {
            LcmKind::Scan => &self.scan_channel,
            LcmKind::Image => &self.camera_channel,
            LcmKind::Cmd => &self.cmd_channel,
        };
        if self
            .lcm_echo
            .is_echo(&channel.clone(), &m.data, Instant::now())
        {
            self.counters.echoes_dropped += 1;
            return;
        }
        match m.kind {
            LcmKind::Scan => match self.tr.lcm_scan_to_ros(&m.data) {
                Ok(out) => {
                    self.counters.scans_to_ros += 1;
                    let topic = self.s.scan_topic.clone();
                    self.publish_ros(&ros.scan_out, &topic, out).await;
                }
                Err(e) => {
                    self.counters.bad_lcm_scans += 1;
                    report_bad_as(WHO, self.counters.bad_lcm_scans, "LCM scan", &e.to_string());
                }
            },
            LcmKind::Image => match self.tr.lcm_image_to_ros(&m.data) {
                Ok((which, out)) => {
                    self.counters.images_to_ros += 1;
                    let (publisher, topic) = match which {
                        ImageTopic::Raw => (&ros.image_out, self.s.image_topic.clone()),
                        ImageTopic::Compressed => {
                            (&ros.compressed_out, self.s.compressed_topic.clone())
                        }
                    };
                    self.publish_ros(publisher, &topic, out).await;
                }
                Err(e) => {
                    self.counters.bad_lcm_images += 1;
                    report_bad_as(
                        WHO,
                        self.counters.bad_lcm_images,
                        "LCM image",
                        &e.to_string(),
                    );
                }
            },
            LcmKind::Cmd => match self.tr.lcm_cmd_to_ros(&m.data) {
                Ok(out) => {
                    self.counters.cmds_to_ros += 1;
                    let topic = self.s.cmd_vel_topic.clone();
                    self.publish_ros(&ros.cmd_out, &topic, out).await;
                }
                Err(e) => {
                    self.counters.bad_lcm_cmds += 1;
                    report_bad_as(
                        WHO,
                        self.counters.bad_lcm_cmds,
                        "LCM command",
                        &e.to_string(),
                    );
                }
            },
        }
    }
}

async fn run_async(s: BridgeSettings) -> Result<BridgeCounters, BridgeError> {
    let started = Instant::now();
    let stop_at = (s.duration_s > 0.0).then(|| started + Duration::from_secs_f64(s.duration_s));
    let ros = RosSide::open(&s)
        .await
        .map_err(|message| BridgeError::Ros {
            uri: s.master_uri.clone(),
            message,
        })?;
    let lcm_err = |e: BridgeError| match e {
        BridgeError::Lcm { source, .. } => BridgeError::Lcm {
            url: s.lcm_url.clone(),
            source,
        },
        other => other,
    };
    let shared = Arc::new(LcmShared::default());
    let mut subs = Vec::new();
    if s.lcm_to_ros {
        for (topic, channel, kind) in [
            (&s.scan_topic, &s.scan_channel, LcmKind::Scan),
            (&s.image_topic, &s.camera_channel, LcmKind::Image),
            (&s.cmd_vel_topic, &s.cmd_channel, LcmKind::Cmd),
        ] {
            let image_topics = !s.image_topic.is_empty() || !s.compressed_topic.is_empty();
            let has_topic = !topic.is_empty() || (kind == LcmKind::Image && image_topics);
            if has_topic && !channel.is_empty() {
                subs.push((channel.clone(), kind));
            }
        }
    }
    let (tx, mut lcm_rx) = tokio::sync::mpsc::channel(LCM_QUEUE);
    let receiver =
        spawn_lcm_receiver(s.lcm_url.clone(), subs, tx, shared.clone()).map_err(lcm_err)?;
    let (lcm_tx, publisher) =
        spawn_lcm_publisher(s.lcm_url.clone(), shared.clone()).map_err(lcm_err)?;
    eprintln!(
        "agrinav bridge: up (ROS master {}, LCM {:?})",
        s.master_uri, s.lcm_url
    );
    let mut b = Bridge {
        tr: Translator::new(s.scan_defaults.clone(), &s.camera_frame),
        counters: BridgeCounters::default(),
        ros_echo: EchoFilter::default(),
        lcm_echo: EchoFilter::default(),
        lcm_tx,
        scan_channel: Arc::from(s.scan_channel.as_str()),
        camera_channel: Arc::from(s.camera_channel.as_str()),
        cmd_channel: Arc::from(s.cmd_channel.as_str()),
        s,
    };
    let mut ros = ros;
    let mut tick = tokio::time::interval(Duration::from_millis(100));
    let mut last_master_check = Instant::now();
    let shutdown = terminate_signal();
    tokio::pin!(shutdown);
    let (scan_topic, image_topic, compressed_topic) = (
        b.s.scan_topic.clone(),
        b.s.image_topic.clone(),
        b.s.compressed_topic.clone(),
    );
    loop {
        tokio::select! {
            _ = &mut shutdown => break,
            m = next_of(&mut ros.scan_in) => match m {
                Some(bytes) => b.on_ros(&scan_topic, 0, &bytes),
                None => b.counters.lagged += 1,
            },
            m = next_of(&mut ros.image_in) => match m {
                Some(bytes) => b.on_ros(&image_topic, 1, &bytes),
                None => b.counters.lagged += 1,
            },
            m = next_of(&mut ros.compressed_in) => match m {
                Some(bytes) => b.on_ros(&compressed_topic, 2, &bytes),
                None => b.counters.lagged += 1,
            },
            m = lcm_rx.recv() => match m {
                Some(m) => b.on_lcm(&ros, m).await,
                None => break,
            },
            _ = tick.tick() => {
                if stop_at.is_some_and(|t| Instant::now() >= t) {
                    break;
                }
                if last_master_check.elapsed() >= MASTER_CHECK {
                    last_master_check = Instant::now();
                    // A master that answers but does not know us restarted: register again
                    // (a master that is down: keep the peer connections and look again later).
                    if ros.watch.state().await == MasterState::Forgotten {
                        eprintln!("agrinav bridge: the master restarted; registering again");
                        match RosSide::open(&b.s).await {
                            Ok(fresh) => {
                                ros = fresh;
                                b.counters.reconnects += 1;
                                eprintln!("agrinav bridge: registered again");
                            }
                            Err(e) => eprintln!("agrinav bridge: registering again failed ({e}); retrying"),
                        }
                    }
                }
            }
        }
    }
    // Let queued ROS publications go out, then stop the LCM threads.
    tokio::time::sleep(Duration::from_millis(100)).await;
    shared.stop.store(true, Ordering::Relaxed);
    let Bridge {
        mut counters,
        lcm_tx,
        ..
    } = b;
    drop(lcm_tx);
    drop(lcm_rx);
    let _ = tokio::task::spawn_blocking(move || {
        let _ = receiver.join();
        let _ = publisher.join();
    })
    .await;
    drop(ros);
    tokio::time::sleep(Duration::from_millis(100)).await;
    counters.lagged += shared.lagged.load(Ordering::Relaxed);
    counters.publish_errors += shared.publish_errors.load(Ordering::Relaxed);
    counters.callback_panics = shared.callback_panics.load(Ordering::Relaxed);
    Ok(counters)
}

#[cfg(test)]
mod tests {
    use super::*;
    use agrinav_lcm_types::ros1::{Header, Time};

    fn scan() -> LaserScan {
        LaserScan {
            header: Header {
                seq: 1,
                stamp: Time {
                    secs: 10,
                    nsecs: 500_000,
                },
                frame_id: "laser".into(),
            },
            angle_min: -1.0,
            angle_max: 1.0,
            angle_increment: 0.5,
            range_min: 0.1,
            range_max: 10.0,
            ranges: vec![1.0, f32::INFINITY, 2.0, 0.05, 3.0],
            ..LaserScan::default()
        }
    }

    #[test]
    fn scans_cross_both_ways_with_the_documented_mapping() {
        let mut tr = Translator::new(LcmScanDefaults::default(), "camera");
        let lcm = tr
            .ros_scan_to_lcm(&scan().to_framed_bytes().unwrap())
            .unwrap();
        let l = planar_lidar_t::decode(&lcm).unwrap();
        assert_eq!(l.utime, 10_000_500);
        assert_eq!(l.ranges, vec![1.0, 0.0, 2.0, 0.0, 3.0]);
        let ros = tr.lcm_scan_to_ros(&lcm).unwrap();
        let back = LaserScan::from_framed_bytes(&ros).unwrap();
        assert_eq!(back.header.stamp, scan().header.stamp);
        assert_eq!(back.ranges[1], f32::INFINITY);
        assert_eq!(back.ranges[3], f32::INFINITY);
    }

    #[test]
    fn malformed_messages_are_errors() {
        let mut tr = Translator::default();
        assert!(matches!(
            tr.ros_scan_to_lcm(b"\x03\x00\x00\x00abc"),
            Err(TranslateError::RosDecode(_))
        ));
        assert!(matches!(
            tr.lcm_scan_to_ros(b"\x00garbage"),
            Err(TranslateError::LcmDecode(_))
        ));
        assert!(matches!(
            tr.lcm_cmd_to_ros(&[]),
            Err(TranslateError::LcmDecode(_))
        ));
        let short = Image {
            width: 10,
            height: 10,
            step: 30,
            encoding: "rgb8".into(),
            data: vec![1, 2],
            ..Image::default()
        };
        assert!(
            tr.ros_image_to_lcm(&short.to_framed_bytes().unwrap())
                .is_err()
        );
    }

    #[test]
    fn echo_filter_drops_only_what_was_published_here() {
        let mut f = EchoFilter::default();
        let t0 = Instant::now();
        f.published("/scan", b"abc", t0);
        assert!(!f.is_echo("/other", b"abc", t0));
        assert!(!f.is_echo("/scan", b"abd", t0));
        assert!(f.is_echo("/scan", b"abc", t0));
        // each publication cancels one echo
        assert!(!f.is_echo("/scan", b"abc", t0));
        f.published("/scan", b"x", t0);
        assert!(!f.is_echo("/scan", b"x", t0 + ECHO_TTL + Duration::from_millis(1)));
    }
}
