//! agrinav on LCM: Debian's liblcm 1.3.1 through bindgen ([`transport::Lcm`]), event logs
//! ([`eventlog`]), and the LCM node that runs the controller.
//!
//! Message types come from `agrinav_lcm_types::lcm` (generated from `lcm-types/lcm/*.lcm`).
//! Tests use `memq://`; real `udpm://` runs happen only inside a private network namespace.

pub mod convert;
pub mod eventlog;
mod ffi;
pub mod node;
pub mod transport;

pub use eventlog::{Event, EventLogError, EventLogReader, EventLogWriter};
pub use transport::{Handled, Lcm, LcmError, MAX_CHANNEL_LEN, Received, SubscriptionId};

/// liblcm's version as its header states it (`LCM_MAJOR/MINOR/MICRO_VERSION`).
pub const LIBLCM_VERSION: (u32, u32, u32) = (
    ffi::LCM_MAJOR_VERSION,
    ffi::LCM_MINOR_VERSION,
    ffi::LCM_MICRO_VERSION,
);
