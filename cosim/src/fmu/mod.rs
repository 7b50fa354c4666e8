//! FMU export: one FMI shell per version shared by every model (after modelica/Reference-FMUs).
//!
//! - [`ports`]: the one port list a model declares; value references and the XML come from it.
//! - [`model_description`]: `modelDescription.xml` for FMI 2.0 / 3.0 (quick-xml).
//! - [`model`]: the trait a model implements (ports + equations, nothing FMI-specific).
//! - [`instance`]: the version-neutral state machine, value dispatch and FMU-state snapshots.
//! - [`fmi2`], [`fmi3`]: the C functions of each version; `export_fmi2!`/`export_fmi3!` put the
//!   `#[no_mangle]` symbols into a cdylib (`cosim/fmu-controller`).
//! - [`package`]: writes the `.fmu` zip.

pub mod controller;
pub mod ffi;
pub mod fmi2;
pub mod fmi3;
pub mod instance;
pub mod model;
pub mod model_description;
pub mod package;
pub mod plant;
pub mod ports;
pub mod sensor_ports;
pub mod values;

#[cfg(test)]
pub(crate) mod tests;
