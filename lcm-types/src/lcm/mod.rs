//! LCM message types generated at build time from `lcm-types/lcm/*.lcm` by the in-repo generator
//! ([`crate::codegen`]), with lcm-gen's fingerprints and wire format.
//!
//! - [`bot_core`]: libbot's `planar_lidar_t`, `image_t` and `image_metadata_t`, field for field,
//!   so agrinav speaks what existing LCM robot stacks publish.
//! - [`agrinav`]: agrinav's own outputs (`drive_command_t`, `status_t`, `obstacle_list_t`); the
//!   `.lcm` files are ordinary LCM, usable from any lcm-gen language.
//!
//! Every type implements [`codec::LcmType`]: `encode`, `encode_into` (buffer reuse), `decode`
//! (untrusted bytes: typed [`codec::DecodeError`], never a panic), `FINGERPRINT`.

pub mod codec;

pub use codec::{DecodeError, EncodeError, LcmType};

include!(concat!(env!("OUT_DIR"), "/lcm_types.rs"));
