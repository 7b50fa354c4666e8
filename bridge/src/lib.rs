//! agrinav on the robot.
//!
//! Holds the adapters between the outside world and `agrinav_controller::step`: the LCM node
//! (liblcm through bindgen), the ROS 1 node, the RPLIDAR S2 serial driver, camera message decoding
//! and MCAP recording/replay. Adapters convert messages into controller inputs and outputs back into
//! messages; no algorithm lives here.
//!
//! * [`rplidar`]: RPLIDAR S2 serial protocol and driver → `Scan`.
//! * [`lcm`]: liblcm through bindgen, LCM event logs, the LCM node.
//! * [`ros1`]: the ROS 1 node, message conversions and the ROS ↔ LCM field mapping.

pub mod lcm;
pub mod ros1;
pub mod rplidar;
