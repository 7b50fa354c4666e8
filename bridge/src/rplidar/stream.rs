//! The scan-stream decoder: bytes after a scan's response descriptor → measurement nodes →
//! rotations. A pure, bounded-memory state machine over byte slices (no I/O, no clock), so it
//! can be fuzzed and benchmarked; the serial driver feeds it whatever the port returns.
//!
//! Memory: one capsule buffer, one cached capsule and two rotation buffers capped at
//! [`MAX_NODES_PER_ROTATION`] nodes, all allocated in [`StreamDecoder::new`]; nothing grows
//! afterwards, whatever the input.
//!
//! ## Resynchronisation
//! [`Resync::Sdk`] reproduces Slamtec's SDK byte for byte (algorithms.md §1.7): bytes are examined
//! once, a failed second sync byte is consumed, a failed checksum throws the whole capsule away,
//! and any framing error also drops the cached capsule, so garbage between two capsules loses
//! the capsule before it.
//!
//! [`Resync::Robust`] (the default) loses less:
//! * after a failed checksum (or a failed second sync byte) it backtracks: the next candidate
//!   sync pair *inside* the rejected bytes is tried, so a capsule that starts within garbage or
//!   right after a truncated capsule is still found;
//! * the cached capsule survives garbage; instead of trusting the framing, a lost capsule is
//!   detected by its angle: when the span between two capsule starts exceeds 1.5 × the previous
//!   accepted span (the rotation rate changes by far less between capsules, 1-2 ms apart; four
//!   wide spans in a row are taken as a real change of rate), the capsules
//!   were not adjacent, so the cached one is dropped rather than stretched over the gap; when
//!   bytes were lost before any span is known (right after the start), the cached capsule is
//!   dropped as the SDK would;
//! * standard 5-byte nodes with an impossible angle (≥ 360°) are dropped (they have only two
//!   check bits, so a misaligned stream passes the checks one time in four).
//!
//! On a clean stream both policies give identical nodes.

use super::capsule::{self, CapsuleKind, EmitState, MAX_CAPSULE_LEN, START_FLAG};
use super::node::{self, Node, STANDARD_NODE_LEN};
use super::protocol::{ProtocolError, ans};

/// Cap on the nodes in one rotation, as in the SDK (and rplidar_ros's node array): when a
/// rotation grows past it (lost 0° crossings), the last node is overwritten.
pub const MAX_NODES_PER_ROTATION: usize = 8192;

/// Scan stream format, from the descriptor's answer type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// 0x81: standard 5-byte nodes.
    Standard,
    /// 0x85 or 0x86 capsules.
    Capsule(CapsuleKind),
}

impl Format {
    /// The format for a scan answer type.
    pub fn from_answer(answer: u8) -> Result<Format, ProtocolError> {
        match answer {
            ans::MEASUREMENT => Ok(Format::Standard),
            ans::MEASUREMENT_DENSE_CAPSULED => Ok(Format::Capsule(CapsuleKind::Dense)),
            ans::MEASUREMENT_ULTRA_DENSE_CAPSULED => Ok(Format::Capsule(CapsuleKind::UltraDense)),
            other => Err(ProtocolError::UnsupportedScanAnswer(other)),
        }
    }

    /// Bytes per framed unit.
    pub fn unit_len(self) -> usize {
        match self {
            Format::Standard => STANDARD_NODE_LEN,
            Format::Capsule(k) => k.byte_len(),
        }
    }
}

/// Resynchronisation policy (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Resync {
    /// Exactly what Slamtec's SDK does.
    Sdk,
    /// Backtracking and angle-checked adjacency (default).
    #[default]
    Robust,
}

/// Counters of what the decoder saw; useful to report link quality.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Bytes fed.
    pub bytes: u64,
    /// Capsules (or standard nodes) that passed their checks.
    pub units_ok: u64,
    /// Capsules that failed their checksum.
    pub checksum_errors: u64,
    /// Bytes skipped while looking for sync.
    pub bytes_skipped: u64,
    /// Cached capsules dropped: start flag, implausible angle span or framing error.
    pub capsules_dropped: u64,
    /// Capsules with the start (restart) flag.
    pub restarts: u64,
    /// Standard nodes dropped by validation.
    pub nodes_rejected: u64,
    /// Nodes emitted.
    pub nodes: u64,
    /// Rotations completed.
    pub rotations: u64,
    /// Completed rotations overwritten before [`StreamDecoder::take_rotation`] was called.
    pub rotations_overwritten: u64,
}

/// Result of one [`StreamDecoder::feed`] call.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fed {
    /// Input bytes consumed (feed stops right after a rotation completes).
    pub consumed: usize,
    /// A complete rotation is ready: read it with [`StreamDecoder::rotation`].
    pub rotation_ready: bool,
}

/// Assembles nodes into rotations the way the SDK's `ScanDataHolder` does: a rotation starts at
/// a node with the sync flag (nodes before the first one are dropped, no partial rotation), a
/// start flag rewinds the rotation being built.
#[derive(Debug, Clone)]
struct Assembler {
    building: Vec<Node>,
    ready: Vec<Node>,
    has_ready: bool,
}

impl Assembler {
    fn new() -> Self {
        Assembler {
            building: Vec::with_capacity(MAX_NODES_PER_ROTATION),
            ready: Vec::with_capacity(MAX_NODES_PER_ROTATION),
            has_ready: false,
        }
    }

    /// Pushes a node; true when it completed a rotation.
    fn push(&mut self, n: Node, stats: &mut Stats) -> bool {
        let mut completed = false;
        if n.is_sync() {
            if !self.building.is_empty() {
                if self.has_ready {
                    stats.rotations_overwritten += 1;
                }
                std::mem::swap(&mut self.building, &mut self.ready);
                self.building.clear();
                self.has_ready = true;
                stats.rotations += 1;
                completed = true;
            }
        } else if self.building.is_empty() {
            return false;
        }
        if self.building.len() >= MAX_NODES_PER_ROTATION {
            if let Some(last) = self.building.last_mut() {
                *last = n;
            }
        } else {
            self.building.push(n);
        }
        completed
    }

    fn rewind(&mut self) {
        self.building.clear();
    }
}

/// The stream decoder (see the module doc).
#[derive(Debug, Clone)]
pub struct StreamDecoder {
    format: Format,
    resync: Resync,
    sample_duration_us: u32,
    buf: [u8; MAX_CAPSULE_LEN],
    len: usize,
    prev: [u8; MAX_CAPSULE_LEN],
    prev_ready: bool,
    /// Bytes were skipped since the cached capsule (garbage or a failed capsule).
    gap: bool,
    /// Span of the last accepted capsule (q8 degrees), 0 when unknown.
    last_diff_q8: i32,
    /// Consecutive spans rejected as too wide against `last_diff_q8`.
    wide_rejects: u8,
    emit: EmitState,
    asm: Assembler,
    stats: Stats,
}

impl StreamDecoder {
    /// A decoder for `format`. `sample_duration_us` is the SDK's integer sample duration of the
    /// scan mode ([`super::protocol::ScanMode::sample_duration_us`]); it sets the capsule discard
    /// threshold (0 disables it).
    pub fn new(format: Format, sample_duration_us: u32, resync: Resync) -> Self {
        StreamDecoder {
            format,
            resync,
            sample_duration_us,
            buf: [0; MAX_CAPSULE_LEN],
            len: 0,
            prev: [0; MAX_CAPSULE_LEN],
            prev_ready: false,
            gap: false,
            last_diff_q8: 0,
            wide_rejects: 0,
            emit: EmitState::default(),
            asm: Assembler::new(),
            stats: Stats::default(),
        }
    }

    /// The stream format.
    pub fn format(&self) -> Format {
        self.format
    }

    /// Counters so far.
    pub fn stats(&self) -> Stats {
        self.stats
    }

    /// The last completed rotation (nodes in arrival order, first one flagged sync), whether or
    /// not it was taken; empty before the first one. Valid until the next rotation completes.
    pub fn rotation(&self) -> &[Node] {
        &self.asm.ready
    }

    /// Marks the ready rotation as taken and returns it.
    pub fn take_rotation(&mut self) -> Option<&[Node]> {
        if self.asm.has_ready {
            self.asm.has_ready = false;
            Some(&self.asm.ready)
        } else {
            None
        }
    }

    /// Feeds bytes. Stops right after the byte that completed a rotation so that no rotation is
    /// overwritten within one call; call again with the rest.
    pub fn feed(&mut self, input: &[u8]) -> Fed {
        let mut i = 0;
        while i < input.len() {
            let b = input[i];
            i += 1;
            self.stats.bytes += 1;
            let done = match self.format {
                Format::Standard => self.byte_standard(b),
                Format::Capsule(kind) => self.byte_capsule(kind, b),
            };
            if done {
                return Fed {
                    consumed: i,
                    rotation_ready: true,
                };
            }
        }
        Fed {
            consumed: input.len(),
            rotation_ready: false,
        }
    }

    fn byte_standard(&mut self, b: u8) -> bool {
        match self.len {
            0 if !node::standard_byte0_ok(b) => {
                self.stats.bytes_skipped += 1;
                return false;
            }
            1 if !node::standard_byte1_ok(b) => {
                self.stats.bytes_skipped += 1;
                self.len = 0;
                // Robust: this byte may itself start the next node.
                if self.resync == Resync::Robust && node::standard_byte0_ok(b) {
                    self.buf[0] = b;
                    self.len = 1;
                } else {
                    self.stats.bytes_skipped += 1;
                }
                return false;
            }
            _ => {}
        }
        self.buf[self.len] = b;
        self.len += 1;
        if self.len < STANDARD_NODE_LEN {
            return false;
        }
        self.len = 0;
        let raw: [u8; STANDARD_NODE_LEN] = [
            self.buf[0],
            self.buf[1],
            self.buf[2],
            self.buf[3],
            self.buf[4],
        ];
        let n = node::decode_standard(&raw);
        if self.resync == Resync::Robust && u16::from_le_bytes([raw[1], raw[2]]) >> 1 >= 360 * 64 {
            self.stats.nodes_rejected += 1;
            return false;
        }
        self.stats.units_ok += 1;
        self.stats.nodes += 1;
        self.asm.push(n, &mut self.stats)
    }

    fn byte_capsule(&mut self, kind: CapsuleKind, b: u8) -> bool {
        match self.len {
            0 if b >> 4 != 0xA => {
                self.stats.bytes_skipped += 1;
                self.framing_error();
                return false;
            }
            1 if b >> 4 != 0x5 => {
                self.framing_error();
                if self.resync == Resync::Robust && b >> 4 == 0xA {
                    self.stats.bytes_skipped += 1;
                    self.buf[0] = b;
                    self.len = 1;
                } else {
                    self.stats.bytes_skipped += 2;
                    self.len = 0;
                }
                return false;
            }
            _ => {}
        }
        self.buf[self.len] = b;
        self.len += 1;
        let cap_len = kind.byte_len();
        if self.len < cap_len {
            return false;
        }
        self.len = 0;
        if capsule::received_checksum(&self.buf) != capsule::computed_checksum(&self.buf[..cap_len])
        {
            self.stats.checksum_errors += 1;
            self.gap = true;
            match self.resync {
                Resync::Sdk => {
                    self.stats.bytes_skipped += cap_len as u64;
                    self.drop_prev();
                }
                Resync::Robust => self.backtrack(cap_len),
            }
            return false;
        }
        self.stats.units_ok += 1;
        self.on_capsule(kind)
    }

    /// Robust resync after a failed checksum: keep the bytes from the next `Ax 5x` pair inside
    /// the rejected capsule (they may start a good one) and continue from there.
    fn backtrack(&mut self, cap_len: usize) {
        let start = (1..cap_len)
            .find(|&j| self.buf[j] >> 4 == 0xA && (j + 1 == cap_len || self.buf[j + 1] >> 4 == 0x5))
            .unwrap_or(cap_len);
        self.stats.bytes_skipped += start as u64;
        self.buf.copy_within(start..cap_len, 0);
        self.len = cap_len - start;
    }

    fn framing_error(&mut self) {
        self.gap = true;
        if self.resync == Resync::Sdk {
            self.drop_prev();
        }
    }

    fn drop_prev(&mut self) {
        if self.prev_ready {
            self.stats.capsules_dropped += 1;
        }
        self.prev_ready = false;
    }

    /// A capsule passed its checksum: emit the cached one against it, then cache it.
    fn on_capsule(&mut self, kind: CapsuleKind) -> bool {
        let cap_len = kind.byte_len();
        let word = capsule::start_word(kind, &self.buf);
        if word & START_FLAG != 0 {
            self.stats.restarts += 1;
            self.drop_prev();
            self.last_diff_q8 = 0;
            self.wide_rejects = 0;
            self.asm.rewind();
        }
        let mut completed = false;
        if self.prev_ready {
            let diff = capsule::diff_q8(capsule::start_word(kind, &self.prev), word);
            let robust = self.resync == Resync::Robust;
            let too_far = diff > capsule::max_diff_q8(kind, self.sample_duration_us)
                // A span well above the previous one: a capsule went missing in between.
                || (robust && self.last_diff_q8 > 0 && diff > self.last_diff_q8 + self.last_diff_q8 / 2)
                // Bytes were lost and there is no previous span to check against.
                || (robust && self.gap && self.last_diff_q8 == 0);
            // The reference span follows accepted capsules only, so two losses in a row cannot
            // raise it; four wide spans in a row mean the rate really changed: adopt it.
            if too_far && self.wide_rejects < 3 {
                self.wide_rejects += 1;
            } else {
                self.last_diff_q8 = diff;
                self.wide_rejects = 0;
            }
            if too_far {
                self.stats.capsules_dropped += 1;
            } else {
                let asm = &mut self.asm;
                let stats = &mut self.stats;
                capsule::interpolate(kind, &self.prev[..cap_len], diff, &mut self.emit, |n| {
                    stats.nodes += 1;
                    completed |= asm.push(n, stats);
                });
            }
        }
        self.prev[..cap_len].copy_from_slice(&self.buf[..cap_len]);
        self.prev_ready = true;
        self.gap = false;
        completed
    }
}

#[cfg(test)]
mod tests {
    use super::super::encode;
    use super::*;

    fn dense_stream(turns: usize, per_turn: usize) -> Vec<u8> {
        let mut out = Vec::new();
        let step_q6 = 360 * 64 / per_turn as u32;
        for k in 0..turns * per_turn {
            let q6 = (k as u32 * step_q6) % (360 * 64);
            let d = [1500u16; 40];
            encode::dense_capsule(q6 as u16, k == 0, &d, &mut out);
        }
        out
    }

    fn rotations(dec: &mut StreamDecoder, mut bytes: &[u8]) -> Vec<Vec<Node>> {
        let mut out = Vec::new();
        while !bytes.is_empty() {
            let f = dec.feed(bytes);
            bytes = &bytes[f.consumed..];
            if f.rotation_ready {
                out.push(dec.take_rotation().unwrap().to_vec());
            }
        }
        out
    }

    #[test]
    fn clean_dense_stream_gives_full_rotations_with_both_policies() {
        let bytes = dense_stream(4, 80);
        for policy in [Resync::Sdk, Resync::Robust] {
            let mut dec = StreamDecoder::new(Format::Capsule(CapsuleKind::Dense), 31, policy);
            let rots = rotations(&mut dec, &bytes);
            // The first rotation begins at the first 0° crossing after the first capsule, so
            // 4 turns give 3 complete rotations of 80 × 40 nodes.
            assert_eq!(rots.len(), 3, "{policy:?}");
            for r in &rots {
                assert_eq!(r.len(), 3200);
                assert!(r[0].is_sync());
                assert!(r[1..].iter().all(|n| !n.is_sync()));
            }
        }
    }

    #[test]
    fn robust_keeps_the_capsule_before_garbage_and_the_sdk_does_not() {
        let mut bytes = dense_stream(3, 80);
        // Garbage (no 0xA_ nibble) between capsule 100 and 101.
        let at = 100 * 84;
        bytes.splice(at..at, [0x11, 0x22, 0x33]);
        let mut sdk = StreamDecoder::new(Format::Capsule(CapsuleKind::Dense), 31, Resync::Sdk);
        let mut rob = StreamDecoder::new(Format::Capsule(CapsuleKind::Dense), 31, Resync::Robust);
        let rs = rotations(&mut sdk, &bytes);
        let rr = rotations(&mut rob, &bytes);
        assert_eq!(rr[1].len(), 3200, "robust loses nothing");
        assert_eq!(
            rs[1].len(),
            3200 - 40,
            "the SDK loses the capsule before the garbage"
        );
        assert_eq!(sdk.stats().bytes_skipped, 3);
        assert_eq!(rob.stats().bytes_skipped, 3);
    }

    #[test]
    fn robust_backtracks_into_a_truncated_capsule() {
        let mut bytes = dense_stream(3, 80);
        // Capsule 100 loses its last 30 bytes: the SDK loses it, and (framing lost) the next.
        let at = 101 * 84 - 30;
        bytes.drain(at..at + 30);
        let mut sdk = StreamDecoder::new(Format::Capsule(CapsuleKind::Dense), 31, Resync::Sdk);
        let mut rob = StreamDecoder::new(Format::Capsule(CapsuleKind::Dense), 31, Resync::Robust);
        let rs = rotations(&mut sdk, &bytes);
        let rr = rotations(&mut rob, &bytes);
        // Robust: capsule 100 is gone, capsule 99 spans a double gap and is dropped by the angle
        // check, capsule 101 is found by backtracking: 2 capsules lost.
        assert_eq!(rr[1].len(), 3200 - 80);
        assert!(
            rs[1].len() < rr[1].len(),
            "sdk {} robust {}",
            rs[1].len(),
            rr[1].len()
        );
        // No node lies in a stretched capsule: consecutive angles stay close.
        for w in rr[1].windows(2) {
            let d = w[1].angle_deg() - w[0].angle_deg();
            assert!(d.abs() < 10.0 || d < -350.0, "angle step {d}");
        }
    }

    #[test]
    fn start_flag_rewinds_the_rotation_being_built() {
        let mut bytes = Vec::new();
        for k in 0..240usize {
            let q6 = (k as u32 * 288) % (360 * 64);
            // Restart flag on capsule 120 (mid-turn).
            encode::dense_capsule(q6 as u16, k == 0 || k == 120, &[800; 40], &mut bytes);
        }
        let mut dec = StreamDecoder::new(Format::Capsule(CapsuleKind::Dense), 31, Resync::Robust);
        let rots = rotations(&mut dec, &bytes);
        assert_eq!(dec.stats().restarts, 2);
        // Turn 1 completes at capsule 80 → rotation; turn 2 is rewound at 120 and the next
        // rotation begins only at the 0° crossing at capsule 160, completing at 240 is not reached.
        assert_eq!(rots.len(), 1);
        assert_eq!(rots[0].len(), 3200);
    }

    #[test]
    fn standard_nodes_resync_and_validate() {
        let mut bytes = Vec::new();
        for k in 0..720u32 {
            encode::standard_node(k % 360 == 0, 40, (k % 360) * 64, 2000 * 4, &mut bytes);
        }
        bytes.splice(1000..1000, [0xFF, 0x00]);
        let mut dec = StreamDecoder::new(Format::Standard, 0, Resync::Robust);
        let rots = rotations(&mut dec, &bytes);
        assert_eq!(rots.len(), 1);
        assert!(rots[0].len() >= 355, "{}", rots[0].len());
    }

    #[test]
    fn memory_stays_bounded_without_zero_crossings() {
        // Capsules that never cross 0° after the first turn: the rotation cap holds.
        let mut bytes = Vec::new();
        for k in 0..400usize {
            let q6 = 10 * 64 + ((k % 2) as u32) * 64; // alternates 10°, 11°
            encode::dense_capsule(q6 as u16, false, &[100; 40], &mut bytes);
        }
        let mut dec = StreamDecoder::new(Format::Capsule(CapsuleKind::Dense), 31, Resync::Sdk);
        let _ = rotations(&mut dec, &bytes);
        assert!(dec.asm.building.capacity() <= MAX_NODES_PER_ROTATION);
        assert!(dec.asm.building.len() <= MAX_NODES_PER_ROTATION);
    }
}
