//! Raw liblcm 1.3.1 bindings, generated at build time by bindgen from `wrapper.h`
//! (`<lcm/lcm.h>` and `<lcm/eventlog.h>`). Only [`super::transport`] and [`super::eventlog`]
//! call these; everything else uses the safe wrappers.

#![allow(
    non_camel_case_types,
    non_snake_case,
    non_upper_case_globals,
    dead_code
)]
#![allow(missing_docs, unsafe_op_in_unsafe_fn, clippy::all)]

include!(concat!(env!("OUT_DIR"), "/lcm_bindings.rs"));
