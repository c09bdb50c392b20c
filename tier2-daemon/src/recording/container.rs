//! The MCAP container, record by record, trusting no length it has not checked against the
//! bytes present (MCAP spec, mcap.dev/spec: magic, then records of an opcode byte, a u64 LE
//! content length and the content; chunks hold compressed runs of records).
//!
//! A damaged record is skipped and counted. A chunk is decompressed only when its declared
//! sizes fit the file and the caps below, into exactly its declared size, and used only when
//! its CRC (if written) matches; a length pointing past the file (a flipped bit, or a file cut
//! short) makes the walker look for the next chunk whose header is self-consistent, so what
//! follows the damage is read too.

use std::collections::{BTreeMap, HashMap};

use super::Damage;

/// The MCAP magic, at the start and at the end of a file.
pub const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// Record opcodes (MCAP spec, "Records").
mod op {
    pub const HEADER: u8 = 0x01;
    pub const FOOTER: u8 = 0x02;
    pub const SCHEMA: u8 = 0x03;
    pub const CHANNEL: u8 = 0x04;
    pub const MESSAGE: u8 = 0x05;
    pub const CHUNK: u8 = 0x06;
    pub const MESSAGE_INDEX: u8 = 0x07;
    pub const METADATA: u8 = 0x0C;
    pub const DATA_END: u8 = 0x0F;
    /// 0x80..=0xFF are private records (skipped); 0x10..=0x7F are reserved.
    pub const LAST_DEFINED: u8 = 0x0F;
    pub const FIRST_PRIVATE: u8 = 0x80;
}

/// Opcode + length.
const RECORD_PREFIX: usize = 9;
/// A chunk's fixed fields: start and end time, uncompressed size, CRC, the compression
/// string's length, the records' length (the compression string comes between).
const CHUNK_FIXED: usize = 8 + 8 + 8 + 4 + 4 + 8;
/// A message's fixed fields: channel, sequence, log and publish time.
const MESSAGE_FIXED: usize = 2 + 4 + 8 + 8;

/// Largest decompressed chunk accepted, bytes. tier2 closes chunks at 1 MiB
/// (`record::open_writer`); other writers' defaults are about as large.
pub const MAX_CHUNK_BYTES: u64 = 64 << 20;
/// Largest decompression ratio accepted above [`RATIO_FLOOR_BYTES`]. tier2's JSON compresses
/// about 10:1 with zstd level 1; a chunk claiming more than this is a decompression bomb.
pub const MAX_RATIO: u64 = 256;
/// Below this decompressed size a chunk's ratio is not checked (tiny chunks compress poorly
/// but cannot do harm).
pub const RATIO_FLOOR_BYTES: u64 = 1 << 20;

/// A schema record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Schema {
    /// Its id in the file.
    pub id: u16,
    /// Its name (tier2: `etextile.NAME`).
    pub name: String,
    /// Its encoding (tier2: `jsonschema`).
    pub encoding: String,
    /// The schema itself.
    pub data: Vec<u8>,
}

/// A channel record, with its schema if that was read before it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Channel {
    /// Its id in the file.
    pub id: u16,
    /// Its topic.
    pub topic: String,
    /// Its messages' encoding (tier2: `json`).
    pub message_encoding: String,
    /// Its metadata.
    pub metadata: BTreeMap<String, String>,
    /// Its schema; `None` for schema id 0, or a schema record that was lost.
    pub schema: Option<Schema>,
}

/// One message as stored: its channel, the writer's sequence number, its times.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RawMessage<'a> {
    /// The channel's topic.
    pub topic: &'a str,
    /// The channel.
    pub channel: &'a Channel,
    /// Sequence number.
    pub sequence: u32,
    /// Log time, ns.
    pub log_time: u64,
    /// Publish time, ns.
    pub publish_time: u64,
    /// Payload.
    pub data: &'a [u8],
}

/// What [`walk`] hands on: every readable message, and the metadata records (which `recover`
/// copies). A closure taking a [`RawMessage`] is a visitor of the messages only.
pub trait Visitor {
    /// A message, in file order.
    fn message(&mut self, message: RawMessage<'_>);
    /// A metadata record of the data section.
    fn metadata(&mut self, _name: &str, _entries: &BTreeMap<String, String>) {}
}

impl<F: FnMut(RawMessage<'_>)> Visitor for F {
    fn message(&mut self, message: RawMessage<'_>) {
        self(message)
    }
}

/// Little-endian fields off a byte slice; every read checks the bytes are there.
struct Cursor<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Cursor<'a> {
    fn new(bytes: &'a [u8]) -> Cursor<'a> {
        Cursor { bytes, pos: 0 }
    }

    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let end = self.pos.checked_add(n)?;
        let s = self.bytes.get(self.pos..end)?;
        self.pos = end;
        Some(s)
    }

    fn u16(&mut self) -> Option<u16> {
        Some(u16::from_le_bytes(self.take(2)?.try_into().ok()?))
    }

    fn u32(&mut self) -> Option<u32> {
        Some(u32::from_le_bytes(self.take(4)?.try_into().ok()?))
    }

    fn u64(&mut self) -> Option<u64> {
        Some(u64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }

    /// A u32-length-prefixed UTF-8 string.
    fn string(&mut self) -> Option<&'a str> {
        let n = usize::try_from(self.u32()?).ok()?;
        std::str::from_utf8(self.take(n)?).ok()
    }

    /// A u32-length-prefixed byte array.
    fn bytes(&mut self) -> Option<&'a [u8]> {
        let n = usize::try_from(self.u32()?).ok()?;
        self.take(n)
    }

    /// A map of strings: its u32 byte length, then key, value pairs filling it exactly.
    fn map(&mut self) -> Option<BTreeMap<String, String>> {
        let mut inner = Cursor::new(self.bytes()?);
        let mut out = BTreeMap::new();
        while inner.pos < inner.bytes.len() {
            let key = inner.string()?;
            out.insert(key.to_string(), inner.string()?.to_string());
        }
        Some(out)
    }

    fn at_end(&self) -> bool {
        self.pos == self.bytes.len()
    }

    fn rest(&mut self) -> &'a [u8] {
        let s = &self.bytes[self.pos.min(self.bytes.len())..];
        self.pos = self.bytes.len();
        s
    }
}

/// A record at `pos` of `bytes`: its opcode and content, if its length fits what is there.
fn record_at(bytes: &[u8], pos: usize) -> Option<(u8, &[u8])> {
    let mut c = Cursor::new(bytes.get(pos..)?);
    let opcode = c.take(1)?[0];
    let len = usize::try_from(c.u64()?).ok()?;
    Some((opcode, c.take(len)?))
}

/// A chunk's header fields and its compressed records.
struct Chunk<'a> {
    uncompressed_size: u64,
    uncompressed_crc: u32,
    compression: &'a str,
    records: &'a [u8],
}

/// Why a chunk was not used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum ChunkFault {
    /// Its header does not parse or is inconsistent.
    Header,
    /// A compression other than none, zstd, lz4.
    Compression,
    /// Declares more than [`MAX_CHUNK_BYTES`] or more than [`MAX_RATIO`] × its compressed size.
    TooLarge,
    /// Does not decompress to its declared size.
    Decompression,
    /// Its CRC does not match.
    Crc,
}

fn parse_chunk(content: &[u8]) -> Result<Chunk<'_>, ChunkFault> {
    let mut c = Cursor::new(content);
    let header = (|| {
        let _start = c.u64()?;
        let _end = c.u64()?;
        let uncompressed_size = c.u64()?;
        let uncompressed_crc = c.u32()?;
        let compression = c.string()?;
        let len = usize::try_from(c.u64()?).ok()?;
        let records = c.take(len)?;
        // The records fill the rest of the chunk exactly.
        (c.pos == content.len()).then_some(Chunk {
            uncompressed_size,
            uncompressed_crc,
            compression,
            records,
        })
    })()
    .ok_or(ChunkFault::Header)?;
    if !matches!(header.compression, "" | "zstd" | "lz4") {
        return Err(ChunkFault::Compression);
    }
    let size = header.uncompressed_size;
    let ratio_cap = (header.records.len() as u64).saturating_mul(MAX_RATIO);
    if size > MAX_CHUNK_BYTES || (size > RATIO_FLOOR_BYTES && size > ratio_cap) {
        return Err(ChunkFault::TooLarge);
    }
    if header.compression.is_empty() && size != header.records.len() as u64 {
        return Err(ChunkFault::Header);
    }
    Ok(header)
}

/// The chunk's records, decompressed into exactly the declared size (bounded by
/// [`parse_chunk`]'s caps) and checked against the CRC.
fn decompress(chunk: &Chunk<'_>) -> Result<Vec<u8>, ChunkFault> {
    use std::io::Read as _;
    let size = chunk.uncompressed_size as usize;
    let out = match chunk.compression {
        "" => chunk.records.to_vec(),
        "zstd" => zstd::bulk::Decompressor::new()
            .and_then(|mut d| d.decompress(chunk.records, size))
            .map_err(|_| ChunkFault::Decompression)?,
        _ => {
            let mut out = Vec::with_capacity(size);
            let decoder =
                lz4::Decoder::new(chunk.records).map_err(|_| ChunkFault::Decompression)?;
            // One byte more than declared shows a chunk that holds more.
            decoder
                .take(size as u64 + 1)
                .read_to_end(&mut out)
                .map_err(|_| ChunkFault::Decompression)?;
            out
        }
    };
    if out.len() != size {
        return Err(ChunkFault::Decompression);
    }
    if chunk.uncompressed_crc != 0 && crc32fast::hash(&out) != chunk.uncompressed_crc {
        return Err(ChunkFault::Crc);
    }
    Ok(out)
}

/// The records of a chunk at `pos` whose length runs past the end of `bytes` (a file cut
/// short, or a damaged length), decompressed from the bytes present: the whole chunk if its
/// CRC then matches, else the complete records of what decompresses (streams decompress in
/// order), within the size caps. `None` if no chunk header is there.
fn chunk_prefix(bytes: &[u8], pos: usize) -> Option<Vec<u8>> {
    use std::io::Read as _;
    let mut c = Cursor::new(bytes.get(pos..)?);
    if c.take(1)?[0] != op::CHUNK {
        return None;
    }
    let _len = c.u64()?;
    let (_start, _end) = (c.u64()?, c.u64()?);
    let (size, crc) = (c.u64()?, c.u32()?);
    let compression = c.string()?;
    let _claimed = c.u64()?;
    let present = c.rest();
    let ratio_cap = (present.len() as u64).saturating_mul(MAX_RATIO);
    if size > MAX_CHUNK_BYTES || (size > RATIO_FLOOR_BYTES && size > ratio_cap) {
        return None;
    }
    let mut out = Vec::new();
    // A read error ends the stream; what was decompressed before it is kept.
    let _ = match compression {
        "" => {
            out.extend_from_slice(&present[..present.len().min(size as usize)]);
            Ok(0)
        }
        "zstd" => zstd::stream::read::Decoder::with_buffer(present)
            .ok()?
            .take(size)
            .read_to_end(&mut out),
        "lz4" => lz4::Decoder::new(present)
            .ok()?
            .take(size)
            .read_to_end(&mut out),
        _ => return None,
    };
    if out.len() as u64 == size && crc != 0 && crc32fast::hash(&out) != crc {
        return None;
    }
    Some(out)
}

/// Whether a chunk could start at `pos`: its header is self-consistent and fits the file
/// (the resynchronisation test; decompression and the CRC then confirm it).
fn plausible_chunk(bytes: &[u8], pos: usize) -> bool {
    match record_at(bytes, pos) {
        Some((op::CHUNK, content)) => parse_chunk(content).is_ok(),
        _ => false,
    }
}

/// Schemas and channels by id, from their records wherever they are.
#[derive(Debug, Default)]
struct Channels {
    schemas: HashMap<u16, Schema>,
    channels: HashMap<u16, Channel>,
}

impl Channels {
    /// Adds a schema record; `false` if it does not parse to its end. Like [`Channels::add`]
    /// for `fallback`.
    fn add_schema(&mut self, content: &[u8], fallback: bool) -> bool {
        let mut c = Cursor::new(content);
        let parsed = (|| {
            let schema = Schema {
                id: c.u16()?,
                name: c.string()?.to_string(),
                encoding: c.string()?.to_string(),
                data: c.bytes()?.to_vec(),
            };
            c.at_end().then_some(schema)
        })();
        let Some(schema) = parsed else {
            return false;
        };
        if !fallback || !self.schemas.contains_key(&schema.id) {
            self.schemas.insert(schema.id, schema);
        }
        true
    }

    /// Adds a channel record; `false` if it does not parse to its end. A data-section record
    /// replaces what the summary said (`fallback`: a summary record, kept only for unknown ids).
    fn add(&mut self, content: &[u8], fallback: bool) -> bool {
        let mut c = Cursor::new(content);
        let parsed = (|| {
            let (id, schema) = (c.u16()?, c.u16()?);
            let channel = Channel {
                id,
                topic: c.string()?.to_string(),
                message_encoding: c.string()?.to_string(),
                metadata: c.map()?,
                schema: self.schemas.get(&schema).cloned(),
            };
            c.at_end().then_some(channel)
        })();
        let Some(channel) = parsed else {
            return false;
        };
        if !fallback || !self.channels.contains_key(&channel.id) {
            self.channels.insert(channel.id, channel);
        }
        true
    }
}

/// The summary section's schema and channel records, through the footer, if the file has an intact one:
/// messages whose chunk held their channel record are still placed after that chunk is lost.
fn summary_channels(bytes: &[u8], channels: &mut Channels) {
    // Footer record (opcode, length 20, summary start, summary offset start, CRC) + magic.
    const FOOTER_LEN: usize = RECORD_PREFIX + 20;
    let Some(footer_pos) = bytes.len().checked_sub(FOOTER_LEN + MAGIC.len()) else {
        return;
    };
    if !bytes.ends_with(MAGIC) {
        return;
    }
    let Some((op::FOOTER, content)) = record_at(bytes, footer_pos) else {
        return;
    };
    let mut c = Cursor::new(content);
    let (Some(start), Some(_offsets)) = (c.u64(), c.u64()) else {
        return;
    };
    let Ok(start) = usize::try_from(start) else {
        return;
    };
    if start < MAGIC.len() || start >= footer_pos {
        return;
    }
    // Its CRC is not required: a lost chunk may have held the only other copy of a channel,
    // and the records are bounds-checked like any. A damaged topic then names no channel the
    // readers want, or one whose messages name another sensor or filter, which they refuse;
    // channel records in the data section replace these.
    let mut pos = start;
    while pos < footer_pos {
        let Some((opcode, content)) = record_at(&bytes[..footer_pos], pos) else {
            return;
        };
        match opcode {
            op::SCHEMA => _ = channels.add_schema(content, true),
            op::CHANNEL => _ = channels.add(content, true),
            _ => {}
        }
        pos += RECORD_PREFIX + content.len();
    }
}

/// Hands `each` every message (and metadata record) of the MCAP file `bytes` that can be read,
/// in file order; returns what was skipped. `bytes` must start with [`MAGIC`] (the caller
/// checks, to name the file in its error).
pub fn walk(bytes: &[u8], each: &mut dyn Visitor) -> Damage {
    let mut damage = Damage::default();
    let mut channels = Channels::default();
    summary_channels(bytes, &mut channels);
    let mut pos = MAGIC.len();
    let mut in_summary = false;
    while pos < bytes.len() {
        // A record whose content is a self-consistent chunk is one whose opcode was damaged
        // (a chunk read as an index would be lost without a trace); its CRC confirms it.
        let record = record_at(bytes, pos).map(|(opcode, content)| {
            if opcode != op::CHUNK && parse_chunk(content).is_ok() {
                damage.records += 1;
                (op::CHUNK, content)
            } else {
                (opcode, content)
            }
        });
        let good = match record {
            // A length past the end: the file was cut short here, or a length is damaged.
            None => false,
            Some((op::SCHEMA, content)) => {
                if !channels.add_schema(content, in_summary) {
                    damage.records += 1;
                }
                true
            }
            Some((op::CHANNEL, content)) => {
                if !channels.add(content, in_summary) {
                    damage.records += 1;
                }
                true
            }
            Some((op::METADATA, content)) if !in_summary => {
                let mut c = Cursor::new(content);
                match (c.string(), c.map()) {
                    (Some(name), Some(entries)) if c.at_end() => each.metadata(name, &entries),
                    _ => damage.records += 1,
                }
                true
            }
            Some((op::MESSAGE, content)) => {
                if !message(content, &channels, each) {
                    damage.records += 1;
                }
                true
            }
            Some((op::CHUNK, content)) => match parse_chunk(content).and_then(|c| decompress(&c)) {
                Ok(records) => {
                    chunk_records(&records, &mut channels, each, &mut damage);
                    true
                }
                Err(_) => {
                    damage.chunks += 1;
                    false
                }
            },
            // The data section's end (its CRC only): the summary follows, whose records are
            // walked like any (it repeats the channels; its indexes are skipped).
            Some((op::DATA_END, content)) if content.len() == 4 => {
                in_summary = true;
                true
            }
            // The footer: the file's end, if only the closing magic follows it.
            Some((op::FOOTER, content))
                if content.len() == 20
                    && pos + RECORD_PREFIX + 20 + MAGIC.len() == bytes.len()
                    && bytes.ends_with(MAGIC) =>
            {
                return damage;
            }
            // A data end or footer of the wrong size or place: a damaged opcode.
            Some((op::DATA_END | op::FOOTER, _)) => {
                damage.records += 1;
                false
            }
            // A message index whose length disagrees with its own array: a damaged length,
            // which may hide the next chunk inside its claimed extent.
            Some((op::MESSAGE_INDEX, content)) if !message_index_consistent(content) => {
                damage.records += 1;
                false
            }
            // Not a record: damage.
            Some((o, _)) if o == 0 || (o > op::LAST_DEFINED && o < op::FIRST_PRIVATE) => {
                damage.records += 1;
                false
            }
            // Header, schema, indexes, attachments, statistics, metadata, private records.
            Some(_) => true,
        };
        // A record other than a chunk (whose CRC vouches for its length) claiming an extent
        // in which a chunk starts: its length is damaged and would hide that chunk.
        let hidden = match record {
            Some((opcode, content)) if good && opcode != op::CHUNK => {
                resync_before(bytes, pos + 1, pos + RECORD_PREFIX + content.len())
            }
            _ => None,
        };
        if let Some(next) = hidden {
            damage.records += 1;
            damage.bytes += (next - pos) as u64;
            pos = next;
            continue;
        }
        match (good, record) {
            (true, Some((_, content))) => pos += RECORD_PREFIX + content.len(),
            // Continue at the next plausible chunk (a damaged length may have hidden it
            // inside this record's claimed extent), or stop.
            _ => {
                if record.is_none() {
                    // A chunk running past the end: what of it is there.
                    if let Some(records) = chunk_prefix(bytes, pos) {
                        chunk_records(&records, &mut channels, each, &mut damage);
                    }
                }
                match resync(bytes, pos + 1) {
                    Some(next) => {
                        if record.is_none() {
                            damage.records += 1;
                        }
                        damage.bytes += (next - pos) as u64;
                        pos = next;
                    }
                    None => {
                        damage.truncated |= record.is_none();
                        damage.bytes += (bytes.len() - pos) as u64;
                        break;
                    }
                }
            }
        }
    }
    damage
}

/// Whether a message index's content is exactly its channel id, its array's byte length and
/// that array of (time, offset) pairs.
fn message_index_consistent(content: &[u8]) -> bool {
    let Some(array) = content.get(2..6) else {
        return false;
    };
    let n = u32::from_le_bytes([array[0], array[1], array[2], array[3]]) as usize;
    n % 16 == 0 && content.len() == 6 + n
}

/// The next position at or after `from` where a plausible chunk starts.
fn resync(bytes: &[u8], from: usize) -> Option<usize> {
    resync_before(bytes, from, bytes.len())
}

/// The first position in `from..to` where a plausible chunk starts.
fn resync_before(bytes: &[u8], from: usize, to: usize) -> Option<usize> {
    let last = bytes.len().saturating_sub(RECORD_PREFIX + CHUNK_FIXED);
    (from..to.min(last))
        .filter(|&i| bytes[i] == op::CHUNK)
        .find(|&i| plausible_chunk(bytes, i))
}

/// The records inside a decompressed chunk. The CRC matched (or none was written), so a bad
/// record here was written so: it and the rest of the chunk are skipped.
fn chunk_records(
    records: &[u8],
    channels: &mut Channels,
    each: &mut dyn Visitor,
    damage: &mut Damage,
) {
    let mut pos = 0;
    while pos < records.len() {
        let Some((opcode, content)) = record_at(records, pos) else {
            damage.records += 1;
            return;
        };
        let ok = match opcode {
            op::SCHEMA => channels.add_schema(content, false),
            op::CHANNEL => channels.add(content, false),
            op::MESSAGE => message(content, channels, each),
            op::HEADER => true,
            o => o >= op::FIRST_PRIVATE,
        };
        if !ok {
            damage.records += 1;
        }
        pos += RECORD_PREFIX + content.len();
    }
}

/// One message record; `false` if it does not parse or names no known channel.
fn message(content: &[u8], channels: &Channels, each: &mut dyn Visitor) -> bool {
    if content.len() < MESSAGE_FIXED {
        return false;
    }
    let mut c = Cursor::new(content);
    let (Some(channel), Some(sequence), Some(log_time), Some(publish_time)) =
        (c.u16(), c.u32(), c.u64(), c.u64())
    else {
        return false;
    };
    let Some(channel) = channels.channels.get(&channel) else {
        return false;
    };
    each.message(RawMessage {
        topic: &channel.topic,
        channel,
        sequence,
        log_time,
        publish_time,
        data: c.rest(),
    });
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A recording written by the mcap crate itself (zstd chunks, as `tier2 run` writes).
    fn written(messages: usize, compression: Option<mcap::Compression>) -> Vec<u8> {
        let mut out = std::io::Cursor::new(Vec::new());
        let mut w = mcap::WriteOptions::new()
            .compression(compression)
            .chunk_size(Some(4096))
            .create(&mut out)
            .unwrap();
        let a = w.add_channel(0, "/a", "json", &Default::default()).unwrap();
        let b = w.add_channel(0, "/b", "json", &Default::default()).unwrap();
        for i in 0..messages {
            let header = mcap::records::MessageHeader {
                channel_id: if i % 3 == 0 { b } else { a },
                sequence: i as u32,
                log_time: i as u64 * 1000,
                publish_time: i as u64 * 1000,
            };
            w.write_to_known_channel(&header, format!("{{\"i\":{i}}}").as_bytes())
                .unwrap();
        }
        w.finish().unwrap();
        drop(w);
        out.into_inner()
    }

    /// Topic, sequence, log time, payload.
    type Stored = (String, u32, u64, Vec<u8>);

    fn read_all(bytes: &[u8]) -> (Vec<Stored>, Damage) {
        let mut got = Vec::new();
        let damage = walk(bytes, &mut |m: RawMessage<'_>| {
            got.push((m.topic.to_string(), m.sequence, m.log_time, m.data.to_vec()))
        });
        (got, damage)
    }

    #[test]
    fn reads_what_the_mcap_crate_writes() {
        for compression in [
            None,
            Some(mcap::Compression::Zstd),
            Some(mcap::Compression::Lz4),
        ] {
            let bytes = written(2000, compression);
            let (got, damage) = read_all(&bytes);
            assert_eq!(damage, Damage::default(), "{compression:?}");
            // The mcap crate's own reader agrees message for message.
            let theirs: Vec<Stored> = mcap::MessageStream::new(&bytes)
                .unwrap()
                .map(|m| {
                    let m = m.unwrap();
                    (
                        m.channel.topic.clone(),
                        m.sequence,
                        m.log_time,
                        m.data.to_vec(),
                    )
                })
                .collect();
            assert_eq!(got, theirs, "{compression:?}");
            assert_eq!(got.len(), 2000);
        }
    }

    /// Where the chunk records of a good file start.
    fn chunk_starts(bytes: &[u8]) -> Vec<usize> {
        let mut out = Vec::new();
        let mut pos = MAGIC.len();
        while let Some((opcode, content)) = record_at(bytes, pos) {
            if opcode == op::CHUNK {
                out.push(pos);
            }
            pos += RECORD_PREFIX + content.len();
        }
        out
    }

    #[test]
    fn a_damaged_chunk_is_skipped_and_the_rest_read() {
        let bytes = written(2000, Some(mcap::Compression::Zstd));
        let (good, _) = read_all(&bytes);
        let chunks = chunk_starts(&bytes);
        assert!(chunks.len() > 10, "{}", chunks.len());
        // Flip a bit in the middle of the third chunk's compressed records: that chunk is
        // lost, the others read.
        let (_, content) = record_at(&bytes, chunks[2]).unwrap();
        let mut bad = bytes.clone();
        bad[chunks[2] + RECORD_PREFIX + content.len() / 2] ^= 0x10;
        let (got, damage) = read_all(&bad);
        assert_eq!((damage.chunks, damage.records), (1, 0), "{damage:?}");
        let per_chunk = good.len() / chunks.len();
        assert!(
            got.len() < good.len() && got.len() + 2 * per_chunk > good.len(),
            "{} of {}",
            got.len(),
            good.len()
        );
        assert!(got.iter().all(|m| good.contains(m)));
        assert_eq!(got.last(), good.last());
    }

    #[test]
    fn a_length_past_the_end_resyncs_at_the_next_chunk() {
        let bytes = written(2000, Some(mcap::Compression::Zstd));
        let (good, _) = read_all(&bytes);
        // The first chunk's length field: its top byte set says 2^56 bytes follow.
        let first_chunk = chunk_starts(&bytes)[0];
        let mut bad = bytes.clone();
        bad[first_chunk + 8] = 0x34;
        let (got, damage) = read_all(&bad);
        assert_eq!(
            (damage.records, damage.chunks, damage.truncated),
            (1, 0, false)
        );
        // The chunk itself is decompressed from the bytes present (its CRC matches), then
        // the walk resyncs at the next: nothing is lost.
        assert_eq!(got, good);
        // With the chunk's compressed bytes damaged too, only its messages are gone.
        let (_, content) = record_at(&bytes, first_chunk).unwrap();
        bad[first_chunk + RECORD_PREFIX + content.len() / 2] ^= 0x01;
        let (got, damage) = read_all(&bad);
        assert_eq!(damage.records, 1, "{damage:?}");
        assert!(got.len() > good.len() * 3 / 4 && got.len() < good.len());
        assert_eq!(got.last(), good.last());
    }

    #[test]
    fn a_file_cut_short_keeps_the_complete_chunks() {
        let bytes = written(2000, Some(mcap::Compression::Zstd));
        let (good, _) = read_all(&bytes);
        let chunks = chunk_starts(&bytes);
        let middle = chunks[chunks.len() / 2] + 50;
        for cut in [9, 100, middle, chunks[chunks.len() - 1] + 50] {
            let (got, damage) = read_all(&bytes[..cut]);
            assert_eq!(&good[..got.len()], &got[..], "cut at {cut}");
            assert!(damage.truncated, "cut at {cut}: {damage:?}");
        }
        // Cut in the summary: every message is read.
        let (got, _) = read_all(&bytes[..bytes.len() - 40]);
        assert_eq!(got, good);
        let (got, _) = read_all(&bytes[..middle]);
        assert!(got.len() > 500, "{}", got.len());
    }

    /// Every top-level record of a good file: (position, opcode, content length).
    fn top_level_records(bytes: &[u8]) -> Vec<(usize, u8, usize)> {
        let mut out = Vec::new();
        let mut pos = MAGIC.len();
        while let Some((opcode, content)) = record_at(bytes, pos) {
            out.push((pos, opcode, content.len()));
            pos += RECORD_PREFIX + content.len();
        }
        out
    }

    /// One flipped bit in any record's length field (the header, a chunk, a message index, the
    /// data end, a summary record, the footer) loses at most that record's own messages: a
    /// length grown to cover what follows must not hide the next chunk. Every bit of every
    /// length field of a file of 40 chunks is tried.
    #[test]
    fn a_flipped_length_bit_loses_at_most_its_own_record() {
        let bytes = written(2000, Some(mcap::Compression::Zstd));
        let (good, _) = read_all(&bytes);
        let records = top_level_records(&bytes);
        // Messages per chunk, in file order.
        let mut channels = Channels::default();
        let mut most = 0;
        for &(pos, _, len) in records.iter().filter(|r| r.1 == op::CHUNK) {
            let content = &bytes[pos + RECORD_PREFIX..pos + RECORD_PREFIX + len];
            let mut n = 0;
            let records = decompress(&parse_chunk(content).unwrap()).unwrap();
            chunk_records(
                &records,
                &mut channels,
                &mut |_: RawMessage<'_>| n += 1,
                &mut Damage::default(),
            );
            most = most.max(n);
        }
        assert!(most > 0 && most < 200, "{most} messages in a chunk");
        let mut failures = Vec::new();
        for &(pos, opcode, _) in &records {
            for bit in 0..64 {
                let mut bad = bytes.clone();
                bad[pos + 1 + bit / 8] ^= 1 << (bit % 8);
                // `written` numbers its messages 0.., so a message's sequence is its index.
                let (got, _) = read_all(&bad);
                let allowed = if opcode == op::CHUNK { most } else { 0 };
                if got.len() + allowed < good.len()
                    || got.iter().any(|m| good.get(m.1 as usize) != Some(m))
                {
                    failures.push((pos, opcode, bit, good.len() - got.len()));
                }
            }
        }
        assert!(
            failures.is_empty(),
            "{} of {} flips lost more (position, opcode, bit, lost): {:?}",
            failures.len(),
            records.len() * 64,
            &failures[..failures.len().min(20)]
        );
    }

    /// An uncompressed chunk holding one message record.
    fn chunk(uncompressed_size: u64, compression: &str, records: &[u8]) -> Vec<u8> {
        let mut content = Vec::new();
        content.extend_from_slice(&0u64.to_le_bytes());
        content.extend_from_slice(&0u64.to_le_bytes());
        content.extend_from_slice(&uncompressed_size.to_le_bytes());
        content.extend_from_slice(&0u32.to_le_bytes());
        content.extend_from_slice(&(compression.len() as u32).to_le_bytes());
        content.extend_from_slice(compression.as_bytes());
        content.extend_from_slice(&(records.len() as u64).to_le_bytes());
        content.extend_from_slice(records);
        let mut out = vec![op::CHUNK];
        out.extend_from_slice(&(content.len() as u64).to_le_bytes());
        out.extend_from_slice(&content);
        out
    }

    #[test]
    fn decompression_bombs_are_refused_before_allocating() {
        // 100 MiB of zeros compress to a few kilobytes: over the per-chunk cap.
        let zeros = vec![0u8; 100 << 20];
        let packed = zstd::bulk::compress(&zeros, 1).unwrap();
        let mut file = MAGIC.to_vec();
        file.extend(chunk(zeros.len() as u64, "zstd", &packed));
        let (got, damage) = read_all(&file);
        assert!(got.is_empty());
        assert_eq!(damage.chunks, 1);
        assert_eq!(parse_chunk(&file[17..]).err(), Some(ChunkFault::TooLarge));
        // 8 MiB (under the cap) but 1000:1: over the ratio.
        let packed = zstd::bulk::compress(&zeros[..8 << 20], 1).unwrap();
        assert!(packed.len() * 256 < 8 << 20);
        assert_eq!(
            parse_chunk(&chunk(8 << 20, "zstd", &packed)[9..]).err(),
            Some(ChunkFault::TooLarge)
        );
        // A chunk that lies about its size (says 10 bytes, holds 100 KiB) is refused.
        let packed = zstd::bulk::compress(&zeros[..100 << 10], 1).unwrap();
        let c = chunk(10, "zstd", &packed);
        let parsed = parse_chunk(&c[9..]).unwrap();
        assert_eq!(decompress(&parsed).err(), Some(ChunkFault::Decompression));
        // An unknown compression.
        assert_eq!(
            parse_chunk(&chunk(3, "gzip", b"abc")[9..]).err(),
            Some(ChunkFault::Compression)
        );
    }
}
