//! A small reader of ROS 1 bag files (format 2.0, <http://wiki.ros.org/Bags/Format/2.0>), for
//! replaying a user's existing recordings.
//!
//! Why not the `rosbag` crate (0.6.3): it slices its memory map with the header's `index_pos`
//! (`data[start..index_pos]`), which panics on a truncated file (index beyond the end) and on
//! the bag a crashed `rosbag record` leaves (`index_pos` still 0); agrinav must replay the
//! readable prefix of exactly those files. This reader walks the records in file order and
//! never uses the index, so a bag whose writer died, or a cut-off copy, reads up to the last
//! complete message, and what stopped it is reported as a [`BagError`].
//!
//! Record layout: `u32 header_len`, header (fields `u32 len` + `name=value`), `u32 data_len`,
//! data, all little-endian. Ops: 0x03 bag header, 0x05 chunk (its data holds connection and
//! message records; compression `none` is read, `bz2`/`lz4` are reported as unsupported),
//! 0x07 connection, 0x02 message data, 0x04 index data and 0x06 chunk info (skipped).

use std::collections::BTreeMap;
use thiserror::Error;

/// The first line of every bag 2.0 file.
pub const MAGIC: &[u8] = b"#ROSBAG V2.0\n";

const OP_MSG_DATA: u8 = 0x02;
const OP_BAG_HEADER: u8 = 0x03;
const OP_INDEX_DATA: u8 = 0x04;
const OP_CHUNK: u8 = 0x05;
const OP_CHUNK_INFO: u8 = 0x06;
const OP_CONNECTION: u8 = 0x07;

/// Why a bag could not be read (to its end).
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum BagError {
    /// The file does not start with `#ROSBAG V2.0`.
    #[error("not a ROS bag 2.0 file (no `#ROSBAG V2.0` line)")]
    NotABag,
    /// The file ends inside a record.
    #[error("bag truncated at byte {offset}: the record there needs {needed} bytes, {got} present")]
    Truncated {
        /// Offset of the incomplete record.
        offset: usize,
        /// Bytes the record needs.
        needed: usize,
        /// Bytes present.
        got: usize,
    },
    /// A record is malformed.
    #[error("corrupt bag at byte {offset}: {reason}")]
    Corrupt {
        /// Offset of the record.
        offset: usize,
        /// What is wrong.
        reason: String,
    },
    /// The bag header points at no index: its writer never closed it (crashed or still
    /// recording); every complete record was read.
    #[error("bag was not closed (no index): read up to byte {len}")]
    Unclosed {
        /// File length.
        len: usize,
    },
    /// The bag header says the file is longer than it is.
    #[error("bag truncated: its index starts at byte {index_pos} but the file has {len} bytes")]
    Short {
        /// Where the index should start.
        index_pos: u64,
        /// File length.
        len: usize,
    },
    /// A chunk is compressed with an algorithm this reader does not have.
    #[error("chunk at byte {offset} is compressed with `{compression}` (only `none` is read)")]
    Compression {
        /// Offset of the chunk.
        offset: usize,
        /// The chunk's `compression` field.
        compression: String,
    },
}

/// A connection: a topic and its message type.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagConnection {
    /// Topic.
    pub topic: String,
    /// Message type, e.g. `sensor_msgs/LaserScan`.
    pub msg_type: String,
}

/// One message, borrowing its serialised bytes from the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BagMessage<'a> {
    /// Connection id (a key of [`Bag::connections`]).
    pub conn: u32,
    /// Record time (ns since the epoch).
    pub time_ns: u64,
    /// ROS 1 serialisation of the message.
    pub data: &'a [u8],
}

/// What could be read of a bag.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Bag<'a> {
    /// Connections by id.
    pub connections: BTreeMap<u32, BagConnection>,
    /// Messages ordered by time (file order among equal times).
    pub messages: Vec<BagMessage<'a>>,
    /// Why reading stopped before the end, if it did.
    pub damage: Option<BagError>,
    /// `index_pos` of the bag header record, once read.
    index_pos: Option<u64>,
}

struct Record<'a> {
    header: &'a [u8],
    data: &'a [u8],
}

/// Outcome of reading one record at an offset.
enum Next<'a> {
    Complete(Record<'a>, usize),
    /// Header complete, data cut short (what there is of it is given).
    ShortData(Record<'a>, BagError),
    Broken(BagError),
}

fn u32_at(b: &[u8], pos: usize) -> Option<u32> {
    let s = b.get(pos..pos.checked_add(4)?)?;
    Some(u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
}

fn read_record(b: &[u8], pos: usize, base: usize) -> Next<'_> {
    let truncated = |needed: usize| BagError::Truncated {
        offset: base + pos,
        needed,
        got: b.len() - pos,
    };
    let Some(hlen) = u32_at(b, pos) else {
        return Next::Broken(truncated(8));
    };
    let hstart = pos + 4;
    let hend = hstart.saturating_add(hlen as usize);
    let Some(header) = b.get(hstart..hend) else {
        return Next::Broken(truncated(8usize.saturating_add(hlen as usize)));
    };
    let Some(dlen) = u32_at(b, hend) else {
        return Next::Broken(truncated(8 + hlen as usize));
    };
    let dstart = hend + 4;
    let dend = dstart.saturating_add(dlen as usize);
    match b.get(dstart..dend) {
        Some(data) => Next::Complete(Record { header, data }, dend),
        None => Next::ShortData(
            Record {
                header,
                data: &b[dstart..],
            },
            truncated(8 + hlen as usize + dlen as usize),
        ),
    }
}

/// The value of header field `name`, if present.
fn field<'a>(header: &'a [u8], name: &str) -> Option<&'a [u8]> {
    let mut pos = 0;
    while pos < header.len() {
        let len = u32_at(header, pos)? as usize;
        let f = header.get(pos + 4..(pos + 4).checked_add(len)?)?;
        pos += 4 + len;
        let eq = f.iter().position(|&c| c == b'=')?;
        if &f[..eq] == name.as_bytes() {
            return Some(&f[eq + 1..]);
        }
    }
    None
}

fn text(v: Option<&[u8]>) -> String {
    String::from_utf8_lossy(v.unwrap_or_default()).into_owned()
}

fn corrupt(offset: usize, reason: &str) -> BagError {
    BagError::Corrupt {
        offset,
        reason: reason.to_owned(),
    }
}

/// Reads connection and message records from `b` (the file, or a chunk's data starting at file
/// offset `base`) until its end or the first damage.
fn read_records<'a>(bag: &mut Bag<'a>, b: &'a [u8], mut pos: usize, base: usize) {
    while pos < b.len() && bag.damage.is_none() {
        let offset = base + pos;
        let (rec, next) = match read_record(b, pos, base) {
            Next::Complete(r, next) => (r, Some(next)),
            Next::ShortData(r, e) => {
                // An uncompressed chunk cut short still holds complete messages: read them.
                let op = field(r.header, "op").and_then(|v| v.first().copied());
                let none = field(r.header, "compression") == Some(b"none".as_slice());
                if op == Some(OP_CHUNK) && none {
                    read_records(bag, r.data, 0, base + b.len() - r.data.len());
                }
                if bag.damage.is_none() {
                    bag.damage = Some(e);
                }
                return;
            }
            Next::Broken(e) => {
                bag.damage = Some(e);
                return;
            }
        };
        let Some(op) = field(rec.header, "op").and_then(|v| v.first().copied()) else {
            bag.damage = Some(corrupt(offset, "record header has no `op` field"));
            return;
        };
        match op {
            OP_CHUNK => match field(rec.header, "compression") {
                Some(b"none") => {
                    let data_at = base + next.unwrap_or(b.len()) - rec.data.len();
                    read_records(bag, rec.data, 0, data_at)
                }
                other => {
                    bag.damage = Some(BagError::Compression {
                        offset,
                        compression: text(other),
                    })
                }
            },
            OP_CONNECTION => {
                let Some(conn) = field(rec.header, "conn").and_then(|v| u32_at(v, 0)) else {
                    bag.damage = Some(corrupt(offset, "connection record without `conn`"));
                    return;
                };
                bag.connections
                    .entry(conn)
                    .or_insert_with(|| BagConnection {
                        topic: text(field(rec.header, "topic")),
                        msg_type: text(field(rec.data, "type")),
                    });
            }
            OP_MSG_DATA => {
                let conn = field(rec.header, "conn").and_then(|v| u32_at(v, 0));
                let time =
                    field(rec.header, "time").and_then(|v| Some((u32_at(v, 0)?, u32_at(v, 4)?)));
                let (Some(conn), Some((secs, nsecs))) = (conn, time) else {
                    bag.damage = Some(corrupt(offset, "message record without `conn` or `time`"));
                    return;
                };
                bag.messages.push(BagMessage {
                    conn,
                    time_ns: u64::from(secs) * 1_000_000_000 + u64::from(nsecs),
                    data: rec.data,
                });
            }
            OP_BAG_HEADER => {
                bag.index_pos = field(rec.header, "index_pos")
                    .and_then(|v| v.get(..8))
                    .map(|v| u64::from_le_bytes(v.try_into().unwrap_or_default()));
            }
            OP_INDEX_DATA | OP_CHUNK_INFO => {}
            other => {
                bag.damage = Some(corrupt(offset, &format!("unknown record op {other:#04x}")));
                return;
            }
        }
        pos = next.unwrap_or(b.len());
    }
}

/// Reads a bag held in memory: every complete message up to the end of the file or the first
/// damage (reported in [`Bag::damage`]). Only a file that is not a bag at all is an error.
pub fn read_bag(bytes: &[u8]) -> Result<Bag<'_>, BagError> {
    if !bytes.starts_with(MAGIC) {
        return Err(BagError::NotABag);
    }
    let mut bag = Bag::default();
    read_records(&mut bag, bytes, MAGIC.len(), 0);
    if bag.damage.is_none() {
        let len = bytes.len();
        bag.damage = match bag.index_pos {
            None => Some(corrupt(MAGIC.len(), "no bag header record")),
            Some(0) => Some(BagError::Unclosed { len }),
            Some(p) if p > len as u64 => Some(BagError::Short { index_pos: p, len }),
            Some(_) => None,
        };
    }
    bag.messages.sort_by_key(|m| m.time_ns);
    Ok(bag)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(fields: &[(&str, &[u8])], data: &[u8]) -> Vec<u8> {
        let mut h = Vec::new();
        for (k, v) in fields {
            h.extend_from_slice(&((k.len() + 1 + v.len()) as u32).to_le_bytes());
            h.extend_from_slice(k.as_bytes());
            h.push(b'=');
            h.extend_from_slice(v);
        }
        let mut r = (h.len() as u32).to_le_bytes().to_vec();
        r.extend_from_slice(&h);
        r.extend_from_slice(&(data.len() as u32).to_le_bytes());
        r.extend_from_slice(data);
        r
    }

    fn conn_data(ty: &str) -> Vec<u8> {
        let f = format!("type={ty}");
        let mut d = (f.len() as u32).to_le_bytes().to_vec();
        d.extend_from_slice(f.as_bytes());
        d
    }

    fn msg(conn: u32, secs: u32, data: &[u8]) -> Vec<u8> {
        let mut t = secs.to_le_bytes().to_vec();
        t.extend_from_slice(&5u32.to_le_bytes());
        rec(
            &[
                ("op", &[OP_MSG_DATA]),
                ("conn", &conn.to_le_bytes()),
                ("time", &t),
            ],
            data,
        )
    }

    fn bag(compression: &str) -> Vec<u8> {
        let mut chunk = rec(
            &[
                ("op", &[OP_CONNECTION]),
                ("conn", &0u32.to_le_bytes()),
                ("topic", b"/scan"),
            ],
            &conn_data("sensor_msgs/LaserScan"),
        );
        chunk.extend(msg(0, 2, b"second"));
        chunk.extend(msg(0, 1, b"first"));
        let chunk = rec(
            &[("op", &[OP_CHUNK]), ("compression", compression.as_bytes())],
            &chunk,
        );
        let header = |index_pos: u64| {
            rec(
                &[
                    ("op", &[OP_BAG_HEADER]),
                    ("index_pos", &index_pos.to_le_bytes()),
                ],
                &[b' '; 16],
            )
        };
        let len = (MAGIC.len() + header(0).len() + chunk.len()) as u64;
        let mut b = MAGIC.to_vec();
        b.extend(header(len));
        b.extend(chunk);
        b
    }

    #[test]
    fn reads_connections_and_messages_in_time_order() {
        let b = bag("none");
        let r = read_bag(&b).unwrap();
        assert_eq!(r.damage, None);
        assert_eq!(r.connections[&0].topic, "/scan");
        assert_eq!(r.connections[&0].msg_type, "sensor_msgs/LaserScan");
        let got: Vec<_> = r.messages.iter().map(|m| (m.time_ns, m.data)).collect();
        assert_eq!(
            got,
            vec![
                (1_000_000_005, b"first".as_slice()),
                (2_000_000_005, b"second".as_slice())
            ]
        );
    }

    #[test]
    fn every_truncation_keeps_a_prefix_and_reports_damage() {
        let b = bag("none");
        for cut in MAGIC.len()..b.len() {
            let r = read_bag(&b[..cut]).unwrap();
            assert!(
                matches!(
                    r.damage,
                    Some(
                        BagError::Truncated { .. }
                            | BagError::Short { .. }
                            | BagError::Corrupt { .. }
                    )
                ),
                "{cut}: {:?}",
                r.damage
            );
            assert!(r.messages.len() <= 2);
        }
        // Cut inside the last message: the first complete one survives.
        let r = read_bag(&b[..b.len() - 2]).unwrap();
        assert_eq!(r.messages.len(), 1);
        assert_eq!(r.messages[0].data, b"second");
    }

    #[test]
    fn compressed_chunks_and_garbage_are_typed_errors() {
        let b = bag("bz2");
        let r = read_bag(&b).unwrap();
        assert!(matches!(r.damage, Some(BagError::Compression { .. })));
        assert_eq!(read_bag(b"#ROSBAG V1.2\n"), Err(BagError::NotABag));
        let mut b = MAGIC.to_vec();
        b.extend(rec(&[("op", &[0x42])], b""));
        assert!(matches!(
            read_bag(&b).unwrap().damage,
            Some(BagError::Corrupt { .. })
        ));
        // Never closed: index_pos 0.
        let mut b = bag("none");
        let at = b.windows(10).position(|w| w == b"index_pos=").unwrap() + 10;
        b[at..at + 8].fill(0);
        assert!(matches!(
            read_bag(&b).unwrap().damage,
            Some(BagError::Unclosed { .. })
        ));
        // Huge lengths on a short file: an error, no allocation, no panic.
        let mut b = MAGIC.to_vec();
        b.extend_from_slice(&u32::MAX.to_le_bytes());
        assert!(read_bag(&b).unwrap().damage.is_some());
    }

    proptest::proptest! {
        #[test]
        fn arbitrary_bytes_never_panic(tail in proptest::collection::vec(proptest::prelude::any::<u8>(), 0..512)) {
            let mut b = bag("none");
            let n = tail.len().min(b.len() - MAGIC.len());
            b[MAGIC.len()..MAGIC.len() + n].copy_from_slice(&tail[..n]);
            let _ = read_bag(&b);
            let mut c = MAGIC.to_vec();
            c.extend_from_slice(&tail);
            let _ = read_bag(&c);
        }
    }
}
