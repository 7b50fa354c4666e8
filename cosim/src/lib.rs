//! agrinav co-simulation.
//!
//! Will hold the plant (differential-drive robot, orchard world, RPLIDAR S2 and camera sensor
//! models), the scenario files of the paper's experiments, the controller and plant exported as
//! FMUs, and a fixed-step FMI master. It calls `agrinav-controller`'s step function exactly as the
//! robot does; it contains no control algorithm of its own.
//!
//! - [`fmu`]: FMI 2.0 / 3.0 Co-Simulation shells, port lists, modelDescription.xml, packaging.
//! - [`master`]: a fixed-step FMI co-simulation master that loads FMUs with libloading.

pub mod fmu;
pub mod master;
