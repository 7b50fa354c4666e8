//! ROS 1 serialisation: the TCPROS / bag / MCAP `ros1` message encoding.
//!
//! Little-endian scalars; `bool` as one byte; `string` and variable arrays as a `u32` element
//! count followed by the elements; fixed arrays `T[N]` without a count; `time` as `u32 secs, u32
//! nsecs`, `duration` as `i32 secs, i32 nsecs`; nested messages inline. A *body* is the message
//! alone (what genpy's `serialize` writes and what bags and MCAP store); a *framed* message is the
//! body preceded by its `u32` length, as it travels over a TCPROS connection.
//!
//! Decoding never trusts a length prefix: before allocating `n` elements it checks that the bytes
//! left can hold `n` elements of the element type's smallest encoding, so no input can make it
//! allocate more than the input's own size (times the in-memory/wire ratio of the element type).

use thiserror::Error;

/// ROS 1 `time`: seconds and nanoseconds since the Unix epoch (or since start in simulation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Time {
    /// Whole seconds.
    pub secs: u32,
    /// Nanoseconds within the second (`< 1e9` when normalised).
    pub nsecs: u32,
}

impl Time {
    /// From microseconds since the epoch; negative values clamp to 0, values past 2106 to the max.
    pub fn from_micros(us: i64) -> Self {
        let us = us.max(0) as u64;
        let secs = (us / 1_000_000).min(u32::MAX as u64) as u32;
        Time {
            secs,
            nsecs: ((us % 1_000_000) * 1000) as u32,
        }
    }

    /// Microseconds since the epoch (nanoseconds truncated).
    pub fn as_micros(self) -> i64 {
        self.secs as i64 * 1_000_000 + (self.nsecs / 1000) as i64
    }

    /// Nanoseconds since the epoch.
    pub fn as_nanos(self) -> u64 {
        self.secs as u64 * 1_000_000_000 + self.nsecs as u64
    }

    /// From nanoseconds since the epoch (seconds saturate at `u32::MAX`).
    pub fn from_nanos(ns: u64) -> Self {
        Time {
            secs: (ns / 1_000_000_000).min(u32::MAX as u64) as u32,
            nsecs: (ns % 1_000_000_000) as u32,
        }
    }
}

/// ROS 1 `duration`: signed seconds and nanoseconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Duration {
    /// Whole seconds.
    pub secs: i32,
    /// Nanoseconds.
    pub nsecs: i32,
}

/// Why bytes could not be decoded as a ROS 1 message.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum DecodeError {
    /// The input ends inside a field.
    #[error("truncated at offset {offset}: need {need} B, {remaining} B left")]
    Truncated {
        /// Byte offset of the field.
        offset: usize,
        /// Bytes the field needs.
        need: usize,
        /// Bytes left in the input.
        remaining: usize,
    },
    /// A string or array length prefix claims more elements than the remaining bytes can hold.
    #[error(
        "length prefix {count} at offset {offset} needs at least {need} B, only {remaining} B left"
    )]
    LengthTooLarge {
        /// Byte offset of the length prefix.
        offset: usize,
        /// The element count read.
        count: u32,
        /// Smallest number of bytes `count` elements need.
        need: u64,
        /// Bytes left after the prefix.
        remaining: usize,
    },
    /// A `string` field is not UTF-8.
    #[error("string at offset {offset} is not valid UTF-8")]
    InvalidUtf8 {
        /// Byte offset of the string's bytes.
        offset: usize,
    },
    /// Bytes are left over after the message.
    #[error("{extra} trailing bytes after a {ros_type} of {used} B")]
    TrailingBytes {
        /// The message type decoded.
        ros_type: &'static str,
        /// Bytes the message used.
        used: usize,
        /// Bytes left over.
        extra: usize,
    },
    /// A framed message's length prefix disagrees with the bytes given.
    #[error("frame length prefix says {declared} B but {actual} B follow")]
    FrameLength {
        /// Length in the prefix.
        declared: u32,
        /// Bytes after the prefix.
        actual: usize,
    },
}

/// Why a message could not be encoded.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum EncodeError {
    /// ROS 1 lengths are `u32`: a message (and so any array in it) must stay below 4 GiB.
    #[error("{ros_type} would encode to {len} B, more than a u32 length prefix allows")]
    TooLarge {
        /// The message type.
        ros_type: &'static str,
        /// Its encoded length.
        len: usize,
    },
}

/// A cursor over input bytes; every read is bounds-checked.
#[derive(Debug, Clone)]
pub struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    /// A reader at the start of `buf`.
    pub fn new(buf: &'a [u8]) -> Self {
        Reader { buf, pos: 0 }
    }

    /// Current byte offset.
    pub fn offset(&self) -> usize {
        self.pos
    }

    /// Bytes not yet read.
    pub fn remaining(&self) -> usize {
        self.buf.len() - self.pos
    }

    /// The next `n` bytes.
    pub fn take(&mut self, n: usize) -> Result<&'a [u8], DecodeError> {
        if n > self.remaining() {
            return Err(DecodeError::Truncated {
                offset: self.pos,
                need: n,
                remaining: self.remaining(),
            });
        }
        let out = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(out)
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], DecodeError> {
        let mut out = [0u8; N];
        out.copy_from_slice(self.take(N)?);
        Ok(out)
    }

    /// Reads an element count and checks that `count * min_elem_len` bytes remain.
    /// A zero-sized element is counted as one byte so a count cannot make the decoder spin.
    pub fn count(&mut self, min_elem_len: usize) -> Result<usize, DecodeError> {
        let offset = self.pos;
        let count = u32::from_le_bytes(self.array::<4>()?);
        let need = count as u64 * min_elem_len.max(1) as u64;
        if need > self.remaining() as u64 {
            return Err(DecodeError::LengthTooLarge {
                offset,
                count,
                need,
                remaining: self.remaining(),
            });
        }
        Ok(count as usize)
    }
}

/// One field type of the ROS 1 encoding (scalars, strings, time, arrays, nested messages).
pub trait Field: Sized {
    /// Bytes of the smallest encoding of this type (variable arrays and strings empty).
    const MIN_LEN: usize;
    /// Bytes this value encodes to.
    fn wire_len(&self) -> usize;
    /// Appends the encoding.
    fn write_to(&self, w: &mut Vec<u8>);
    /// Reads one value.
    fn read_from(r: &mut Reader<'_>) -> Result<Self, DecodeError>;
}

/// A type that may be the element of a variable-length array; bulk paths for bytes and floats.
pub trait Elem: Field {
    /// Bytes `items` encode to (without the count).
    fn seq_wire_len(items: &[Self]) -> usize {
        items.iter().map(Field::wire_len).sum()
    }
    /// Appends `items` (without the count).
    fn write_seq(items: &[Self], w: &mut Vec<u8>) {
        for item in items {
            item.write_to(w);
        }
    }
    /// Reads `n` items (the count was already checked against the input size).
    fn read_seq(r: &mut Reader<'_>, n: usize) -> Result<Vec<Self>, DecodeError> {
        let mut out = Vec::with_capacity(n);
        for _ in 0..n {
            out.push(Self::read_from(r)?);
        }
        Ok(out)
    }
}

macro_rules! scalar {
    ($($t:ty),*) => {$(
        impl Field for $t {
            const MIN_LEN: usize = std::mem::size_of::<$t>();
            fn wire_len(&self) -> usize {
                Self::MIN_LEN
            }
            fn write_to(&self, w: &mut Vec<u8>) {
                w.extend_from_slice(&self.to_le_bytes());
            }
            fn read_from(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
                Ok(<$t>::from_le_bytes(r.array()?))
            }
        }
    )*};
}
scalar!(u8, i8, u16, i16, u32, i32, u64, i64, f32, f64);

macro_rules! elem_default {
    ($($t:ty),*) => {$( impl Elem for $t {} )*};
}
elem_default!(
    i8, u16, i16, u32, i32, u64, i64, bool, String, Time, Duration
);

impl Elem for u8 {
    fn seq_wire_len(items: &[Self]) -> usize {
        items.len()
    }
    fn write_seq(items: &[Self], w: &mut Vec<u8>) {
        w.extend_from_slice(items);
    }
    fn read_seq(r: &mut Reader<'_>, n: usize) -> Result<Vec<Self>, DecodeError> {
        Ok(r.take(n)?.to_vec())
    }
}

macro_rules! elem_float {
    ($($t:ty),*) => {$(
        impl Elem for $t {
            fn seq_wire_len(items: &[Self]) -> usize {
                items.len() * Self::MIN_LEN
            }
            fn write_seq(items: &[Self], w: &mut Vec<u8>) {
                w.reserve(items.len() * Self::MIN_LEN);
                for v in items {
                    w.extend_from_slice(&v.to_le_bytes());
                }
            }
            fn read_seq(r: &mut Reader<'_>, n: usize) -> Result<Vec<Self>, DecodeError> {
                const N: usize = std::mem::size_of::<$t>();
                let bytes = r.take(n * N)?;
                Ok(bytes
                    .chunks_exact(N)
                    .map(|c| {
                        let mut a = [0u8; N];
                        a.copy_from_slice(c);
                        <$t>::from_le_bytes(a)
                    })
                    .collect())
            }
        }
    )*};
}
elem_float!(f32, f64);

impl Field for bool {
    const MIN_LEN: usize = 1;
    fn wire_len(&self) -> usize {
        1
    }
    fn write_to(&self, w: &mut Vec<u8>) {
        w.push(u8::from(*self));
    }
    /// Any non-zero byte is `true`, as in genpy and roscpp.
    fn read_from(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        Ok(r.array::<1>()?[0] != 0)
    }
}

impl Field for String {
    const MIN_LEN: usize = 4;
    fn wire_len(&self) -> usize {
        4 + self.len()
    }
    fn write_to(&self, w: &mut Vec<u8>) {
        (self.len() as u32).write_to(w);
        w.extend_from_slice(self.as_bytes());
    }
    fn read_from(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        let n = r.count(1)?;
        let offset = r.offset();
        let bytes = r.take(n)?;
        std::str::from_utf8(bytes)
            .map(str::to_owned)
            .map_err(|_| DecodeError::InvalidUtf8 { offset })
    }
}

impl Field for Time {
    const MIN_LEN: usize = 8;
    fn wire_len(&self) -> usize {
        8
    }
    fn write_to(&self, w: &mut Vec<u8>) {
        self.secs.write_to(w);
        self.nsecs.write_to(w);
    }
    fn read_from(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        Ok(Time {
            secs: Field::read_from(r)?,
            nsecs: Field::read_from(r)?,
        })
    }
}

impl Field for Duration {
    const MIN_LEN: usize = 8;
    fn wire_len(&self) -> usize {
        8
    }
    fn write_to(&self, w: &mut Vec<u8>) {
        self.secs.write_to(w);
        self.nsecs.write_to(w);
    }
    fn read_from(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        Ok(Duration {
            secs: Field::read_from(r)?,
            nsecs: Field::read_from(r)?,
        })
    }
}

impl<T: Elem> Field for Vec<T> {
    const MIN_LEN: usize = 4;
    fn wire_len(&self) -> usize {
        4 + T::seq_wire_len(self)
    }
    fn write_to(&self, w: &mut Vec<u8>) {
        (self.len() as u32).write_to(w);
        T::write_seq(self, w);
    }
    fn read_from(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        let n = r.count(T::MIN_LEN)?;
        T::read_seq(r, n)
    }
}

impl<T: Field + Copy + Default, const N: usize> Field for [T; N] {
    const MIN_LEN: usize = N * T::MIN_LEN;
    fn wire_len(&self) -> usize {
        self.iter().map(Field::wire_len).sum()
    }
    fn write_to(&self, w: &mut Vec<u8>) {
        for v in self {
            v.write_to(w);
        }
    }
    fn read_from(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        let mut out = [T::default(); N];
        for v in out.iter_mut() {
            *v = T::read_from(r)?;
        }
        Ok(out)
    }
}

impl<M: Ros1Message> Field for M {
    const MIN_LEN: usize = M::MIN_ENCODED_LEN;
    fn wire_len(&self) -> usize {
        self.encoded_len()
    }
    fn write_to(&self, w: &mut Vec<u8>) {
        self.encode_body(w);
    }
    fn read_from(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        M::decode_body(r)
    }
}

impl<M: Ros1Message> Elem for M {}

/// A ROS 1 message type: its identity (type name, md5sum, full definition) and its codec.
///
/// Implemented by the generated types in [`crate::ros1`]; the same consts are also inherent
/// associated consts of each type (`LaserScan::MD5SUM`).
pub trait Ros1Message:
    Sized + Clone + Default + std::fmt::Debug + PartialEq + Send + 'static
{
    /// ROS type name, `pkg/Type`.
    const ROS_TYPE: &'static str;
    /// md5sum of the definition, as genmsg computes it.
    const MD5SUM: &'static str;
    /// Full concatenated definition as ROS sends it in the `message_definition` header.
    const DEFINITION: &'static str;
    /// Bytes of the smallest body (all arrays and strings empty).
    const MIN_ENCODED_LEN: usize;

    /// Bytes of this message's body.
    fn encoded_len(&self) -> usize;
    /// Appends the body. Callers must have checked `encoded_len() <= u32::MAX` ([`Self::to_bytes`]
    /// does), else length prefixes would wrap.
    fn encode_body(&self, w: &mut Vec<u8>);
    /// Reads a body from the cursor (trailing bytes are the caller's business).
    fn decode_body(r: &mut Reader<'_>) -> Result<Self, DecodeError>;

    /// Appends the body to `out` (bag/MCAP payload, genpy `serialize`).
    fn encode_into(&self, out: &mut Vec<u8>) -> Result<(), EncodeError> {
        let len = self.encoded_len();
        if len > u32::MAX as usize {
            return Err(EncodeError::TooLarge {
                ros_type: Self::ROS_TYPE,
                len,
            });
        }
        out.reserve(len);
        self.encode_body(out);
        Ok(())
    }

    /// The body as a new buffer.
    fn to_bytes(&self) -> Result<Vec<u8>, EncodeError> {
        let mut out = Vec::new();
        self.encode_into(&mut out)?;
        Ok(out)
    }

    /// `u32` length + body, as sent on a TCPROS connection.
    fn to_framed_bytes(&self) -> Result<Vec<u8>, EncodeError> {
        let mut out = Vec::new();
        let len = self.encoded_len();
        if len > u32::MAX as usize {
            return Err(EncodeError::TooLarge {
                ros_type: Self::ROS_TYPE,
                len,
            });
        }
        out.reserve(len + 4);
        (len as u32).write_to(&mut out);
        self.encode_body(&mut out);
        Ok(out)
    }

    /// Decodes a body that must be exactly one message.
    fn from_bytes(bytes: &[u8]) -> Result<Self, DecodeError> {
        let mut r = Reader::new(bytes);
        let msg = Self::decode_body(&mut r)?;
        if r.remaining() != 0 {
            return Err(DecodeError::TrailingBytes {
                ros_type: Self::ROS_TYPE,
                used: r.offset(),
                extra: r.remaining(),
            });
        }
        Ok(msg)
    }

    /// Decodes `u32` length + body.
    fn from_framed_bytes(bytes: &[u8]) -> Result<Self, DecodeError> {
        let mut r = Reader::new(bytes);
        let declared = u32::read_from(&mut r)?;
        let body = &bytes[4..];
        if declared as usize != body.len() {
            return Err(DecodeError::FrameLength {
                declared,
                actual: body.len(),
            });
        }
        Self::from_bytes(body)
    }
}
