//! Serial I/O: talks to an RPLIDAR over a serial port (the `serialport` crate) and turns its scan
//! stream into [`Scan`]s with [`StreamDecoder`] and [`LaserScanBuilder`].
//!
//! Every read has a timeout, so nothing here can hang: a device that does not answer gives
//! [`RplidarError::Timeout`], one that goes quiet while scanning gives [`RplidarError::Silent`],
//! and an unplugged device (or a closed pseudo-terminal) gives [`RplidarError::Unplugged`].

use super::laserscan::{LaserScanBuilder, LaserScanParams, ScanBuildError};
use super::node::Node;
use super::protocol::{
    self, DescriptorScanner, DeviceInfo, Health, ProtocolError, SampleRate, ScanMode, ans, cmd,
    conf,
};
use super::stream::{Format, Resync, Stats, StreamDecoder};
use agrinav_controller::lidar::Scan;
use std::io::{self, Read, Write};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};
use thiserror::Error;

/// The S2's link rate.
pub const S2_BAUD: u32 = 1_000_000;

/// Errors of the serial driver.
#[derive(Debug, Error)]
pub enum RplidarError {
    /// The port could not be opened or configured.
    #[error("cannot open serial port {port}: {source}")]
    Open {
        /// Port path.
        port: String,
        /// Cause.
        source: serialport::Error,
    },
    /// The device went away: end of file, hang-up or an I/O error on the port.
    #[error("device unplugged or port closed: {0}")]
    Unplugged(#[source] io::Error),
    /// No (complete) answer to a request in time.
    #[error("no answer to {what} within {ms} ms")]
    Timeout {
        /// The request.
        what: &'static str,
        /// Timeout.
        ms: u64,
    },
    /// No scan data for too long while scanning.
    #[error("device silent for {ms} ms while scanning (no complete rotation)")]
    Silent {
        /// How long.
        ms: u64,
    },
    /// Bytes that do not follow the protocol.
    #[error(transparent)]
    Protocol(#[from] ProtocolError),
    /// The device reports an internal error.
    #[error("device health is 'error' (code 0x{code:04X}); power-cycle the LiDAR")]
    HealthError {
        /// Device error code.
        code: u16,
    },
    /// The requested scan mode does not exist.
    #[error("scan mode {0:?} not offered by the device (modes: {1})")]
    UnknownMode(String, String),
    /// A rotation could not become a scan.
    #[error(transparent)]
    Scan(#[from] ScanBuildError),
}

/// Which scan mode to start.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum ModeChoice {
    /// The device's typical mode (rplidar_ros's default; DenseBoost on an S2).
    #[default]
    Typical,
    /// A mode by id.
    Id(u16),
    /// A mode by name ("Standard", "DenseBoost", ...).
    Name(String),
}

/// Driver settings.
#[derive(Debug, Clone, PartialEq)]
pub struct DriverOptions {
    /// Longest wait for one answer.
    pub answer_timeout: Duration,
    /// Longest time without a completed rotation while scanning.
    pub silence_timeout: Duration,
    /// Target rotation rate (rplidar_ros's `scan_frequency`); also sets the motor speed.
    pub scan_frequency_hz: f32,
    /// Resynchronisation policy of the stream decoder.
    pub resync: Resync,
    /// rplidar_ros's `angle_compensate`.
    pub angle_compensate: bool,
    /// rplidar_ros's `inverted`.
    pub inverted: bool,
}

impl Default for DriverOptions {
    fn default() -> Self {
        DriverOptions {
            answer_timeout: Duration::from_millis(1000),
            silence_timeout: Duration::from_millis(2000),
            scan_frequency_hz: 10.0,
            resync: Resync::Robust,
            angle_compensate: true,
            inverted: false,
        }
    }
}

/// Everything `agrinav rplidar info` reports.
#[derive(Debug, Clone, PartialEq)]
pub struct DeviceReport {
    /// GET_INFO.
    pub info: DeviceInfo,
    /// GET_HEALTH.
    pub health: Health,
    /// GET_SAMPLERATE (None when the device does not answer it; newer parts may not).
    pub sample_rate: Option<SampleRate>,
    /// Typical mode id.
    pub typical_mode: u16,
    /// Every scan mode.
    pub modes: Vec<ScanMode>,
}

/// A connected RPLIDAR, not scanning.
pub struct Rplidar {
    port: Box<dyn serialport::SerialPort>,
    opts: DriverOptions,
    rx: Vec<u8>,
    pending: Vec<u8>,
    req: Vec<u8>,
    /// Set when the port refused the requested baud rate (a pseudo-terminal may) and the
    /// driver carried on at the port's own rate.
    pub baud_note: Option<String>,
}

/// Poll interval of the port: the longest a read blocks before the driver checks its deadlines.
const READ_SLICE: Duration = Duration::from_millis(20);

impl Rplidar {
    /// Opens `path` at `baud` (8N1, no flow control). A port that refuses the rate (some
    /// pseudo-terminals refuse custom rates) is opened at its current rate instead and the fact
    /// is kept in [`Rplidar::baud_note`]: the rate means nothing on a pty, and on a real adapter
    /// a wrong rate shows up as timeouts, never as a hang.
    pub fn open(path: &str, baud: u32, opts: DriverOptions) -> Result<Self, RplidarError> {
        let builder = serialport::new(path, baud).timeout(READ_SLICE);
        let (port, note) = match builder.clone().open() {
            Ok(p) => (p, None),
            Err(e) if e.kind() == serialport::ErrorKind::InvalidInput => {
                let p = serialport::new(path, 115_200)
                    .timeout(READ_SLICE)
                    .open()
                    .map_err(|source| RplidarError::Open {
                        port: path.to_string(),
                        source,
                    })?;
                (
                    p,
                    Some(format!(
                        "port refused {baud} baud ({e}); using its current rate"
                    )),
                )
            }
            Err(source) => {
                return Err(RplidarError::Open {
                    port: path.to_string(),
                    source,
                });
            }
        };
        let mut l = Rplidar::from_port(port, opts);
        l.baud_note = note;
        Ok(l)
    }

    /// Wraps an already opened port (its timeout is set to the driver's poll interval).
    pub fn from_port(mut port: Box<dyn serialport::SerialPort>, opts: DriverOptions) -> Self {
        // Best effort: a port that keeps its own timeout still returns, just less promptly.
        let _ = port.set_timeout(READ_SLICE);
        Rplidar {
            port,
            opts,
            rx: vec![0; 4096],
            pending: Vec::new(),
            req: Vec::new(),
            baud_note: None,
        }
    }

    /// The options.
    pub fn options(&self) -> &DriverOptions {
        &self.opts
    }

    fn send(&mut self, command: u8, payload: &[u8]) -> Result<(), RplidarError> {
        protocol::encode_request(command, payload, &mut self.req)?;
        self.port
            .write_all(&self.req)
            .map_err(RplidarError::Unplugged)?;
        self.port.flush().map_err(RplidarError::Unplugged)
    }

    /// One read slice: Ok(n) bytes (possibly 0 on timeout), Err on end of file or I/O error.
    fn read_some(&mut self) -> Result<usize, RplidarError> {
        match self.port.read(&mut self.rx) {
            Ok(0) => Err(RplidarError::Unplugged(io::Error::new(
                io::ErrorKind::UnexpectedEof,
                "end of file on the port",
            ))),
            Ok(n) => Ok(n),
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::TimedOut
                        | io::ErrorKind::WouldBlock
                        | io::ErrorKind::Interrupted
                ) =>
            {
                Ok(0)
            }
            Err(e) => Err(RplidarError::Unplugged(e)),
        }
    }

    /// Sends a request and returns its answer payload. Descriptors of another type (or
    /// impossible length) found on the way are skipped: they are stale scan bytes that happen to
    /// look like `A5 5A`.
    fn request(
        &mut self,
        what: &'static str,
        command: u8,
        payload: &[u8],
        answer: u8,
    ) -> Result<Vec<u8>, RplidarError> {
        let _ = self.port.clear(serialport::ClearBuffer::Input);
        self.pending.clear();
        self.send(command, payload)?;
        let deadline = Instant::now() + self.opts.answer_timeout;
        let ms = self.opts.answer_timeout.as_millis() as u64;
        let mut scanner = DescriptorScanner::new();
        let mut mismatch: Option<ProtocolError> = None;
        let mut body: Option<(usize, Vec<u8>)> = None;
        loop {
            if Instant::now() >= deadline {
                return Err(mismatch
                    .map(RplidarError::Protocol)
                    .unwrap_or(RplidarError::Timeout { what, ms }));
            }
            let n = self.read_some()?;
            let mut chunk = &self.rx[..n];
            while !chunk.is_empty() {
                if let Some((len, buf)) = body.as_mut() {
                    let take = (*len - buf.len()).min(chunk.len());
                    buf.extend_from_slice(&chunk[..take]);
                    chunk = &chunk[take..];
                    if buf.len() == *len {
                        return Ok(std::mem::take(buf));
                    }
                    continue;
                }
                let (used, d) = scanner.feed(chunk);
                chunk = &chunk[used..];
                if let Some(d) = d {
                    if d.answer != answer {
                        mismatch = Some(ProtocolError::UnexpectedAnswerType {
                            expected: answer,
                            got: d.answer,
                        });
                    } else if d.len > protocol::MAX_RESPONSE_LEN {
                        mismatch = Some(ProtocolError::ResponseTooLong { len: d.len });
                    } else if d.len == 0 {
                        return Ok(Vec::new());
                    } else {
                        body = Some((d.len as usize, Vec::with_capacity(d.len as usize)));
                    }
                }
            }
        }
    }

    /// STOP (no answer); waits 100 ms like the SDK, then drops whatever arrived meanwhile.
    pub fn stop(&mut self) -> Result<(), RplidarError> {
        self.send(cmd::STOP, &[])?;
        std::thread::sleep(Duration::from_millis(100));
        let _ = self.port.clear(serialport::ClearBuffer::Input);
        Ok(())
    }

    /// RESET (no answer).
    pub fn reset(&mut self) -> Result<(), RplidarError> {
        self.send(cmd::RESET, &[])
    }

    /// HQ_MOTOR_SPEED_CTRL (0xA8): motor speed in rpm (no answer).
    pub fn set_motor_rpm(&mut self, rpm: u16) -> Result<(), RplidarError> {
        self.send(cmd::HQ_MOTOR_SPEED_CTRL, &rpm.to_le_bytes())
    }

    /// GET_INFO.
    pub fn device_info(&mut self) -> Result<DeviceInfo, RplidarError> {
        let p = self.request("GET_INFO", cmd::GET_DEVICE_INFO, &[], ans::DEVINFO)?;
        Ok(DeviceInfo::parse(&p)?)
    }

    /// GET_HEALTH.
    pub fn health(&mut self) -> Result<Health, RplidarError> {
        let p = self.request("GET_HEALTH", cmd::GET_DEVICE_HEALTH, &[], ans::DEVHEALTH)?;
        Ok(Health::parse(&p)?)
    }

    /// GET_SAMPLERATE.
    pub fn sample_rate(&mut self) -> Result<SampleRate, RplidarError> {
        let p = self.request("GET_SAMPLERATE", cmd::GET_SAMPLERATE, &[], ans::SAMPLE_RATE)?;
        Ok(SampleRate::parse(&p)?)
    }

    /// GET_LIDAR_CONF: the data of entry `key` (for scan mode `mode` when given).
    pub fn lidar_conf(&mut self, key: u32, mode: Option<u16>) -> Result<Vec<u8>, RplidarError> {
        let payload = protocol::conf_request_payload(key, mode);
        let p = self.request(
            "GET_LIDAR_CONF",
            cmd::GET_LIDAR_CONF,
            &payload,
            ans::GET_LIDAR_CONF,
        )?;
        Ok(protocol::conf_answer_data(key, &p)?.to_vec())
    }

    /// Number of scan modes (conf 0x70).
    pub fn mode_count(&mut self) -> Result<u16, RplidarError> {
        let d = self.lidar_conf(conf::SCAN_MODE_COUNT, None)?;
        Ok(protocol::conf_u16("scan mode count", &d)?)
    }

    /// Typical scan mode id (conf 0x7C).
    pub fn typical_mode(&mut self) -> Result<u16, RplidarError> {
        let d = self.lidar_conf(conf::SCAN_MODE_TYPICAL, None)?;
        Ok(protocol::conf_u16("typical scan mode", &d)?)
    }

    /// One scan mode: µs per sample (0x71), max distance (0x74), answer type (0x75), name (0x7F).
    pub fn scan_mode(&mut self, id: u16) -> Result<ScanMode, RplidarError> {
        let us = self.lidar_conf(conf::SCAN_MODE_US_PER_SAMPLE, Some(id))?;
        let dist = self.lidar_conf(conf::SCAN_MODE_MAX_DISTANCE, Some(id))?;
        let answer = self.lidar_conf(conf::SCAN_MODE_ANS_TYPE, Some(id))?;
        let name = self.lidar_conf(conf::SCAN_MODE_NAME, Some(id))?;
        Ok(ScanMode {
            id,
            us_per_sample_q8: protocol::conf_u32("µs per sample", &us)?,
            max_distance_q8: protocol::conf_u32("max distance", &dist)?,
            answer: *answer.first().ok_or(ProtocolError::PayloadTooShort {
                what: "scan mode answer type",
                len: 0,
                need: 1,
            })?,
            name: protocol::conf_name(&name)?,
        })
    }

    /// Every scan mode.
    pub fn scan_modes(&mut self) -> Result<Vec<ScanMode>, RplidarError> {
        let n = self.mode_count()?;
        (0..n).map(|id| self.scan_mode(id)).collect()
    }

    /// Info, health, sample rate and scan modes.
    pub fn report(&mut self) -> Result<DeviceReport, RplidarError> {
        self.stop()?;
        let info = self.device_info()?;
        let health = self.health()?;
        let sample_rate = match self.sample_rate() {
            Ok(s) => Some(s),
            Err(RplidarError::Timeout { .. }) => None,
            Err(e) => return Err(e),
        };
        let typical_mode = self.typical_mode()?;
        let modes = self.scan_modes()?;
        Ok(DeviceReport {
            info,
            health,
            sample_rate,
            typical_mode,
            modes,
        })
    }

    /// Starts scanning in `choice` (the SDK's sequence: STOP, GET_INFO, health check, mode
    /// lookup, motor speed, then EXPRESS_SCAN with the mode id, or SCAN for a standard mode).
    /// On error the port is closed with the driver.
    pub fn start_scan(mut self, choice: &ModeChoice) -> Result<ScanStream, RplidarError> {
        let (mode, format) = self.start_scan_inner(choice)?;
        Ok(ScanStream::new(self, mode, format))
    }

    fn start_scan_inner(
        &mut self,
        choice: &ModeChoice,
    ) -> Result<(ScanMode, Format), RplidarError> {
        self.stop()?;
        let info = self.device_info()?;
        let health = self.health()?;
        if health.status == 2 {
            return Err(RplidarError::HealthError {
                code: health.error_code,
            });
        }
        let mode = match choice {
            ModeChoice::Typical => {
                let id = self.typical_mode()?;
                self.scan_mode(id)?
            }
            ModeChoice::Id(id) => self.scan_mode(*id)?,
            ModeChoice::Name(name) => {
                let modes = self.scan_modes()?;
                let names = modes
                    .iter()
                    .map(|m| m.name.clone())
                    .collect::<Vec<_>>()
                    .join(", ");
                modes
                    .into_iter()
                    .find(|m| &m.name == name)
                    .ok_or(RplidarError::UnknownMode(name.clone(), names))?
            }
        };
        let format = Format::from_answer(mode.answer)?;
        if info.has_rpm_motor_control() {
            self.set_motor_rpm((self.opts.scan_frequency_hz * 60.0) as u16)?;
        }
        let _ = self.port.clear(serialport::ClearBuffer::Input);
        let (command, payload): (u8, Vec<u8>) = match format {
            Format::Standard => (cmd::SCAN, Vec::new()),
            Format::Capsule(_) => (
                cmd::EXPRESS_SCAN,
                protocol::express_scan_payload(mode.id).to_vec(),
            ),
        };
        self.send(command, &payload)?;
        // The descriptor, then the stream; bytes after the descriptor stay in `pending`.
        let deadline = Instant::now() + self.opts.answer_timeout;
        let mut scanner = DescriptorScanner::new();
        loop {
            if Instant::now() >= deadline {
                return Err(RplidarError::Timeout {
                    what: "scan start",
                    ms: self.opts.answer_timeout.as_millis() as u64,
                });
            }
            let n = self.read_some()?;
            let (used, d) = scanner.feed(&self.rx[..n]);
            if let Some(d) = d {
                if d.answer != mode.answer {
                    return Err(ProtocolError::UnexpectedAnswerType {
                        expected: mode.answer,
                        got: d.answer,
                    }
                    .into());
                }
                self.pending.clear();
                self.pending.extend_from_slice(&self.rx[used..n]);
                return Ok((mode, format));
            }
        }
    }
}

/// A running scan: yields one [`Scan`] per rotation.
pub struct ScanStream {
    lidar: Rplidar,
    mode: ScanMode,
    decoder: StreamDecoder,
    builder: LaserScanBuilder,
    rotation_start_us: i64,
}

fn now_us() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_micros() as i64)
        .unwrap_or(0)
}

impl ScanStream {
    fn new(lidar: Rplidar, mode: ScanMode, format: Format) -> Self {
        let o = &lidar.opts;
        let params = LaserScanParams {
            us_per_sample: mode.us_per_sample(),
            scan_frequency_hz: o.scan_frequency_hz,
            max_distance_m: mode.max_distance_m(),
            angle_compensate: o.angle_compensate,
            inverted: o.inverted,
        };
        let decoder = StreamDecoder::new(format, mode.sample_duration_us(), o.resync);
        ScanStream {
            lidar,
            mode,
            decoder,
            builder: LaserScanBuilder::new(params),
            rotation_start_us: now_us(),
        }
    }

    /// The running scan mode.
    pub fn mode(&self) -> &ScanMode {
        &self.mode
    }

    /// Decoder counters (checksum errors, restarts, ...).
    pub fn stats(&self) -> Stats {
        self.decoder.stats()
    }

    /// The rplidar_ros parameters in use.
    pub fn params(&self) -> &LaserScanParams {
        self.builder.params()
    }

    /// Blocks until the next rotation and fills `out`. Its stamp is the time the rotation began
    /// (the previous one completed), µs since the Unix epoch: what rplidar_ros's "time before the
    /// grab call" amounts to when it keeps up with the device.
    pub fn next_scan(&mut self, out: &mut Scan) -> Result<(), RplidarError> {
        let stamp = self.wait_rotation()?;
        self.builder.build(self.decoder.rotation(), stamp, out)?;
        Ok(())
    }

    /// Blocks until the next rotation and returns its nodes (arrival order, raw SDK units).
    pub fn next_rotation(&mut self) -> Result<&[Node], RplidarError> {
        self.wait_rotation()?;
        Ok(self.decoder.rotation())
    }

    /// Reads until a rotation completes; returns its stamp.
    fn wait_rotation(&mut self) -> Result<i64, RplidarError> {
        let silence = self.lidar.opts.silence_timeout;
        let mut last_progress = Instant::now();
        loop {
            // Leftover bytes first (after the descriptor, or after the previous rotation).
            if !self.lidar.pending.is_empty() {
                let fed = self.decoder.feed(&self.lidar.pending);
                self.lidar.pending.drain(..fed.consumed);
                if fed.rotation_ready {
                    return Ok(self.finish());
                }
            }
            if last_progress.elapsed() >= silence {
                return Err(RplidarError::Silent {
                    ms: silence.as_millis() as u64,
                });
            }
            let n = self.lidar.read_some()?;
            if n > 0 {
                let units_before = self.decoder.stats().units_ok;
                let rx = std::mem::take(&mut self.lidar.rx);
                self.lidar.pending.extend_from_slice(&rx[..n]);
                self.lidar.rx = rx;
                // Progress means valid data, not just bytes: a port spewing garbage is silent too.
                let fed = self.decoder.feed(&self.lidar.pending);
                self.lidar.pending.drain(..fed.consumed);
                if self.decoder.stats().units_ok > units_before {
                    last_progress = Instant::now();
                }
                if fed.rotation_ready {
                    return Ok(self.finish());
                }
            }
        }
    }

    fn finish(&mut self) -> i64 {
        self.decoder.take_rotation();
        std::mem::replace(&mut self.rotation_start_us, now_us())
    }

    /// Stops scanning (STOP) and returns the idle driver.
    pub fn stop(mut self) -> Result<Rplidar, RplidarError> {
        self.lidar.stop()?;
        Ok(self.lidar)
    }

    /// Sends a motor speed while scanning (the device keeps streaming, §1.7).
    pub fn set_motor_rpm(&mut self, rpm: u16) -> Result<(), RplidarError> {
        self.lidar.set_motor_rpm(rpm)
    }
}
