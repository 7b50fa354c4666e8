//! agrinav co-simulation.
//!
//! Will hold the plant (differential-drive robot, orchard world, RPLIDAR S2 and camera sensor
//! models), the scenario files of the paper's experiments, the controller and plant exported as
//! FMUs, and a fixed-step FMI master. It calls `agrinav-controller`'s step function exactly as the
//! robot does; it contains no control algorithm of its own.
//!
//! Empty until the co-simulation issues fill it.
