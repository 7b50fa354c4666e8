//! The shared library inside `agrinav_plant.fmu`: the FMI 2.0 (34) and FMI 3.0 (75)
//! Co-Simulation symbols for the plant model, [`agrinav_cosim::fmu::plant::PlantModel`], stamped
//! out by the shared shells. No logic lives here; it is a cdylib of its own (next to
//! `cosim/fmu-controller`) because one library exports one model's `fmi2*`/`fmi3*` symbols.

use agrinav_cosim::fmu::plant::PlantModel;

agrinav_cosim::export_fmi2!(PlantModel);
agrinav_cosim::export_fmi3!(PlantModel);
