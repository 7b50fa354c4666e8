//! agrinav co-simulation: a robot to drive before you own one.
//!
//! What it holds: the plant ([`plant`]: the paper's three-wheeled differential robot, an orchard
//! world with a guide track, the RPLIDAR S2 and camera sensor models), the paper's experiments as
//! scenario files ([`scenario`]), the metrics the paper reports ([`metrics`]), a seeded noise
//! source ([`rng`]), the closed-loop runner ([`sim`]) and its figures ([`report`]), the FMI 2.0 /
//! 3.0 Co-Simulation shells and packaging ([`fmu`]) and a fixed-step FMI master that loads FMUs
//! with libloading ([`master`]). It calls `agrinav-controller`'s step function exactly as the robot
//! does and contains no control algorithm of its own. What it is not for: talking to real hardware
//! (that is `agrinav-bridge`).

pub mod fmu;
pub mod master;
pub mod metrics;
pub mod plant;
pub mod report;
pub mod rng;
pub mod scenario;
pub mod sim;
