//! Publishing the serial driver's scans (`agrinav rplidar scan --publish lcm|ros`), so the
//! LiDAR can feed an LCM or ROS 1 stack without rplidar_ros: each scan's
//! `sensor_msgs/LaserScan` (the message rplidar_ros would publish) goes out as
//! `bot_core.planar_lidar_t` on an LCM channel ([`crate::ros1::lcm_map::scan_to_lcm`]) or as
//! itself on a ROS 1 topic (roslibrust's untyped publisher, our type name and definition, as
//! the ROS node advertises its topics).

use crate::lcm::transport::{Lcm, LcmError};
use crate::ros1::lcm_map::{MapError, scan_to_lcm};
use agrinav_lcm_types::ros1::{LaserScan, Ros1Message};
use roslibrust::ros1::{NodeHandle, PublisherAny};
use thiserror::Error;

/// Why a scan could not be published.
#[derive(Debug, Error)]
pub enum PublishError {
    /// LCM failed.
    #[error("LCM: {0}")]
    Lcm(#[from] LcmError),
    /// The scan does not fit planar_lidar_t.
    #[error("scan -> planar_lidar_t: {0}")]
    Map(#[from] MapError),
    /// ROS failed (master, advertise, publish).
    #[error("ROS: {0}")]
    Ros(String),
    /// The async runtime for ROS could not start.
    #[error("cannot start the ROS runtime: {0}")]
    Runtime(#[from] std::io::Error),
}

/// Where scans go.
pub enum ScanPublisher {
    /// LCM: planar_lidar_t on `channel`.
    Lcm {
        /// The LCM instance.
        lcm: Lcm,
        /// Channel.
        channel: String,
        /// Encode buffer.
        buf: Vec<u8>,
    },
    /// ROS 1: LaserScan on a topic.
    Ros {
        /// Runtime the roslibrust node lives on.
        rt: tokio::runtime::Runtime,
        /// Keeps the node registered.
        _nh: NodeHandle,
        /// The advertised topic.
        publisher: PublisherAny,
    },
}

impl std::fmt::Debug for ScanPublisher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ScanPublisher::Lcm { channel, .. } => write!(f, "ScanPublisher::Lcm({channel})"),
            ScanPublisher::Ros { .. } => f.write_str("ScanPublisher::Ros"),
        }
    }
}

impl ScanPublisher {
    /// Publishes on LCM `url` (empty: liblcm's default), channel `channel`.
    pub fn lcm(url: &str, channel: &str) -> Result<Self, PublishError> {
        Ok(ScanPublisher::Lcm {
            lcm: Lcm::new(url)?,
            channel: channel.to_owned(),
            buf: Vec::new(),
        })
    }

    /// Registers node `node_name` with the ROS master at `master_uri` and advertises
    /// `sensor_msgs/LaserScan` on `topic`.
    pub fn ros(master_uri: &str, node_name: &str, topic: &str) -> Result<Self, PublishError> {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build()?;
        let (nh, publisher) = rt.block_on(async {
            let nh = NodeHandle::new(master_uri, node_name)
                .await
                .map_err(|e| PublishError::Ros(format!("master {master_uri}: {e}")))?;
            let publisher = nh
                .advertise_any(topic, LaserScan::ROS_TYPE, LaserScan::DEFINITION, 16, false)
                .await
                .map_err(|e| PublishError::Ros(format!("advertising {topic}: {e}")))?;
            Ok::<_, PublishError>((nh, publisher))
        })?;
        Ok(ScanPublisher::Ros {
            rt,
            _nh: nh,
            publisher,
        })
    }

    /// Publishes one scan.
    pub fn publish(&mut self, msg: &LaserScan) -> Result<(), PublishError> {
        match self {
            ScanPublisher::Lcm { lcm, channel, buf } => {
                let m = scan_to_lcm(msg)?;
                lcm.publish_msg(channel, &m, buf)?;
            }
            ScanPublisher::Ros { rt, publisher, .. } => {
                let bytes = msg
                    .to_framed_bytes()
                    .map_err(|e| PublishError::Ros(e.to_string()))?;
                rt.block_on(publisher.publish(&bytes))
                    .map_err(|e| PublishError::Ros(format!("publishing: {e}")))?;
            }
        }
        Ok(())
    }

    /// Closes the publisher. ROS: roslibrust only queues a published message, so the node
    /// stays up 300 ms more for the last scans to go out before it unregisters.
    pub fn close(self) {
        if let ScanPublisher::Ros { rt, .. } = self {
            rt.block_on(async { tokio::time::sleep(std::time::Duration::from_millis(300)).await });
        }
    }

    /// ROS: keeps the node up for `delay` before the first scan, for subscribers to connect.
    /// (roslibrust 0.26 cannot say when one has: its publisher always holds a receiver of its
    /// own, so `has_connected_clients` is true from the start.) LCM: returns at once.
    pub fn settle(&self, delay: std::time::Duration) {
        if let ScanPublisher::Ros { rt, .. } = self {
            rt.block_on(async { tokio::time::sleep(delay).await });
        }
    }
}
