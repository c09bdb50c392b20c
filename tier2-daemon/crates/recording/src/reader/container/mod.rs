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

mod chunk;
mod cursor;
mod format;
#[cfg(test)]
mod tests;

use chunk::{chunk_prefix, decompress, parse_chunk, plausible_chunk};
use cursor::{record_at, Cursor};
use format::{op, CHUNK_FIXED, MESSAGE_FIXED, RECORD_PREFIX};
pub use format::{MAGIC, MAX_CHUNK_BYTES, MAX_RATIO, RATIO_FLOOR_BYTES};

/// What was skipped while reading.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Damage {
    /// Chunks not used: inconsistent header, beyond the size caps, not decompressing to their
    /// declared size, or a CRC mismatch.
    pub chunks: usize,
    /// Records not used: a length past the end of the file, an opcode that is no record, a
    /// message naming no known channel, a record that does not parse.
    pub records: usize,
    /// Messages on a wanted channel whose payload is not that channel's message.
    pub messages: usize,
    /// Bytes of the file passed over (skipped chunks, and the gaps resynchronised across).
    pub bytes: u64,
    /// The file ends inside a record (a recording cut short).
    pub truncated: bool,
}

impl Damage {
    /// Nothing was skipped.
    pub fn is_none(&self) -> bool {
        *self == Damage::default()
    }
}

impl std::fmt::Display for Damage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "skipped {} damaged chunks, {} records and {} messages ({} bytes)",
            self.chunks, self.records, self.messages, self.bytes
        )?;
        if self.truncated {
            f.write_str("; the file is cut short")?;
        }
        Ok(())
    }
}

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
