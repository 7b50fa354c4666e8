//! ROS 1 wire types: the messages agrinav exchanges with a ROS 1 stack, usable without any ROS
//! client library.
//!
//! Each type has inherent consts `ROS_TYPE`, `MD5SUM` and `DEFINITION` (the full concatenated
//! definition ROS sends in connection headers and MCAP `ros1msg` schemas hold) and implements
//! [`Ros1Message`] (encode/decode of the ROS 1 serialisation, see [`wire`]). The types are
//! generated from verbatim copies of Debian's `.msg` files (`lcm-types/ros1/msg/`) by
//! `python3 lcm-types/ros1/gen_ros1.py`; md5sums and bytes are checked against genpy in tests.
//!
//! Package modules mirror ROS (`ros1::sensor_msgs::LaserScan`); the types agrinav uses most are
//! re-exported here. Field names follow the `.msg` files, except all-caps names (`CameraInfo`'s
//! `D`, `K`, `R`, `P`), which are lower-cased, and `type`, which is `r#type`.

mod generated;
pub mod wire;

pub use generated::{geometry_msgs, nav_msgs, sensor_msgs, std_msgs, visualization_msgs};
pub use wire::{DecodeError, Duration, EncodeError, Reader, Ros1Message, Time};

pub use geometry_msgs::{
    Point, Pose, PoseWithCovariance, Quaternion, Twist, TwistWithCovariance, Vector3,
};
pub use nav_msgs::Odometry;
pub use sensor_msgs::{CameraInfo, CompressedImage, Image, LaserScan, RegionOfInterest};
pub use std_msgs::{ColorRGBA, Header};
pub use visualization_msgs::{Marker, MarkerArray};
