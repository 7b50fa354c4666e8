//! One module per subcommand; each parses its own arguments and calls the libraries.

pub mod common;
pub mod config;
pub mod fmu;
