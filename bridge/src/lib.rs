//! agrinav on the robot.
//!
//! Will hold the adapters between the outside world and `agrinav_controller::step`: the LCM node
//! (liblcm through bindgen), the ROS 1 node, the RPLIDAR S2 serial driver, camera message decoding
//! and MCAP recording/replay. Adapters convert messages into controller inputs and outputs back into
//! messages; no algorithm lives here.
//!
//! Empty until the bridge issues fill it.

pub mod ros1;
