//! A fixed-step FMI co-simulation master for FMI 2.0 and 3.0 Co-Simulation FMUs, ours or
//! third parties' (e.g. pythonfmu plants).
//!
//! - [`archive`]: unpacks the `.fmu` zip (no path escapes).
//! - [`description`]: reads `modelDescription.xml` (roxmltree, tolerant).
//! - [`import`]: loads the shared library (libloading), checks the platform folder and all API
//!   symbols, instantiates with a logger callback, gets/sets values, steps.
//! - [`system`]: the system file (TOML), connections by name, fixed-step run, recording.
//! - [`run_sim`]: a scenario as the plant FMU + the controller FMU (`agrinav sim --fmu`).

pub mod archive;
pub mod description;
pub mod import;
pub mod run_sim;
pub mod system;

pub use import::{Slave, Value};
pub use system::{Coupling, Recording, System, SystemFile};

/// Why a co-simulation could not be loaded or run.
#[derive(Debug, thiserror::Error)]
pub enum MasterError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The `.fmu` is not a readable zip.
    #[error("{path}: not a readable FMU archive: {source}")]
    Zip {
        /// The archive.
        path: String,
        /// The cause.
        source: zip::result::ZipError,
    },
    /// The model description is missing something or malformed.
    #[error("modelDescription.xml: {0}")]
    Description(String),
    /// No binary for this platform.
    #[error("platform: {0}")]
    Platform(String),
    /// The shared library does not export every FMI function.
    #[error("{path}: missing FMI symbols: {missing}")]
    Symbols {
        /// The library.
        path: String,
        /// Missing names, comma-separated.
        missing: String,
    },
    /// The shared library (or libpython) could not be loaded.
    #[error("loading {path}: {reason}")]
    Load {
        /// What was loaded.
        path: String,
        /// The loader's message.
        reason: String,
    },
    /// Instantiation returned NULL.
    #[error("instantiating `{name}` failed; FMU log:\n{log}")]
    Instantiate {
        /// Instance name.
        name: String,
        /// What the FMU logged.
        log: String,
    },
    /// An FMI call returned Discard, Error or Fatal.
    #[error("`{fmu}`: {func} returned status {status}; FMU log:\n{log}")]
    Call {
        /// Instance name.
        fmu: String,
        /// C function.
        func: String,
        /// Returned status.
        status: i32,
        /// The last messages the FMU logged.
        log: String,
    },
    /// The system file is inconsistent (unknown FMU or variable, type mismatch, ...).
    #[error("system: {0}")]
    System(String),
}

#[cfg(test)]
mod tests;
