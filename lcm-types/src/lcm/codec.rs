//! The runtime of the generated LCM codecs: the [`LcmType`] trait, a bounds-checked
//! [`Reader`] for untrusted bytes, a [`Writer`], and their typed errors.
//!
//! Wire format (lcm-gen's): an 8-byte big-endian fingerprint, then the members in declaration
//! order, all big-endian; `boolean` one byte; `string` an int32 length that includes the NUL,
//! the bytes, the NUL; arrays carry no length of their own (it is an earlier member).
//!
//! Decoding never panics and never allocates more than the remaining bytes can hold: every
//! variable array length is checked against the bytes left before any `Vec` is reserved.

/// Deepest nesting of structs [`Reader`] accepts (recursive types could otherwise exhaust the
/// stack on hostile input).
pub const MAX_DEPTH: u32 = 64;

/// Why bytes could not be decoded as a given LCM type.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// The message starts with another type's fingerprint.
    #[error("fingerprint {found:#018x} is not {type_name}'s {expected:#018x}")]
    Fingerprint {
        /// The type decoded into.
        type_name: &'static str,
        /// Its fingerprint.
        expected: u64,
        /// The fingerprint found.
        found: u64,
    },
    /// The bytes end before the value does.
    #[error("truncated at {field}: need {needed} B at offset {offset}, {remaining} B left")]
    Truncated {
        /// Member being decoded (`package.type.member`, or `fingerprint`).
        field: &'static str,
        /// Offset in the message.
        offset: usize,
        /// Bytes needed.
        needed: usize,
        /// Bytes left.
        remaining: usize,
    },
    /// A length member is negative.
    #[error("{field}: negative array length {len}")]
    NegativeLength {
        /// Array member.
        field: &'static str,
        /// Length found.
        len: i64,
    },
    /// A length member claims more elements than the remaining bytes can hold.
    #[error("{field}: length {len} needs at least {needed} B, {remaining} B left")]
    LengthTooLarge {
        /// Array member.
        field: &'static str,
        /// Length found.
        len: i64,
        /// Smallest number of bytes that many elements take.
        needed: u128,
        /// Bytes left.
        remaining: usize,
    },
    /// A string's length is below 1 (it must count its NUL).
    #[error("{field}: invalid string length {len}")]
    StringLength {
        /// String member.
        field: &'static str,
        /// Length found.
        len: i32,
    },
    /// A string does not end with NUL, or has a NUL inside.
    #[error("{field}: string is not NUL-terminated or contains NUL")]
    StringNul {
        /// String member.
        field: &'static str,
    },
    /// A string is not UTF-8.
    #[error("{field}: string is not valid UTF-8")]
    StringUtf8 {
        /// String member.
        field: &'static str,
    },
    /// Structs nest deeper than [`MAX_DEPTH`].
    #[error("{type_name}: structs nested deeper than {MAX_DEPTH}")]
    TooDeep {
        /// Type at which the limit was hit.
        type_name: &'static str,
    },
    /// Bytes remain after the message.
    #[error("{count} trailing bytes after a complete {type_name}")]
    TrailingBytes {
        /// The type decoded.
        type_name: &'static str,
        /// Bytes left over.
        count: usize,
    },
}

/// Why a value cannot be encoded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum EncodeError {
    /// An array's length disagrees with the member that declares it.
    #[error("{field}: length member says {declared}, array has {actual} elements")]
    LengthMismatch {
        /// Array member.
        field: &'static str,
        /// Value of the length member.
        declared: i64,
        /// Elements in the array.
        actual: usize,
    },
    /// A string holds a NUL byte (peers would truncate it).
    #[error("{field}: string contains a NUL byte")]
    StringNul {
        /// String member.
        field: &'static str,
    },
    /// A string is too long for LCM's int32 length.
    #[error("{field}: string of {len} B is too long")]
    StringTooLong {
        /// String member.
        field: &'static str,
        /// Its length.
        len: usize,
    },
}

/// A type generated from a `.lcm` struct. Any such type can be a top-level message.
pub trait LcmType: Sized {
    /// Fully qualified LCM name, e.g. `bot_core.planar_lidar_t`.
    const LCM_NAME: &'static str;
    /// lcm-gen's fingerprint: the first 8 bytes (big-endian) of every message of this type.
    const FINGERPRINT: u64;
    /// lcm-gen's base hash of this struct alone (the constant in lcm-gen's C output).
    const BASE_HASH: u64;
    /// Fewest bytes the body of one value can take (variable arrays empty).
    const MIN_ENCODED_SIZE: usize;

    /// Appends the body (no fingerprint) to `w`.
    fn encode_body(&self, w: &mut Writer<'_>) -> Result<(), EncodeError>;
    /// Reads a body (no fingerprint) from `r`.
    fn decode_body(r: &mut Reader<'_>) -> Result<Self, DecodeError>;
    /// Bytes of the body (no fingerprint).
    fn body_size(&self) -> usize;

    /// Bytes of the whole message, fingerprint included.
    fn encoded_size(&self) -> usize {
        8 + self.body_size()
    }

    /// Encodes a whole message (fingerprint + body).
    fn encode(&self) -> Result<Vec<u8>, EncodeError> {
        let mut out = Vec::with_capacity(self.encoded_size());
        self.encode_into(&mut out)?;
        Ok(out)
    }

    /// Encodes a whole message into `out`, replacing its contents (reuses its allocation).
    /// On error `out` is left empty.
    fn encode_into(&self, out: &mut Vec<u8>) -> Result<(), EncodeError> {
        out.clear();
        out.reserve(self.encoded_size());
        let mut w = Writer { buf: out };
        w.u64(Self::FINGERPRINT);
        let res = self.encode_body(&mut w);
        if res.is_err() {
            out.clear();
        }
        res
    }

    /// Decodes a whole message: fingerprint, body, and no trailing bytes.
    fn decode(bytes: &[u8]) -> Result<Self, DecodeError> {
        let mut r = Reader::new(bytes);
        let found = r.u64("fingerprint")?;
        if found != Self::FINGERPRINT {
            return Err(DecodeError::Fingerprint {
                type_name: Self::LCM_NAME,
                expected: Self::FINGERPRINT,
                found,
            });
        }
        let v = Self::decode_body(&mut r)?;
        match r.remaining() {
            0 => Ok(v),
            count => Err(DecodeError::TrailingBytes {
                type_name: Self::LCM_NAME,
                count,
            }),
        }
    }
}

/// Appends LCM-encoded values to a byte vector.
#[derive(Debug)]
pub struct Writer<'a> {
    buf: &'a mut Vec<u8>,
}

impl<'a> Writer<'a> {
    /// A writer appending to `buf`.
    pub fn new(buf: &'a mut Vec<u8>) -> Self {
        Self { buf }
    }
    /// `int8_t`
    pub fn i8(&mut self, v: i8) {
        self.buf.extend_from_slice(&v.to_be_bytes());
    }
    /// `int16_t`
    pub fn i16(&mut self, v: i16) {
        self.buf.extend_from_slice(&v.to_be_bytes());
    }
    /// `int32_t`
    pub fn i32(&mut self, v: i32) {
        self.buf.extend_from_slice(&v.to_be_bytes());
    }
    /// `int64_t`
    pub fn i64(&mut self, v: i64) {
        self.buf.extend_from_slice(&v.to_be_bytes());
    }
    /// The fingerprint.
    pub fn u64(&mut self, v: u64) {
        self.buf.extend_from_slice(&v.to_be_bytes());
    }
    /// `byte`
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    /// `float`
    pub fn f32(&mut self, v: f32) {
        self.buf.extend_from_slice(&v.to_bits().to_be_bytes());
    }
    /// `double`
    pub fn f64(&mut self, v: f64) {
        self.buf.extend_from_slice(&v.to_bits().to_be_bytes());
    }
    /// `boolean` (0 or 1)
    pub fn boolean(&mut self, v: bool) {
        self.buf.push(u8::from(v));
    }
    /// A run of `byte`s.
    pub fn bytes(&mut self, v: &[u8]) {
        self.buf.extend_from_slice(v);
    }
    /// `string`: int32 length including the NUL, bytes, NUL.
    pub fn string(&mut self, field: &'static str, s: &str) -> Result<(), EncodeError> {
        if s.as_bytes().contains(&0) {
            return Err(EncodeError::StringNul { field });
        }
        let len = i32::try_from(s.len() + 1).map_err(|_| EncodeError::StringTooLong {
            field,
            len: s.len(),
        })?;
        self.i32(len);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
        Ok(())
    }
    /// Checks that an array has as many elements as its length member says.
    pub fn check_len(
        &mut self,
        field: &'static str,
        declared: i64,
        actual: usize,
    ) -> Result<(), EncodeError> {
        if usize::try_from(declared).ok() == Some(actual) {
            Ok(())
        } else {
            Err(EncodeError::LengthMismatch {
                field,
                declared,
                actual,
            })
        }
    }
}

/// Reads LCM-encoded values from untrusted bytes, checking every bound.
#[derive(Debug, Clone)]
pub struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
    depth: u32,
}

impl<'a> Reader<'a> {
    /// A reader over `buf`, at its start.
    pub fn new(buf: &'a [u8]) -> Self {
        Self {
            buf,
            pos: 0,
            depth: 0,
        }
    }

    /// Bytes not yet read.
    pub fn remaining(&self) -> usize {
        self.buf.len() - self.pos
    }

    /// Offset of the next byte.
    pub fn position(&self) -> usize {
        self.pos
    }

    /// Takes the next `n` bytes.
    pub fn bytes(&mut self, field: &'static str, n: usize) -> Result<&'a [u8], DecodeError> {
        if n > self.remaining() {
            return Err(DecodeError::Truncated {
                field,
                offset: self.pos,
                needed: n,
                remaining: self.remaining(),
            });
        }
        let s = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    fn array<const N: usize>(&mut self, field: &'static str) -> Result<[u8; N], DecodeError> {
        let mut a = [0u8; N];
        a.copy_from_slice(self.bytes(field, N)?);
        Ok(a)
    }

    /// `int8_t`
    pub fn i8(&mut self, field: &'static str) -> Result<i8, DecodeError> {
        Ok(i8::from_be_bytes(self.array(field)?))
    }
    /// `int16_t`
    pub fn i16(&mut self, field: &'static str) -> Result<i16, DecodeError> {
        Ok(i16::from_be_bytes(self.array(field)?))
    }
    /// `int32_t`
    pub fn i32(&mut self, field: &'static str) -> Result<i32, DecodeError> {
        Ok(i32::from_be_bytes(self.array(field)?))
    }
    /// `int64_t`
    pub fn i64(&mut self, field: &'static str) -> Result<i64, DecodeError> {
        Ok(i64::from_be_bytes(self.array(field)?))
    }
    /// The fingerprint.
    pub fn u64(&mut self, field: &'static str) -> Result<u64, DecodeError> {
        Ok(u64::from_be_bytes(self.array(field)?))
    }
    /// `byte`
    pub fn u8(&mut self, field: &'static str) -> Result<u8, DecodeError> {
        Ok(self.array::<1>(field)?[0])
    }
    /// `float`
    pub fn f32(&mut self, field: &'static str) -> Result<f32, DecodeError> {
        Ok(f32::from_bits(u32::from_be_bytes(self.array(field)?)))
    }
    /// `double`
    pub fn f64(&mut self, field: &'static str) -> Result<f64, DecodeError> {
        Ok(f64::from_bits(u64::from_be_bytes(self.array(field)?)))
    }
    /// `boolean`: any non-zero byte is true, as lcm-gen's C and Python decoders read it.
    pub fn boolean(&mut self, field: &'static str) -> Result<bool, DecodeError> {
        Ok(self.u8(field)? != 0)
    }

    /// `string`: int32 length (>= 1, counting the NUL), the bytes, a NUL; UTF-8, no inner NUL.
    pub fn string(&mut self, field: &'static str) -> Result<String, DecodeError> {
        let len = self.i32(field)?;
        if len < 1 {
            return Err(DecodeError::StringLength { field, len });
        }
        let raw = self.bytes(field, len as usize)?;
        let (last, body) = raw
            .split_last()
            .ok_or(DecodeError::StringLength { field, len })?;
        if *last != 0 || body.contains(&0) {
            return Err(DecodeError::StringNul { field });
        }
        std::str::from_utf8(body)
            .map(str::to_owned)
            .map_err(|_| DecodeError::StringUtf8 { field })
    }

    /// Validates a variable array length taken from a length member: not negative, and no more
    /// elements than the remaining bytes can hold at `elem_min_size` bytes each (an element
    /// that can be empty counts as one byte, so a length never exceeds the bytes left).
    pub fn array_len(
        &mut self,
        field: &'static str,
        len: i64,
        elem_min_size: usize,
    ) -> Result<usize, DecodeError> {
        if len < 0 {
            return Err(DecodeError::NegativeLength { field, len });
        }
        let needed = (len as u128) * (elem_min_size.max(1) as u128);
        if needed > self.remaining() as u128 {
            return Err(DecodeError::LengthTooLarge {
                field,
                len,
                needed,
                remaining: self.remaining(),
            });
        }
        Ok(len as usize)
    }

    /// Enters a nested struct (depth-limited).
    pub fn enter(&mut self, type_name: &'static str) -> Result<(), DecodeError> {
        if self.depth >= MAX_DEPTH {
            return Err(DecodeError::TooDeep { type_name });
        }
        self.depth += 1;
        Ok(())
    }

    /// Leaves a nested struct.
    pub fn leave(&mut self) {
        self.depth = self.depth.saturating_sub(1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn string_encoding_counts_the_nul() {
        let mut buf = Vec::new();
        Writer::new(&mut buf).string("t.s", "k").unwrap();
        assert_eq!(buf, [0, 0, 0, 2, b'k', 0]);
        assert_eq!(Reader::new(&buf).string("t.s").unwrap(), "k");
    }

    #[test]
    fn bad_strings_are_typed_errors() {
        let cases: [(&[u8], &str); 5] = [
            (&[0, 0, 0, 0], "length"),
            (&[0xff, 0xff, 0xff, 0xff], "length"),
            (&[0, 0, 0, 2, b'k', b'x'], "nul"),
            (&[0, 0, 0, 3, b'k', 0, 0], "nul"),
            (&[0, 0, 0, 2, 0xff, 0], "utf8"),
        ];
        for (bytes, kind) in cases {
            let e = Reader::new(bytes).string("t.s").unwrap_err();
            let ok = match kind {
                "length" => matches!(e, DecodeError::StringLength { .. }),
                "nul" => matches!(e, DecodeError::StringNul { .. }),
                _ => matches!(e, DecodeError::StringUtf8 { .. }),
            };
            assert!(ok, "{bytes:?}: {e}");
        }
        let e = Reader::new(&[0, 0, 0, 9, b'a']).string("t.s").unwrap_err();
        assert!(
            matches!(
                e,
                DecodeError::Truncated {
                    needed: 9,
                    remaining: 1,
                    ..
                }
            ),
            "{e}"
        );
    }

    #[test]
    fn array_len_is_bounded_by_remaining_bytes() {
        let buf = [0u8; 16];
        let mut r = Reader::new(&buf);
        assert_eq!(r.array_len("t.a", 4, 4).unwrap(), 4);
        assert!(matches!(
            r.array_len("t.a", 5, 4),
            Err(DecodeError::LengthTooLarge {
                needed: 20,
                remaining: 16,
                ..
            })
        ));
        assert!(matches!(
            r.array_len("t.a", -1, 4),
            Err(DecodeError::NegativeLength { len: -1, .. })
        ));
        assert!(r.array_len("t.a", i64::MAX, usize::MAX).is_err());
        // Zero-size elements count as one byte.
        assert!(r.array_len("t.a", 17, 0).is_err());
        assert_eq!(r.array_len("t.a", 16, 0).unwrap(), 16);
    }

    #[test]
    fn writer_rejects_nul_and_length_mismatch() {
        let mut buf = Vec::new();
        let mut w = Writer::new(&mut buf);
        assert!(matches!(
            w.string("t.s", "a\0b"),
            Err(EncodeError::StringNul { .. })
        ));
        assert!(w.check_len("t.a", 3, 3).is_ok());
        assert!(matches!(
            w.check_len("t.a", -1, 0),
            Err(EncodeError::LengthMismatch { declared: -1, .. })
        ));
        assert!(w.check_len("t.a", 2, 3).is_err());
    }
}
