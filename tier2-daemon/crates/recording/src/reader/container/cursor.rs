//! Little-endian fields off a byte slice, every read checked against the bytes present, and
//! the record framing (opcode, u64 LE length, content; MCAP spec, "Records").

use std::collections::BTreeMap;

/// Little-endian fields off a byte slice; every read checks the bytes are there.
pub(super) struct Cursor<'a> {
    pub(super) bytes: &'a [u8],
    pub(super) pos: usize,
}

impl<'a> Cursor<'a> {
    pub(super) fn new(bytes: &'a [u8]) -> Cursor<'a> {
        Cursor { bytes, pos: 0 }
    }

    pub(super) fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let end = self.pos.checked_add(n)?;
        let s = self.bytes.get(self.pos..end)?;
        self.pos = end;
        Some(s)
    }

    pub(super) fn u16(&mut self) -> Option<u16> {
        Some(u16::from_le_bytes(self.take(2)?.try_into().ok()?))
    }

    pub(super) fn u32(&mut self) -> Option<u32> {
        Some(u32::from_le_bytes(self.take(4)?.try_into().ok()?))
    }

    pub(super) fn u64(&mut self) -> Option<u64> {
        Some(u64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }

    /// A u32-length-prefixed UTF-8 string.
    pub(super) fn string(&mut self) -> Option<&'a str> {
        let n = usize::try_from(self.u32()?).ok()?;
        std::str::from_utf8(self.take(n)?).ok()
    }

    /// A u32-length-prefixed byte array.
    pub(super) fn bytes(&mut self) -> Option<&'a [u8]> {
        let n = usize::try_from(self.u32()?).ok()?;
        self.take(n)
    }

    /// A map of strings: its u32 byte length, then key, value pairs filling it exactly.
    pub(super) fn map(&mut self) -> Option<BTreeMap<String, String>> {
        let mut inner = Cursor::new(self.bytes()?);
        let mut out = BTreeMap::new();
        while inner.pos < inner.bytes.len() {
            let key = inner.string()?;
            out.insert(key.to_string(), inner.string()?.to_string());
        }
        Some(out)
    }

    pub(super) fn at_end(&self) -> bool {
        self.pos == self.bytes.len()
    }

    pub(super) fn rest(&mut self) -> &'a [u8] {
        let s = &self.bytes[self.pos.min(self.bytes.len())..];
        self.pos = self.bytes.len();
        s
    }
}

/// A record at `pos` of `bytes`: its opcode and content, if its length fits what is there.
pub(super) fn record_at(bytes: &[u8], pos: usize) -> Option<(u8, &[u8])> {
    let mut c = Cursor::new(bytes.get(pos..)?);
    let opcode = c.take(1)?[0];
    let len = usize::try_from(c.u64()?).ok()?;
    Some((opcode, c.take(len)?))
}
