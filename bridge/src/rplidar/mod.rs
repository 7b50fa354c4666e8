//! RPLIDAR S2 serial driver: protocol, stream decoding, scan assembly and serial I/O.
//!
//! Layers, each usable alone:
//! * [`protocol`]: requests (XOR checksum including 0xA5), response descriptors, the payloads
//!   of GET_INFO, GET_HEALTH, GET_SAMPLERATE and GET_LIDAR_CONF;
//! * [`node`], [`capsule`]: standard 5-byte nodes, dense (0x85, DenseBoost) and ultra-dense
//!   (0x86) capsules, decoded into the SDK's integer "HQ nodes";
//! * [`stream`]: the pure, bounded-memory stream decoder (framing, checksums, resynchronisation,
//!   rotations), fuzzed by `fuzz/fuzz_targets/rplidar_stream.rs`;
//! * [`laserscan`]: one rotation → [`agrinav_controller::lidar::Scan`] exactly as rplidar_ros
//!   fills its LaserScan (θ = π − θ_raw, 0 mm → +∞, angle compensation);
//! * [`driver`]: serial I/O with timeouts (`serialport`, 1 000 000 baud);
//! * [`encode`]: the device side, for emulators, the fuzz corpus and benchmarks.
//!
//! Facts: `shared/reference/algorithms.md` §1 (checked against Slamtec's SDK 2.1.0).

pub mod capsule;
pub mod driver;
pub mod encode;
pub mod laserscan;
pub mod node;
pub mod protocol;
pub mod publish;
pub mod stream;

pub use driver::{
    DeviceReport, DriverOptions, ModeChoice, Rplidar, RplidarError, S2_BAUD, ScanStream,
};
pub use laserscan::{LaserScanBuilder, LaserScanParams, ScanBuildError};
pub use node::Node;
pub use protocol::{DeviceInfo, Health, ProtocolError, SampleRate, ScanMode};
pub use stream::{Fed, Format, Resync, Stats, StreamDecoder};
