//! The plant: the robot (differential drive, Table 4 footprint), the world it drives in (guide
//! track, ground, obstacles, orchard rows) and its sensors (RPLIDAR S2 model, camera renderer).

pub mod camera;
pub mod lidar;
pub mod rig;
pub mod robot;
pub mod track;
pub mod world;

pub use lidar::{Lidar, LidarParams};
pub use robot::{DiffDrive, Pose2, RobotParams};
pub use track::{Track, TrackPiece, TrackProjection};
pub use world::{Clearance, Ground, Obstacle, ObstacleKind, Shadow, World};
