//! Requests, response descriptors and single-answer payloads of the RPLIDAR serial protocol
//! (Slamtec; reference: `shared/reference/algorithms.md` §1.2-§1.3, §1.7).
//!
//! Everything here is pure: bytes in, values or bytes out. Multi-byte fields are little-endian.

use thiserror::Error;

/// First byte of every request and of every response descriptor.
pub const SYNC_A5: u8 = 0xA5;
/// Second byte of a response descriptor.
pub const SYNC_5A: u8 = 0x5A;

/// Request command bytes (`sl_lidar_cmd.h`).
pub mod cmd {
    /// Stop scanning; no answer.
    pub const STOP: u8 = 0x25;
    /// Soft reset; no answer.
    pub const RESET: u8 = 0x40;
    /// Standard scan (5-byte nodes, answer 0x81).
    pub const SCAN: u8 = 0x20;
    /// Standard scan regardless of motor speed.
    pub const FORCE_SCAN: u8 = 0x21;
    /// Device info (answer 0x04).
    pub const GET_DEVICE_INFO: u8 = 0x50;
    /// Device health (answer 0x06).
    pub const GET_DEVICE_HEALTH: u8 = 0x52;
    /// Legacy sample durations (answer 0x15).
    pub const GET_SAMPLERATE: u8 = 0x59;
    /// Express scan; with the extended protocol the first payload byte is the scan-mode id.
    pub const EXPRESS_SCAN: u8 = 0x82;
    /// Read a configuration entry (answer 0x20).
    pub const GET_LIDAR_CONF: u8 = 0x84;
    /// Motor speed in rpm for S/T-series parts (u16 payload); no answer.
    pub const HQ_MOTOR_SPEED_CTRL: u8 = 0xA8;
}

/// Answer (data type) bytes of response descriptors.
pub mod ans {
    /// Device info, 20 bytes.
    pub const DEVINFO: u8 = 0x04;
    /// Device health, 3 bytes.
    pub const DEVHEALTH: u8 = 0x06;
    /// Sample rate, 4 bytes.
    pub const SAMPLE_RATE: u8 = 0x15;
    /// Configuration answer: u32 type + data.
    pub const GET_LIDAR_CONF: u8 = 0x20;
    /// Standard 5-byte measurement nodes.
    pub const MEASUREMENT: u8 = 0x81;
    /// Legacy express capsule (84 bytes).
    pub const MEASUREMENT_CAPSULED: u8 = 0x82;
    /// Ultra capsule (boost, 132 bytes).
    pub const MEASUREMENT_CAPSULED_ULTRA: u8 = 0x84;
    /// Dense capsule (84 bytes): the S2's DenseBoost.
    pub const MEASUREMENT_DENSE_CAPSULED: u8 = 0x85;
    /// Ultra-dense capsule (170 bytes).
    pub const MEASUREMENT_ULTRA_DENSE_CAPSULED: u8 = 0x86;
}

/// GET_LIDAR_CONF keys used here.
pub mod conf {
    /// Desired rotation speed: u16 rpm + u16 pwm reference.
    pub const DESIRED_ROT_FREQ: u32 = 0x01;
    /// Number of scan modes (u16).
    pub const SCAN_MODE_COUNT: u32 = 0x70;
    /// µs per sample of a mode (u32, Q8).
    pub const SCAN_MODE_US_PER_SAMPLE: u32 = 0x71;
    /// Max distance of a mode (u32, Q8 metres).
    pub const SCAN_MODE_MAX_DISTANCE: u32 = 0x74;
    /// Answer type of a mode (u8).
    pub const SCAN_MODE_ANS_TYPE: u32 = 0x75;
    /// Typical scan mode id (u16).
    pub const SCAN_MODE_TYPICAL: u32 = 0x7C;
    /// Mode name (NUL-terminated string).
    pub const SCAN_MODE_NAME: u32 = 0x7F;
}

/// Longest response payload accepted from a device. Real answers are at most a few dozen bytes
/// (the mode name is at most 64); anything larger is a corrupt descriptor, and accepting it would
/// make a reader wait for (and buffer) up to 2^30 bytes.
pub const MAX_RESPONSE_LEN: u32 = 1024;

/// What went wrong while decoding bytes from the device.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum ProtocolError {
    /// The descriptor announced a payload larger than [`MAX_RESPONSE_LEN`].
    #[error(
        "response descriptor announces {len} bytes per packet (at most {MAX_RESPONSE_LEN} accepted)"
    )]
    ResponseTooLong {
        /// Announced length.
        len: u32,
    },
    /// The device answered with another data type than the request expects.
    #[error("expected answer type 0x{expected:02X}, got 0x{got:02X}")]
    UnexpectedAnswerType {
        /// Answer type the request expects.
        expected: u8,
        /// Answer type received.
        got: u8,
    },
    /// A payload is shorter than its fixed layout.
    #[error("{what}: payload of {len} bytes, need at least {need}")]
    PayloadTooShort {
        /// Which answer.
        what: &'static str,
        /// Bytes received.
        len: usize,
        /// Bytes needed.
        need: usize,
    },
    /// A GET_LIDAR_CONF answer echoes another key than was asked for.
    #[error("LIDAR_CONF answer for key 0x{got:X}, asked for 0x{asked:X}")]
    ConfKeyMismatch {
        /// Key asked for.
        asked: u32,
        /// Key in the answer.
        got: u32,
    },
    /// A scan answer type this decoder does not handle.
    #[error(
        "scan answer type 0x{0:02X} is not supported (supported: 0x81 standard, 0x85 dense, 0x86 ultra-dense)"
    )]
    UnsupportedScanAnswer(u8),
    /// The request payload does not fit in one byte of length.
    #[error("request payload of {0} bytes is longer than 255")]
    RequestTooLong(usize),
}

/// XOR checksum of a request: every byte before the checksum, the 0xA5 sync byte included.
pub fn request_checksum(bytes: &[u8]) -> u8 {
    bytes.iter().fold(0, |acc, b| acc ^ b)
}

/// Encodes a request into `out` (cleared first): `A5 cmd` or, with a payload,
/// `A5 cmd size payload checksum`. Commands with bit 7 set always carry the size byte and the
/// checksum, even with an empty payload, as the SDK's codec does.
pub fn encode_request(cmd: u8, payload: &[u8], out: &mut Vec<u8>) -> Result<(), ProtocolError> {
    out.clear();
    out.push(SYNC_A5);
    out.push(cmd);
    if cmd & 0x80 != 0 || !payload.is_empty() {
        let size = u8::try_from(payload.len())
            .map_err(|_| ProtocolError::RequestTooLong(payload.len()))?;
        out.push(size);
        out.extend_from_slice(payload);
        let chk = request_checksum(out);
        out.push(chk);
    }
    Ok(())
}

/// Payload of a GET_LIDAR_CONF request: u32 key, plus the u16 scan-mode id for per-mode keys.
pub fn conf_request_payload(key: u32, mode: Option<u16>) -> Vec<u8> {
    let mut p = key.to_le_bytes().to_vec();
    if let Some(m) = mode {
        p.extend_from_slice(&m.to_le_bytes());
    }
    p
}

/// Payload of an EXPRESS_SCAN request for a scan mode (working mode = mode id, flags and param 0).
pub fn express_scan_payload(mode_id: u16) -> [u8; 5] {
    // The SDK truncates the mode id to a byte (`sl_u8(scanMode)`).
    [mode_id as u8, 0, 0, 0, 0]
}

/// Send mode of a response descriptor (bits 30..31 of its length word).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SendMode {
    /// One packet.
    Single,
    /// Packets repeat until the next request (scans).
    Loop,
    /// Reserved values 2 and 3.
    Other(u8),
}

/// A decoded response descriptor `A5 5A len:u32 type`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Descriptor {
    /// Length of each data packet (bits 0..29).
    pub len: u32,
    /// Single or loop mode.
    pub mode: SendMode,
    /// Data type (answer) byte.
    pub answer: u8,
}

impl Descriptor {
    /// Decodes the 7 descriptor bytes (sync bytes included); `None` when the sync bytes are wrong.
    pub fn parse(b: &[u8; 7]) -> Option<Descriptor> {
        if b[0] != SYNC_A5 || b[1] != SYNC_5A {
            return None;
        }
        let word = u32::from_le_bytes([b[2], b[3], b[4], b[5]]);
        let mode = match word >> 30 {
            0 => SendMode::Single,
            1 => SendMode::Loop,
            m => SendMode::Other(m as u8),
        };
        Some(Descriptor {
            len: word & 0x3FFF_FFFF,
            mode,
            answer: b[6],
        })
    }

    /// Encodes this descriptor (device side).
    pub fn encode(&self) -> [u8; 7] {
        let mode = match self.mode {
            SendMode::Single => 0u32,
            SendMode::Loop => 1,
            SendMode::Other(m) => u32::from(m & 3),
        };
        let w = ((self.len & 0x3FFF_FFFF) | (mode << 30)).to_le_bytes();
        [SYNC_A5, SYNC_5A, w[0], w[1], w[2], w[3], self.answer]
    }
}

/// Finds a response descriptor in a byte stream, skipping anything before it (stale capsules
/// from a previous scan, line noise). Bounded: holds at most 7 bytes.
#[derive(Debug, Default, Clone)]
pub struct DescriptorScanner {
    buf: [u8; 7],
    len: usize,
    skipped: u64,
}

impl DescriptorScanner {
    /// A scanner waiting for `A5 5A`.
    pub fn new() -> Self {
        Self::default()
    }

    /// Bytes discarded so far while looking for a descriptor.
    pub fn skipped(&self) -> u64 {
        self.skipped
    }

    /// Feeds bytes; returns how many were consumed and the descriptor once complete (the bytes
    /// after it are left unconsumed for the payload reader).
    pub fn feed(&mut self, input: &[u8]) -> (usize, Option<Descriptor>) {
        for (i, &b) in input.iter().enumerate() {
            match self.len {
                0 if b != SYNC_A5 => {
                    self.skipped += 1;
                    continue;
                }
                1 if b != SYNC_5A => {
                    // 0xA5 followed by anything but 0x5A: that A5 was noise; `b` may itself be A5.
                    self.skipped += 1;
                    if b != SYNC_A5 {
                        self.skipped += 1;
                        self.len = 0;
                    }
                    continue;
                }
                _ => {}
            }
            self.buf[self.len] = b;
            self.len += 1;
            if self.len == 7 {
                self.len = 0;
                return (i + 1, Descriptor::parse(&self.buf));
            }
        }
        (input.len(), None)
    }
}

/// GET_DEVICE_INFO answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DeviceInfo {
    /// Model byte: major = `model >> 4`, sub = `model & 0xF`.
    pub model: u8,
    /// Firmware: major = `>> 8`, minor = `& 0xFF`.
    pub firmware: u16,
    /// Hardware revision.
    pub hardware: u8,
    /// Serial number.
    pub serial: [u8; 16],
}

impl DeviceInfo {
    /// Decodes the 20-byte payload.
    pub fn parse(p: &[u8]) -> Result<Self, ProtocolError> {
        need("GET_INFO", p, 20)?;
        let mut serial = [0u8; 16];
        serial.copy_from_slice(&p[4..20]);
        Ok(DeviceInfo {
            model: p[0],
            firmware: u16::from_le_bytes([p[1], p[2]]),
            hardware: p[3],
            serial,
        })
    }

    /// Encodes the 20-byte payload (device side).
    pub fn encode(&self) -> [u8; 20] {
        let mut p = [0u8; 20];
        p[0] = self.model;
        p[1..3].copy_from_slice(&self.firmware.to_le_bytes());
        p[3] = self.hardware;
        p[4..].copy_from_slice(&self.serial);
        p
    }

    /// Model name as the SDK prints it (`S2M1` for model 0x71).
    pub fn model_name(&self) -> String {
        let major = self.model >> 4;
        let sub = self.model & 0xF;
        match major {
            12.. => format!("M{}M{sub}", major - 11),
            9..=11 => format!("T{}M{sub}", major - 8),
            6..=8 => format!("S{}M{sub}", major - 5),
            4..=5 => format!("C{}M{sub}", major - 3),
            _ => format!("A{major}M{sub}"),
        }
    }

    /// Serial number as 32 upper-case hex digits.
    pub fn serial_hex(&self) -> String {
        self.serial.iter().map(|b| format!("{b:02X}")).collect()
    }

    /// True for parts that take their speed in rpm (0xA8), i.e. S, T and M series.
    pub fn has_rpm_motor_control(&self) -> bool {
        self.model >> 4 >= 6
    }
}

/// GET_DEVICE_HEALTH answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Health {
    /// 0 OK, 1 warning, 2 error.
    pub status: u8,
    /// Device error code.
    pub error_code: u16,
}

impl Health {
    /// Decodes the 3-byte payload.
    pub fn parse(p: &[u8]) -> Result<Self, ProtocolError> {
        need("GET_HEALTH", p, 3)?;
        Ok(Health {
            status: p[0],
            error_code: u16::from_le_bytes([p[1], p[2]]),
        })
    }

    /// Encodes the 3-byte payload (device side).
    pub fn encode(&self) -> [u8; 3] {
        let e = self.error_code.to_le_bytes();
        [self.status, e[0], e[1]]
    }

    /// "OK", "warning", "error" or "unknown".
    pub fn status_name(&self) -> &'static str {
        match self.status {
            0 => "OK",
            1 => "warning",
            2 => "error",
            _ => "unknown",
        }
    }
}

/// GET_SAMPLERATE answer (legacy sample durations).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SampleRate {
    /// µs per sample in standard scan.
    pub std_us: u16,
    /// µs per sample in express scan.
    pub express_us: u16,
}

impl SampleRate {
    /// Decodes the 4-byte payload.
    pub fn parse(p: &[u8]) -> Result<Self, ProtocolError> {
        need("GET_SAMPLERATE", p, 4)?;
        Ok(SampleRate {
            std_us: u16::from_le_bytes([p[0], p[1]]),
            express_us: u16::from_le_bytes([p[2], p[3]]),
        })
    }
}

/// Splits a GET_LIDAR_CONF answer into its data, checking the echoed key.
pub fn conf_answer_data(key: u32, p: &[u8]) -> Result<&[u8], ProtocolError> {
    need("GET_LIDAR_CONF", p, 4)?;
    let got = u32::from_le_bytes([p[0], p[1], p[2], p[3]]);
    if got != key {
        return Err(ProtocolError::ConfKeyMismatch { asked: key, got });
    }
    Ok(&p[4..])
}

/// Reads a u16 conf value (mode count, typical mode).
pub fn conf_u16(what: &'static str, data: &[u8]) -> Result<u16, ProtocolError> {
    need(what, data, 2)?;
    Ok(u16::from_le_bytes([data[0], data[1]]))
}

/// Reads a u32 conf value (Q8 fields).
pub fn conf_u32(what: &'static str, data: &[u8]) -> Result<u32, ProtocolError> {
    need(what, data, 4)?;
    Ok(u32::from_le_bytes([data[0], data[1], data[2], data[3]]))
}

/// Reads a mode name: up to the first NUL, at most 64 bytes (the SDK copies at most 64), lossy
/// UTF-8.
pub fn conf_name(data: &[u8]) -> Result<String, ProtocolError> {
    if data.is_empty() {
        return Err(ProtocolError::PayloadTooShort {
            what: "scan mode name",
            len: 0,
            need: 1,
        });
    }
    let d = &data[..data.len().min(64)];
    let end = d.iter().position(|&b| b == 0).unwrap_or(d.len());
    Ok(String::from_utf8_lossy(&d[..end]).into_owned())
}

/// One scan mode as GET_LIDAR_CONF describes it.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanMode {
    /// Mode id (the EXPRESS_SCAN working mode).
    pub id: u16,
    /// µs per sample, Q8 as sent.
    pub us_per_sample_q8: u32,
    /// Max distance, Q8 metres as sent.
    pub max_distance_q8: u32,
    /// Answer type of the mode's scan stream.
    pub answer: u8,
    /// Mode name ("Standard", "DenseBoost", ...).
    pub name: String,
}

impl ScanMode {
    /// µs per sample as the SDK computes it: `(float)(q8 / 256.0)`.
    pub fn us_per_sample(&self) -> f32 {
        (f64::from(self.us_per_sample_q8) / 256.0) as f32
    }

    /// Max distance as the SDK (and so rplidar_ros's `range_max`) computes it: `(float)(q8 >> 8)`,
    /// whole metres.
    pub fn max_distance_m(&self) -> f32 {
        (self.max_distance_q8 >> 8) as f32
    }

    /// The SDK's integer sample duration, `(u64)(us_per_sample + 0.5)`, used by the capsule
    /// discard threshold.
    pub fn sample_duration_us(&self) -> u32 {
        (self.us_per_sample() + 0.5) as u32
    }
}

fn need(what: &'static str, p: &[u8], n: usize) -> Result<(), ProtocolError> {
    if p.len() < n {
        Err(ProtocolError::PayloadTooShort {
            what,
            len: p.len(),
            need: n,
        })
    } else {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn legacy_express_request_matches_the_worked_example() {
        // algorithms.md §1.2: A5 82 05 00 00 00 00 00 22.
        let mut out = Vec::new();
        encode_request(cmd::EXPRESS_SCAN, &[0; 5], &mut out).unwrap();
        assert_eq!(out, [0xA5, 0x82, 0x05, 0, 0, 0, 0, 0, 0x22]);
    }

    #[test]
    fn requests_without_payload_are_two_bytes() {
        let mut out = Vec::new();
        encode_request(cmd::STOP, &[], &mut out).unwrap();
        assert_eq!(out, [0xA5, 0x25]);
        encode_request(cmd::GET_DEVICE_INFO, &[], &mut out).unwrap();
        assert_eq!(out, [0xA5, 0x50]);
    }

    #[test]
    fn motor_speed_request_checksum_includes_the_sync_byte() {
        let mut out = Vec::new();
        encode_request(cmd::HQ_MOTOR_SPEED_CTRL, &600u16.to_le_bytes(), &mut out).unwrap();
        // 600 = 0x0258: A5 A8 02 58 02, checksum A5^A8^02^58^02 = 0x55.
        assert_eq!(
            out,
            [
                0xA5,
                0xA8,
                0x02,
                0x58,
                0x02,
                0xA5 ^ 0xA8 ^ 0x02 ^ 0x58 ^ 0x02
            ]
        );
        assert_eq!(out[5], 0x55);
    }

    #[test]
    fn documented_descriptors_parse() {
        let d = Descriptor::parse(&[0xA5, 0x5A, 0x05, 0, 0, 0x40, 0x81]).unwrap();
        assert_eq!(
            d,
            Descriptor {
                len: 5,
                mode: SendMode::Loop,
                answer: 0x81
            }
        );
        let d = Descriptor::parse(&[0xA5, 0x5A, 0x14, 0, 0, 0, 0x04]).unwrap();
        assert_eq!(
            d,
            Descriptor {
                len: 20,
                mode: SendMode::Single,
                answer: 0x04
            }
        );
        assert_eq!(d.encode(), [0xA5, 0x5A, 0x14, 0, 0, 0, 0x04]);
        assert!(Descriptor::parse(&[0xA5, 0x5B, 0x14, 0, 0, 0, 0x04]).is_none());
    }

    #[test]
    fn scanner_skips_noise_and_a_lone_a5() {
        let mut s = DescriptorScanner::new();
        let bytes = [
            0x12, 0xA5, 0xA5, 0x5A, 0x03, 0, 0, 0, 0x06, 0x00, 0x00, 0x00,
        ];
        let (n, d) = s.feed(&bytes);
        assert_eq!(n, 9);
        assert_eq!(
            d.unwrap(),
            Descriptor {
                len: 3,
                mode: SendMode::Single,
                answer: 0x06
            }
        );
        assert_eq!(s.skipped(), 2);
    }

    #[test]
    fn device_info_and_model_names() {
        let mut p = [0u8; 20];
        p[0] = 0x71;
        p[1] = 0x18;
        p[2] = 0x01;
        p[3] = 0x12;
        p[4] = 0xAB;
        let i = DeviceInfo::parse(&p).unwrap();
        assert_eq!(i.model_name(), "S2M1");
        assert_eq!(i.firmware >> 8, 1);
        assert_eq!(i.firmware & 0xFF, 0x18);
        assert!(i.serial_hex().starts_with("AB00"));
        assert!(i.has_rpm_motor_control());
        assert_eq!(DeviceInfo { model: 0x18, ..i }.model_name(), "A1M8");
        assert!(matches!(
            DeviceInfo::parse(&p[..19]),
            Err(ProtocolError::PayloadTooShort { len: 19, .. })
        ));
    }

    #[test]
    fn conf_answers_check_the_key_and_lengths() {
        let mut p = conf::SCAN_MODE_TYPICAL.to_le_bytes().to_vec();
        p.extend_from_slice(&1u16.to_le_bytes());
        let d = conf_answer_data(conf::SCAN_MODE_TYPICAL, &p).unwrap();
        assert_eq!(conf_u16("typical", d).unwrap(), 1);
        assert!(matches!(
            conf_answer_data(conf::SCAN_MODE_COUNT, &p),
            Err(ProtocolError::ConfKeyMismatch {
                asked: 0x70,
                got: 0x7C
            })
        ));
        assert!(conf_u32("us", &[1, 2]).is_err());
        assert_eq!(conf_name(b"DenseBoost\0junk").unwrap(), "DenseBoost");
        assert!(conf_name(b"").is_err());
    }

    #[test]
    fn scan_mode_numbers_follow_the_sdk() {
        let m = ScanMode {
            id: 1,
            us_per_sample_q8: 8000,
            max_distance_q8: 30 << 8 | 0x80,
            answer: 0x85,
            name: "DenseBoost".into(),
        };
        assert_eq!(m.us_per_sample(), 31.25);
        assert_eq!(m.sample_duration_us(), 31);
        assert_eq!(m.max_distance_m(), 30.0);
    }
}
