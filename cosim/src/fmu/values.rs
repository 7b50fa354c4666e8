//! The typed value stores behind a [`PortList`]: one vector per FMI type, indexed by
//! [`Slot::offset`]. Models read inputs and write outputs here; the shell serves Get/Set from it.

use super::ports::{PortList, PortType, Slot, Start};

/// Current values of every port of one instance.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Values {
    /// Real / Float64 elements.
    pub real: Vec<f64>,
    /// Integer / Int32 elements.
    pub integer: Vec<i32>,
    /// Boolean elements.
    pub boolean: Vec<bool>,
    /// String elements.
    pub string: Vec<String>,
    /// Binary elements.
    pub binary: Vec<Vec<u8>>,
}

impl Values {
    /// Stores sized for `ports`, holding their start values (zero/empty where none is given).
    pub fn from_ports(ports: &PortList) -> Values {
        let [nr, ni, nb, ns, nbin] = ports.store_lengths();
        let mut v = Values {
            real: vec![0.0; nr],
            integer: vec![0; ni],
            boolean: vec![false; nb],
            string: vec![String::new(); ns],
            binary: vec![Vec::new(); nbin],
        };
        for (port, slot) in ports
            .ports()
            .iter()
            .filter_map(|p| ports.slot(p.vr).map(|s| (p, *s)))
        {
            let r = slot.offset..slot.offset + slot.len;
            match &port.start {
                Start::None => {}
                Start::Real(x) => v.real[r].copy_from_slice(x),
                Start::Integer(x) => v.integer[r].copy_from_slice(x),
                Start::Boolean(x) => v.boolean[r].copy_from_slice(x),
                Start::String(s) => v.string[slot.offset] = s.clone(),
                Start::Binary(b) => v.binary[slot.offset] = b.clone(),
            }
        }
        v
    }

    /// Real elements of `slot`.
    pub fn reals(&self, slot: &Slot) -> &[f64] {
        debug_assert_eq!(slot.ty, PortType::Real);
        &self.real[slot.offset..slot.offset + slot.len]
    }

    /// Appends a self-delimiting binary image of all values (for FMU state).
    pub fn write_to(&self, w: &mut ByteWriter) {
        w.u64(self.real.len() as u64);
        for x in &self.real {
            w.f64(*x);
        }
        w.u64(self.integer.len() as u64);
        for x in &self.integer {
            w.i32(*x);
        }
        w.u64(self.boolean.len() as u64);
        for x in &self.boolean {
            w.u8(u8::from(*x));
        }
        w.u64(self.string.len() as u64);
        for s in &self.string {
            w.bytes(s.as_bytes());
        }
        w.u64(self.binary.len() as u64);
        for b in &self.binary {
            w.bytes(b);
        }
    }

    /// Reads what [`Values::write_to`] wrote; the store sizes must match `self`'s.
    pub fn read_from(&mut self, r: &mut ByteReader<'_>) -> Result<(), StateError> {
        let mut next = Values::default();
        let n = r.len_matching(self.real.len())?;
        for _ in 0..n {
            next.real.push(r.f64()?);
        }
        let n = r.len_matching(self.integer.len())?;
        for _ in 0..n {
            next.integer.push(r.i32()?);
        }
        let n = r.len_matching(self.boolean.len())?;
        for _ in 0..n {
            next.boolean.push(r.u8()? != 0);
        }
        let n = r.len_matching(self.string.len())?;
        for _ in 0..n {
            let b = r.bytes()?;
            next.string
                .push(String::from_utf8(b.to_vec()).map_err(|_| StateError::Corrupt("utf-8"))?);
        }
        let n = r.len_matching(self.binary.len())?;
        for _ in 0..n {
            next.binary.push(r.bytes()?.to_vec());
        }
        *self = next;
        Ok(())
    }
}

/// A serialised FMU state that cannot be read back.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum StateError {
    /// The bytes end early.
    #[error("FMU state is truncated")]
    Truncated,
    /// The bytes are not an FMU state of this model and layout.
    #[error("FMU state does not belong to this FMU ({0})")]
    Corrupt(&'static str),
}

/// Little-endian writer for FMU state images.
#[derive(Debug, Default)]
pub struct ByteWriter {
    /// Bytes written so far.
    pub buf: Vec<u8>,
}

impl ByteWriter {
    /// Appends a byte.
    pub fn u8(&mut self, x: u8) {
        self.buf.push(x);
    }
    /// Appends an i32.
    pub fn i32(&mut self, x: i32) {
        self.buf.extend_from_slice(&x.to_le_bytes());
    }
    /// Appends a u64.
    pub fn u64(&mut self, x: u64) {
        self.buf.extend_from_slice(&x.to_le_bytes());
    }
    /// Appends an i64.
    pub fn i64(&mut self, x: i64) {
        self.buf.extend_from_slice(&x.to_le_bytes());
    }
    /// Appends an f64 (bit pattern, so NaNs survive).
    pub fn f64(&mut self, x: f64) {
        self.u64(x.to_bits());
    }
    /// Appends a length-prefixed byte string.
    pub fn bytes(&mut self, b: &[u8]) {
        self.u64(b.len() as u64);
        self.buf.extend_from_slice(b);
    }
}

/// Reader for [`ByteWriter`] images; every read is bounds-checked.
#[derive(Debug)]
pub struct ByteReader<'a> {
    buf: &'a [u8],
}

impl<'a> ByteReader<'a> {
    /// Reads from `buf`.
    pub fn new(buf: &'a [u8]) -> Self {
        ByteReader { buf }
    }
    fn take(&mut self, n: usize) -> Result<&'a [u8], StateError> {
        if self.buf.len() < n {
            return Err(StateError::Truncated);
        }
        let (a, b) = self.buf.split_at(n);
        self.buf = b;
        Ok(a)
    }
    /// Reads a byte.
    pub fn u8(&mut self) -> Result<u8, StateError> {
        Ok(self.take(1)?[0])
    }
    /// Reads an i32.
    pub fn i32(&mut self) -> Result<i32, StateError> {
        let b = self.take(4)?;
        Ok(i32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    /// Reads a u64.
    pub fn u64(&mut self) -> Result<u64, StateError> {
        let b = self.take(8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(u64::from_le_bytes(a))
    }
    /// Reads an i64.
    pub fn i64(&mut self) -> Result<i64, StateError> {
        Ok(self.u64()? as i64)
    }
    /// Reads an f64.
    pub fn f64(&mut self) -> Result<f64, StateError> {
        Ok(f64::from_bits(self.u64()?))
    }
    /// Reads a length-prefixed byte string.
    pub fn bytes(&mut self) -> Result<&'a [u8], StateError> {
        let n = usize::try_from(self.u64()?).map_err(|_| StateError::Truncated)?;
        self.take(n)
    }
    fn len_matching(&mut self, expect: usize) -> Result<usize, StateError> {
        let n = self.u64()?;
        if n != expect as u64 {
            return Err(StateError::Corrupt("store size"));
        }
        Ok(expect)
    }
    /// Bytes not yet read.
    pub fn rest(&self) -> &'a [u8] {
        self.buf
    }
}

#[cfg(test)]
mod tests {
    use super::super::ports::{FmiVersion, PortSpec};
    use super::*;

    #[test]
    fn state_image_round_trips_and_rejects_truncation() {
        let mut l = PortList::new(FmiVersion::Fmi3);
        l.add(PortSpec::input("s", Start::Real(vec![1.0, f64::NAN]), "").array(2))
            .unwrap();
        l.add(PortSpec::input("b", Start::Binary(vec![1, 2, 3]), ""))
            .unwrap();
        l.add(PortSpec::input("t", Start::String("ä".into()), ""))
            .unwrap();
        let v = Values::from_ports(&l);
        let mut w = ByteWriter::default();
        v.write_to(&mut w);
        let mut back = Values::from_ports(&l);
        back.real[1] = 0.0;
        back.read_from(&mut ByteReader::new(&w.buf)).unwrap();
        assert!(back.real[2].is_nan());
        assert_eq!(back.binary[0], vec![1, 2, 3]);
        assert_eq!(back.string[0], "ä");
        let cut = &w.buf[..w.buf.len() - 1];
        assert_eq!(
            back.read_from(&mut ByteReader::new(cut)),
            Err(StateError::Truncated)
        );
    }
}
