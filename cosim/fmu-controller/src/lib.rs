//! The shared library inside `agrinav.fmu`: the FMI 2.0 and FMI 3.0 Co-Simulation symbols for
//! the controller model (`agrinav_cosim::fmu::controller::ControllerModel`), stamped out by the
//! shared shells. No logic lives here; a cdylib of its own so that the symbols are exported.
