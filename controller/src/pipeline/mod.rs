//! The two halves of the controller's perception, each a reusable pipeline that owns its buffers.

pub mod vision;
