//! LCM event logs: a writer through liblcm's `lcm_eventlog_*` API (byte-compatible with
//! `lcm-logger`), and a pure-Rust streaming reader for replay that reports a truncated or corrupt
//! tail as a typed error after the good events.
//!
//! Format (liblcm `eventlog.c`), no file header, records back to back, all big-endian:
//! sync word `0xEDA1DA01` (u32), event number (i64), timestamp µs (i64), channel length (i32,
//! 0 < len < 1000), data length (i32), channel bytes (no NUL), data bytes.

use super::ffi;
use std::ffi::{CString, c_void};
use std::io::Read;
use std::path::Path;
use std::ptr::NonNull;

/// The sync word that starts every record.
pub const SYNC_WORD: u32 = 0xEDA1_DA01;

/// Longest channel liblcm's reader accepts (exclusive).
const MAX_LOG_CHANNEL: i32 = 1000;

/// One logged message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Event {
    /// The writer's running count.
    pub event_number: i64,
    /// µs since the epoch (receive time for lcm-logger).
    pub timestamp_us: i64,
    /// Channel name.
    pub channel: String,
    /// Raw message bytes (fingerprint first).
    pub data: Vec<u8>,
}

/// Errors reading or writing a log.
#[derive(Debug, thiserror::Error)]
pub enum EventLogError {
    /// An I/O error.
    #[error("event log I/O: {0}")]
    Io(#[from] std::io::Error),
    /// `lcm_eventlog_create` failed.
    #[error("cannot open event log {path} for writing")]
    Create {
        /// The path.
        path: String,
    },
    /// `lcm_eventlog_write_event` failed.
    #[error("writing event {event_number} failed")]
    Write {
        /// The event.
        event_number: i64,
    },
    /// A channel name is not acceptable in a log.
    #[error("channel {channel:?} cannot be logged (empty, NUL, or ≥ 1000 bytes)")]
    Channel {
        /// The channel.
        channel: String,
    },
    /// The log ends inside a record.
    #[error("log truncated at offset {offset}: record needs {needed} more bytes, {got} present")]
    Truncated {
        /// Offset of the record's first byte.
        offset: u64,
        /// Bytes the record still needed.
        needed: u64,
        /// Bytes that were there.
        got: u64,
    },
    /// A record does not start with the sync word.
    #[error("corrupt log at offset {offset}: expected sync word 0xeda1da01, found {found:#010x}")]
    BadSync {
        /// Offset of the bad record.
        offset: u64,
        /// The four bytes found.
        found: u32,
    },
    /// A record header has impossible lengths.
    #[error("corrupt log at offset {offset}: channel length {channel_len}, data length {data_len}")]
    BadLengths {
        /// Offset of the record.
        offset: u64,
        /// Channel length found.
        channel_len: i32,
        /// Data length found.
        data_len: i32,
    },
    /// A channel name is not UTF-8.
    #[error("corrupt log at offset {offset}: channel is not UTF-8")]
    ChannelUtf8 {
        /// Offset of the record.
        offset: u64,
    },
}

/// Writes an event log through liblcm's eventlog API.
pub struct EventLogWriter {
    raw: NonNull<ffi::lcm_eventlog_t>,
}

impl std::fmt::Debug for EventLogWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EventLogWriter").finish_non_exhaustive()
    }
}

impl EventLogWriter {
    /// Creates (truncates) `path`.
    pub fn create(path: &Path) -> Result<Self, EventLogError> {
        let shown = path.display().to_string();
        let c = CString::new(path.as_os_str().as_encoded_bytes()).map_err(|_| {
            EventLogError::Create {
                path: shown.clone(),
            }
        })?;
        // SAFETY: both strings are valid and NUL-terminated for the call.
        let raw = unsafe { ffi::lcm_eventlog_create(c.as_ptr(), c"w".as_ptr()) };
        let raw = NonNull::new(raw).ok_or(EventLogError::Create { path: shown })?;
        Ok(Self { raw })
    }

    /// Appends one event; liblcm numbers events itself (from 0).
    pub fn write(
        &mut self,
        timestamp_us: i64,
        channel: &str,
        data: &[u8],
    ) -> Result<(), EventLogError> {
        let bad = || EventLogError::Channel {
            channel: channel.to_string(),
        };
        if channel.is_empty() || channel.len() >= MAX_LOG_CHANNEL as usize {
            return Err(bad());
        }
        let c = CString::new(channel).map_err(|_| bad())?;
        let datalen =
            i32::try_from(data.len()).map_err(|_| EventLogError::Write { event_number: -1 })?;
        let mut ev = ffi::lcm_eventlog_event_t {
            eventnum: 0,
            timestamp: timestamp_us,
            channellen: channel.len() as i32,
            datalen,
            channel: c.as_ptr() as *mut _,
            data: data.as_ptr() as *mut c_void,
        };
        // SAFETY: `raw` is a live log opened for writing; `ev` points to valid channel and data
        // buffers of the stated lengths for the call (liblcm only reads them).
        let rc = unsafe { ffi::lcm_eventlog_write_event(self.raw.as_ptr(), &mut ev) };
        if rc != 0 {
            return Err(EventLogError::Write {
                event_number: ev.eventnum,
            });
        }
        Ok(())
    }
}

impl Drop for EventLogWriter {
    fn drop(&mut self) {
        // SAFETY: `raw` is live and destroyed once; this flushes and closes the file.
        unsafe { ffi::lcm_eventlog_destroy(self.raw.as_ptr()) };
    }
}

/// A pure-Rust streaming reader of LCM event logs. Yields every good event, then (if the log
/// does not end cleanly at a record boundary) one error describing the tail, then `None`.
#[derive(Debug)]
pub struct EventLogReader<R> {
    inner: R,
    offset: u64,
    done: bool,
}

impl EventLogReader<std::io::BufReader<std::fs::File>> {
    /// Opens a log file.
    pub fn open(path: &Path) -> Result<Self, EventLogError> {
        Ok(Self::new(std::io::BufReader::new(std::fs::File::open(
            path,
        )?)))
    }
}

/// Reads up to `buf.len()` bytes, returning how many were read before EOF.
fn read_full<R: Read>(r: &mut R, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

impl<R: Read> EventLogReader<R> {
    /// Reads from any byte source.
    pub fn new(inner: R) -> Self {
        Self {
            inner,
            offset: 0,
            done: false,
        }
    }

    fn next_event(&mut self) -> Result<Option<Event>, EventLogError> {
        let start = self.offset;
        let mut hdr = [0u8; 28];
        let got = read_full(&mut self.inner, &mut hdr)?;
        if got == 0 {
            return Ok(None);
        }
        if got < 4 || u32::from_be_bytes([hdr[0], hdr[1], hdr[2], hdr[3]]) != SYNC_WORD {
            if got < 4 {
                return Err(EventLogError::Truncated {
                    offset: start,
                    needed: 28,
                    got: got as u64,
                });
            }
            return Err(EventLogError::BadSync {
                offset: start,
                found: u32::from_be_bytes([hdr[0], hdr[1], hdr[2], hdr[3]]),
            });
        }
        if got < hdr.len() {
            return Err(EventLogError::Truncated {
                offset: start,
                needed: 28,
                got: got as u64,
            });
        }
        let be64 = |b: &[u8]| i64::from_be_bytes(b.try_into().unwrap_or([0; 8]));
        let be32 = |b: &[u8]| i32::from_be_bytes(b.try_into().unwrap_or([0; 4]));
        let event_number = be64(&hdr[4..12]);
        let timestamp_us = be64(&hdr[12..20]);
        let channel_len = be32(&hdr[20..24]);
        let data_len = be32(&hdr[24..28]);
        if channel_len <= 0 || channel_len >= MAX_LOG_CHANNEL || data_len < 0 {
            return Err(EventLogError::BadLengths {
                offset: start,
                channel_len,
                data_len,
            });
        }
        let body_len = channel_len as u64 + data_len as u64;
        // `take` + `read_to_end` grows the buffer only as bytes arrive, so a corrupt huge
        // length on a short file costs no more memory than the file holds.
        let mut body = Vec::new();
        let got = (&mut self.inner).take(body_len).read_to_end(&mut body)? as u64;
        if got < body_len {
            return Err(EventLogError::Truncated {
                offset: start,
                needed: 28 + body_len,
                got: 28 + got,
            });
        }
        self.offset += 28 + body_len;
        let data = body.split_off(channel_len as usize);
        let channel =
            String::from_utf8(body).map_err(|_| EventLogError::ChannelUtf8 { offset: start })?;
        Ok(Some(Event {
            event_number,
            timestamp_us,
            channel,
            data,
        }))
    }
}

impl<R: Read> Iterator for EventLogReader<R> {
    type Item = Result<Event, EventLogError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        match self.next_event() {
            Ok(Some(e)) => Some(Ok(e)),
            Ok(None) => {
                self.done = true;
                None
            }
            Err(e) => {
                self.done = true;
                Some(Err(e))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lcm::transport::{Handled, Lcm};
    use std::cell::RefCell;
    use std::rc::Rc;
    use std::time::Duration;

    fn tmp(name: &str) -> std::path::PathBuf {
        let d =
            std::env::temp_dir().join(format!("agrinav-eventlog-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d.join("log.lcm")
    }

    #[test]
    fn liblcm_writer_and_rust_reader_agree() {
        let p = tmp("rw");
        {
            let mut w = EventLogWriter::create(&p).unwrap();
            w.write(1_000, "RAW", &[4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15])
                .unwrap();
            w.write(2_000, "LIDAR", &[]).unwrap();
            assert!(w.write(3_000, "", &[1]).is_err());
        }
        let bytes = std::fs::read(&p).unwrap();
        // Header of the first record, byte for byte (lcm.md §12).
        assert_eq!(&bytes[..4], &[0xed, 0xa1, 0xda, 0x01]);
        assert_eq!(&bytes[20..31], &[0, 0, 0, 3, 0, 0, 0, 12, b'R', b'A', b'W']);
        let evs: Vec<Event> = EventLogReader::open(&p)
            .unwrap()
            .map(Result::unwrap)
            .collect();
        assert_eq!(evs.len(), 2);
        assert_eq!(
            (
                evs[0].event_number,
                evs[0].timestamp_us,
                evs[0].channel.as_str()
            ),
            (0, 1_000, "RAW")
        );
        assert_eq!(evs[0].data, (4..16).collect::<Vec<u8>>());
        assert_eq!(
            (
                evs[1].event_number,
                evs[1].channel.as_str(),
                evs[1].data.len()
            ),
            (1, "LIDAR", 0)
        );
    }

    #[test]
    fn truncated_and_corrupt_tails_are_reported_after_good_events() {
        let p = tmp("tail");
        {
            let mut w = EventLogWriter::create(&p).unwrap();
            w.write(1, "A", &[1; 10]).unwrap();
            w.write(2, "B", &[2; 10]).unwrap();
        }
        let good = std::fs::read(&p).unwrap();
        let rec = good.len() / 2;
        for cut in [rec + 1, rec + 10, rec + 27, rec + 28, good.len() - 1] {
            let items: Vec<_> = EventLogReader::new(&good[..cut]).collect();
            assert_eq!(items.len(), 2, "cut {cut}");
            assert!(items[0].is_ok());
            assert!(
                matches!(items[1], Err(EventLogError::Truncated { offset, .. }) if offset == rec as u64),
                "cut {cut}: {:?}",
                items[1]
            );
        }
        let mut bad = good.clone();
        bad[rec] = 0;
        let items: Vec<_> = EventLogReader::new(&bad[..]).collect();
        assert!(matches!(items[1], Err(EventLogError::BadSync { .. })));
        let mut bad = good.clone();
        bad[rec + 24..rec + 28].copy_from_slice(&i32::MAX.to_be_bytes());
        let items: Vec<_> = EventLogReader::new(&bad[..]).collect();
        assert!(matches!(items[1], Err(EventLogError::Truncated { .. })));
        let mut bad = good;
        bad[rec + 20..rec + 24].copy_from_slice(&0i32.to_be_bytes());
        let items: Vec<_> = EventLogReader::new(&bad[..]).collect();
        assert!(matches!(
            items[1],
            Err(EventLogError::BadLengths { channel_len: 0, .. })
        ));
    }

    #[test]
    fn file_provider_writes_logs_we_read_and_replays_logs_we_write() {
        // Write through the file:// provider.
        let p = tmp("provider");
        {
            let lcm = Lcm::new(&format!("file://{}?mode=w", p.display())).unwrap();
            lcm.publish("ONE", &[1, 2]).unwrap();
            lcm.publish("TWO", &[3]).unwrap();
        }
        let evs: Vec<Event> = EventLogReader::open(&p)
            .unwrap()
            .map(Result::unwrap)
            .collect();
        let chans: Vec<_> = evs
            .iter()
            .map(|e| (e.channel.as_str(), e.data.clone()))
            .collect();
        assert_eq!(chans, vec![("ONE", vec![1, 2]), ("TWO", vec![3])]);
        // Replay a log written by EventLogWriter through the file:// reader.
        let q = tmp("replay");
        {
            let mut w = EventLogWriter::create(&q).unwrap();
            for i in 0..5u8 {
                w.write(i64::from(i) * 1000, "R", &[i]).unwrap();
            }
        }
        let mut lcm = Lcm::new(&format!("file://{}?speed=0", q.display())).unwrap();
        let got = Rc::new(RefCell::new(Vec::new()));
        let g = got.clone();
        lcm.subscribe("R", move |m| g.borrow_mut().push(m.data[0]))
            .unwrap();
        let mut end = false;
        for _ in 0..100 {
            if lcm.handle_timeout(Duration::from_millis(200)).unwrap() == Handled::EndOfLog {
                end = true;
                break;
            }
        }
        assert!(end);
        assert_eq!(*got.borrow(), vec![0, 1, 2, 3, 4]);
    }
}
