//! The shared library inside `agrinav.fmu`: the FMI 2.0 (34) and FMI 3.0 (75) Co-Simulation
//! symbols for the controller model, [`agrinav_cosim::fmu::controller::ControllerModel`], stamped
//! out by the shared shells. No logic lives here; it is a cdylib crate of its own so that the
//! `#[no_mangle]` symbols are exported. `agrinav fmu build` packages `libagrinav.so` as
//! `binaries/<platform>/agrinav.so`.

use agrinav_cosim::fmu::controller::ControllerModel;

agrinav_cosim::export_fmi2!(ControllerModel);
agrinav_cosim::export_fmi3!(ControllerModel);
