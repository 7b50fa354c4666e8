//! An RPLIDAR S2 emulator on a pseudo-terminal, for tests of the real serial code.
//!
//! It owns the master side of a pty pair; the driver under test opens the slave path like any
//! serial port. It answers GET_INFO, GET_HEALTH, GET_SAMPLERATE and GET_LIDAR_CONF (0x70, 0x71,
//! 0x74, 0x75, 0x7C, 0x7F, 0x01), logs every request (with its checksum verdict), keeps
//! streaming on a motor-speed request (as a real S2 does, algorithms.md §1.7), stops on STOP or
//! any request that expects an answer, and streams dense (0x85), ultra-dense (0x86) or standard
//! (0x81) measurements of a synthetic [`scene_mm`] rotating at 10 Hz. Faults can be scheduled by
//! capsule index: garbage, a flipped byte, a truncated capsule, a restart flag, silence and an
//! unplug (closing the pty master).
//!
//! Capsules are built with `agrinav_bridge::rplidar::encode`; the decoder's own unit tests check
//! that layout against byte vectors written out from the protocol tables.

use agrinav_bridge::rplidar::encode;
use nix::fcntl::{FcntlArg, FdFlag, OFlag, fcntl};
use nix::sys::termios;
use std::fs::File;
use std::io::{ErrorKind, Read, Write};
use std::os::fd::OwnedFd;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Distance (mm) of the synthetic scene at a raw RPLIDAR angle (degrees, clockwise from the
/// LiDAR's 0°): the inside of an 8 m × 8 m square room centred on the LiDAR, a round post of
/// 0.2 m radius 1.5 m away at raw 45°, and no return (0) between raw 200° and 210° (an open
/// door).
pub fn scene_mm(raw_deg: f64) -> u16 {
    let a = raw_deg.rem_euclid(360.0);
    if (200.0..210.0).contains(&a) {
        return 0;
    }
    let t = a.to_radians();
    let wall = 4.0 / t.cos().abs().max(t.sin().abs());
    // Ray–circle intersection with the post (centre at 1.5 m along raw 45°).
    let (px, py) = (
        1.5 * 45f64.to_radians().cos(),
        1.5 * 45f64.to_radians().sin(),
    );
    let (dx, dy) = (t.cos(), t.sin());
    let b = dx * px + dy * py;
    let c = px * px + py * py - 0.2 * 0.2;
    let disc = b * b - c;
    let d = if disc >= 0.0 && b - disc.sqrt() > 0.0 {
        (b - disc.sqrt()).min(wall)
    } else {
        wall
    };
    (d * 1000.0).round() as u16
}

/// Something to do to the stream before capsule (or node) `at` is sent.
#[derive(Debug, Clone, PartialEq)]
pub enum Fault {
    /// Send these bytes first.
    Garbage(Vec<u8>),
    /// Flip bits of byte `offset` of the capsule (breaks its checksum).
    Flip(usize),
    /// Send only the first `keep` bytes of the capsule.
    Truncate(usize),
    /// Set the start (restart) flag on the capsule.
    Restart,
    /// Stop sending, keep the port open.
    Silence,
    /// Close the pty master (unplug).
    Unplug,
}

/// A scan mode the emulator offers.
#[derive(Debug, Clone, PartialEq)]
pub struct EmuMode {
    /// Name (conf 0x7F).
    pub name: &'static str,
    /// µs per sample, Q8 (conf 0x71).
    pub us_q8: u32,
    /// Max distance, Q8 m (conf 0x74).
    pub max_dist_q8: u32,
    /// Answer type (conf 0x75).
    pub answer: u8,
}

/// The S2's two modes as the emulator offers them: Standard (0x81) and DenseBoost (0x85, the
/// typical mode), plus an ultra-dense mode (0x86) to exercise that format.
pub fn s2_modes() -> Vec<EmuMode> {
    vec![
        EmuMode {
            name: "Standard",
            us_q8: 16000,
            max_dist_q8: 30 << 8,
            answer: 0x81,
        },
        EmuMode {
            name: "DenseBoost",
            us_q8: 8000,
            max_dist_q8: 30 << 8,
            answer: 0x85,
        },
        EmuMode {
            name: "UltraDense",
            us_q8: 8000,
            max_dist_q8: 30 << 8,
            answer: 0x86,
        },
    ]
}

/// Emulator settings.
#[derive(Debug, Clone)]
pub struct EmulatorConfig {
    /// Scan modes (ids are indices).
    pub modes: Vec<EmuMode>,
    /// Typical mode id.
    pub typical: u16,
    /// Rotation rate, Hz.
    pub rotation_hz: f64,
    /// Faults by capsule (or node) index since the scan started.
    pub faults: Vec<(usize, Fault)>,
    /// Stop streaming after this many capsules (a bound, so no test can stream forever).
    pub max_units: usize,
    /// Answer nothing at all (a dead device).
    pub mute: bool,
}

impl Default for EmulatorConfig {
    fn default() -> Self {
        EmulatorConfig {
            modes: s2_modes(),
            typical: 1,
            rotation_hz: 10.0,
            faults: Vec::new(),
            max_units: 20_000,
            mute: false,
        }
    }
}

/// A request the emulator received.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Request {
    /// Command byte.
    pub cmd: u8,
    /// Payload (empty for short requests).
    pub payload: Vec<u8>,
    /// True when the checksum (XOR including 0xA5) matched.
    pub checksum_ok: bool,
}

/// A running emulator; stops (and closes the pty) when dropped.
pub struct Emulator {
    /// Path of the pty slave: give it to the driver as the serial port.
    pub path: String,
    log: Arc<Mutex<Vec<Request>>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    _slave: OwnedFd,
}

impl Emulator {
    /// Opens a pty pair and starts the emulator thread.
    pub fn spawn(cfg: EmulatorConfig) -> Emulator {
        let pty = nix::pty::openpty(None, None).expect("openpty");
        let mut t = termios::tcgetattr(&pty.slave).expect("tcgetattr");
        termios::cfmakeraw(&mut t);
        termios::tcsetattr(&pty.slave, termios::SetArg::TCSANOW, &t).expect("tcsetattr");
        let path = nix::unistd::ttyname(&pty.slave)
            .expect("ttyname")
            .to_string_lossy()
            .into_owned();
        // openpty does not set close-on-exec: without it, a child process (the CLI under test,
        // or one spawned by a concurrent test) inherits the master and an "unplug" never
        // hangs up the slave.
        for fd in [&pty.master, &pty.slave] {
            fcntl(fd, FcntlArg::F_SETFD(FdFlag::FD_CLOEXEC)).expect("F_SETFD");
        }
        let flags =
            OFlag::from_bits_truncate(fcntl(&pty.master, FcntlArg::F_GETFL).expect("F_GETFL"));
        fcntl(&pty.master, FcntlArg::F_SETFL(flags | OFlag::O_NONBLOCK)).expect("F_SETFL");
        let master = File::from(pty.master);
        let log = Arc::new(Mutex::new(Vec::new()));
        let stop = Arc::new(AtomicBool::new(false));
        let (l, s) = (log.clone(), stop.clone());
        let thread = std::thread::spawn(move || {
            Device {
                cfg,
                master: Some(master),
                log: l,
                stop: s,
                rx: Vec::new(),
            }
            .run()
        });
        Emulator {
            path,
            log,
            stop,
            thread: Some(thread),
            _slave: pty.slave,
        }
    }

    /// Requests received so far.
    pub fn requests(&self) -> Vec<Request> {
        self.log.lock().map(|l| l.clone()).unwrap_or_default()
    }
}

impl Drop for Emulator {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

struct Device {
    cfg: EmulatorConfig,
    master: Option<File>,
    log: Arc<Mutex<Vec<Request>>>,
    stop: Arc<AtomicBool>,
    rx: Vec<u8>,
}

enum Next {
    Idle,
    Scan(u16),
}

impl Device {
    fn run(mut self) {
        let deadline = Instant::now() + Duration::from_secs(60);
        let mut next = Next::Idle;
        while !self.stop.load(Ordering::SeqCst) && Instant::now() < deadline {
            match next {
                Next::Idle => {
                    next = self.serve_requests();
                    std::thread::sleep(Duration::from_millis(1));
                }
                Next::Scan(mode) => next = self.stream(mode),
            }
        }
    }

    /// Reads whatever the host sent and answers complete requests; returns whether to stream.
    fn serve_requests(&mut self) -> Next {
        let Some(m) = self.master.as_mut() else {
            return Next::Idle;
        };
        let mut buf = [0u8; 256];
        match m.read(&mut buf) {
            Ok(n) if n > 0 => self.rx.extend_from_slice(&buf[..n]),
            _ => {}
        }
        let mut next = Next::Idle;
        while let Some(req) = self.take_request() {
            if let Ok(mut l) = self.log.lock() {
                l.push(req.clone());
            }
            if self.cfg.mute || !req.checksum_ok {
                continue;
            }
            if let Some(n) = self.answer(&req) {
                next = n;
            }
        }
        next
    }

    /// Parses one request from the receive buffer: `A5 cmd [size payload checksum]`.
    fn take_request(&mut self) -> Option<Request> {
        while !self.rx.is_empty() && self.rx[0] != 0xA5 {
            self.rx.remove(0);
        }
        if self.rx.len() < 2 {
            return None;
        }
        let cmd = self.rx[1];
        if cmd & 0x80 == 0 {
            self.rx.drain(..2);
            return Some(Request {
                cmd,
                payload: Vec::new(),
                checksum_ok: true,
            });
        }
        if self.rx.len() < 3 {
            return None;
        }
        let size = self.rx[2] as usize;
        if self.rx.len() < 4 + size {
            return None;
        }
        let payload = self.rx[3..3 + size].to_vec();
        let chk = self.rx[..3 + size].iter().fold(0u8, |a, b| a ^ b);
        let checksum_ok = chk == self.rx[3 + size];
        self.rx.drain(..4 + size);
        Some(Request {
            cmd,
            payload,
            checksum_ok,
        })
    }

    fn reply(&mut self, answer: u8, payload: &[u8]) {
        let len = payload.len() as u32;
        let mut out = vec![
            0xA5,
            0x5A,
            len as u8,
            (len >> 8) as u8,
            (len >> 16) as u8,
            (len >> 24) as u8 & 0x3F,
            answer,
        ];
        out.extend_from_slice(payload);
        self.write_all(&out);
    }

    fn answer(&mut self, req: &Request) -> Option<Next> {
        match req.cmd {
            0x50 => {
                // model 0x71 (S2M1), firmware 1.02, hardware 18, serial 00 01 .. 0F.
                let mut p = vec![0x71, 0x02, 0x01, 18];
                p.extend(0u8..16);
                self.reply(0x04, &p);
            }
            0x52 => self.reply(0x06, &[0, 0, 0]),
            0x59 => self.reply(0x15, &[62, 0, 31, 0]),
            0x84 => {
                let key = u32::from_le_bytes(req.payload.get(..4)?.try_into().ok()?);
                let mode = req
                    .payload
                    .get(4..6)
                    .map(|b| u16::from_le_bytes([b[0], b[1]]) as usize);
                let m = mode.and_then(|i| self.cfg.modes.get(i).cloned());
                let data: Vec<u8> = match (key, m) {
                    (0x70, _) => (self.cfg.modes.len() as u16).to_le_bytes().to_vec(),
                    (0x7C, _) => self.cfg.typical.to_le_bytes().to_vec(),
                    (0x01, _) => [600u16.to_le_bytes(), 0u16.to_le_bytes()].concat(),
                    (0x71, Some(m)) => m.us_q8.to_le_bytes().to_vec(),
                    (0x74, Some(m)) => m.max_dist_q8.to_le_bytes().to_vec(),
                    (0x75, Some(m)) => vec![m.answer],
                    (0x7F, Some(m)) => [m.name.as_bytes(), &[0]].concat(),
                    _ => Vec::new(),
                };
                let mut p = key.to_le_bytes().to_vec();
                p.extend_from_slice(&data);
                self.reply(0x20, &p);
            }
            0x82 => return Some(Next::Scan(u16::from(*req.payload.first()?))),
            0x20 => return Some(Next::Scan(0)),
            _ => {}
        }
        None
    }

    fn write_all(&mut self, mut bytes: &[u8]) {
        while !bytes.is_empty() && !self.stop.load(Ordering::SeqCst) {
            let Some(m) = self.master.as_mut() else {
                return;
            };
            match m.write(bytes) {
                Ok(n) => bytes = &bytes[n..],
                Err(e) if e.kind() == ErrorKind::WouldBlock => {
                    std::thread::sleep(Duration::from_micros(200))
                }
                Err(_) => return,
            }
        }
    }

    /// Streams a scan until a request stops it, a fault ends it or `max_units` is reached.
    fn stream(&mut self, mode_id: u16) -> Next {
        let Some(mode) = self.cfg.modes.get(mode_id as usize).cloned() else {
            return Next::Idle;
        };
        let (unit_len, per_unit) = match mode.answer {
            0x81 => (5u32, 1usize),
            0x85 => (84, 40),
            _ => (170, 64),
        };
        let mut d = vec![0xA5, 0x5A, unit_len as u8, 0, 0, 0x40, mode.answer];
        self.write_all(&d);
        let us = f64::from(mode.us_q8) / 256.0;
        let deg_per_sample = 360.0 * self.cfg.rotation_hz * us * 1e-6;
        for k in 0..self.cfg.max_units {
            if self.stop.load(Ordering::SeqCst) {
                return Next::Idle;
            }
            // Between units, look at requests: STOP or a question ends the stream, 0xA8 does not.
            if k % 8 == 0 {
                let before = self.log.lock().map(|l| l.len()).unwrap_or(0);
                let next = self.serve_requests();
                let stopped = self
                    .log
                    .lock()
                    .map(|l| l[before..].iter().any(|r| r.cmd != 0xA8))
                    .unwrap_or(false);
                if stopped {
                    return next;
                }
            }
            let start_deg = k as f64 * per_unit as f64 * deg_per_sample;
            let q6 = ((start_deg * 64.0).round() as u64 % (360 * 64)) as u16;
            let mut restart = k == 0;
            let mut flip = None;
            let mut keep = None;
            let due: Vec<Fault> = self
                .cfg
                .faults
                .iter()
                .filter(|(at, _)| *at == k)
                .map(|(_, f)| f.clone())
                .collect();
            for f in due {
                match f {
                    Fault::Garbage(g) => self.write_all(&g),
                    Fault::Flip(o) => flip = Some(o),
                    Fault::Truncate(n) => keep = Some(n),
                    Fault::Restart => restart = true,
                    Fault::Silence => {
                        while !self.stop.load(Ordering::SeqCst) {
                            std::thread::sleep(Duration::from_millis(5));
                        }
                        return Next::Idle;
                    }
                    Fault::Unplug => {
                        // Closing the master hangs up the slave and discards what the host has
                        // not read yet; wait a little so the tests can count what was sent.
                        std::thread::sleep(Duration::from_millis(300));
                        self.master = None;
                        return Next::Idle;
                    }
                }
            }
            d.clear();
            let sample_deg = |j: usize| start_deg + j as f64 * deg_per_sample;
            match mode.answer {
                0x81 => {
                    let a = sample_deg(0).rem_euclid(360.0);
                    let prev = (sample_deg(0) - deg_per_sample).rem_euclid(360.0);
                    let q = if scene_mm(a) == 0 { 0 } else { 47 };
                    encode::standard_node(
                        a < prev,
                        q,
                        (a * 64.0) as u32,
                        scene_mm(a).saturating_mul(4),
                        &mut d,
                    );
                }
                0x85 => {
                    let dist: [u16; 40] = std::array::from_fn(|j| scene_mm(sample_deg(j)));
                    encode::dense_capsule(q6, restart, &dist, &mut d);
                }
                _ => {
                    let s: [(u32, u8); 64] =
                        std::array::from_fn(|j| (u32::from(scene_mm(sample_deg(j))), 40));
                    encode::ultra_dense_capsule(k as u32, q6, restart, &s, &mut d);
                }
            }
            if let Some(o) = flip {
                let o = o.min(d.len() - 1);
                d[o] ^= 0x5A;
            }
            if let Some(n) = keep {
                d.truncate(n);
            }
            self.write_all(&d.clone());
        }
        Next::Idle
    }
}
