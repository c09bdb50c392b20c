//! `tier2 recover IN OUT`: turn a recording cut short (a daemon killed with SIGKILL, a lost
//! power supply) into a complete, indexed MCAP file that Foxglove and other indexed readers open.
//!
//! Why a recovery command rather than a writer whose files need none: an indexed reader finds
//! messages through the summary at the end of the file, which only a finished writer can write;
//! a killed writer also leaves its open chunk with a placeholder length (`u64::MAX`), which makes
//! indexed readers give up on the whole file. Streaming readers already read a killed file's
//! closed chunks; `recover` rewrites those (and any complete records after them) with a summary,
//! as `mcap recover` does, and stops at the first record that the bytes present do not hold.
//!
//! Lengths are never trusted: a record is taken only when its length fits the bytes left, a
//! chunk only when its declared decompressed size is plausible for its compressed size, and a
//! chunk that fails to decompress or parse is skipped (and counted), not fatal.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

use anyhow::{bail, Context, Result};
use mcap::records::Record;

use crate::commands::run::MCAP_MAGIC;
use crate::output::Output;

/// Largest decompressed chunk accepted (the daemon's chunks are ≤ 1 MiB).
pub const MAX_CHUNK_BYTES: u64 = 256 << 20;
/// Largest decompressed/compressed ratio accepted for a chunk (zstd's practical ceiling on
/// JSON is far below it).
pub const MAX_CHUNK_RATIO: u64 = 1024;

/// What a recovery found.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RecoverySummary {
    /// Messages written, per topic.
    pub messages: BTreeMap<String, u64>,
    /// Chunks read whole.
    pub chunks: u64,
    /// Chunks skipped (implausible size, failed decompression or parse).
    pub chunks_skipped: u64,
    /// Messages skipped (on a channel never defined).
    pub messages_skipped: u64,
    /// Why reading stopped before the end, if it did (a truncated tail).
    pub stopped: Option<String>,
}

impl RecoverySummary {
    /// Messages written, all topics.
    pub fn total(&self) -> u64 {
        self.messages.values().sum()
    }
}

struct Rewriter<W: Write + std::io::Seek> {
    writer: mcap::Writer<W>,
    /// Input schema id → output schema id.
    schemas: BTreeMap<u16, u16>,
    /// Input channel id → (output channel id, topic).
    channels: BTreeMap<u16, (u16, String)>,
    summary: RecoverySummary,
}

impl<W: Write + std::io::Seek> Rewriter<W> {
    /// Copy one record; chunk records are opened and their records copied.
    fn record(&mut self, record: Record<'_>) -> Result<()> {
        match record {
            Record::Schema { header, data } => {
                if let std::collections::btree_map::Entry::Vacant(e) = self.schemas.entry(header.id)
                {
                    let id = self
                        .writer
                        .add_schema(&header.name, &header.encoding, &data)
                        .context("cannot write a schema")?;
                    e.insert(id);
                }
            }
            Record::Channel(c) => {
                if self.channels.contains_key(&c.id) {
                    return Ok(());
                }
                let schema = match c.schema_id {
                    0 => 0,
                    id => match self.schemas.get(&id) {
                        Some(&s) => s,
                        None => return Ok(()),
                    },
                };
                let id = self
                    .writer
                    .add_channel(schema, &c.topic, &c.message_encoding, &c.metadata)
                    .context("cannot write a channel")?;
                self.channels.insert(c.id, (id, c.topic));
            }
            Record::Message { header, data } => {
                let Some((id, topic)) = self.channels.get(&header.channel_id) else {
                    self.summary.messages_skipped += 1;
                    return Ok(());
                };
                let out = mcap::records::MessageHeader {
                    channel_id: *id,
                    ..header
                };
                self.writer
                    .write_to_known_channel(&out, &data)
                    .context("cannot write a message")?;
                *self.summary.messages.entry(topic.clone()).or_default() += 1;
            }
            Record::Chunk { header, data } => {
                let plausible = header.uncompressed_size <= MAX_CHUNK_BYTES
                    && header.uncompressed_size
                        <= (data.len() as u64).saturating_mul(MAX_CHUNK_RATIO) + 4096;
                if !plausible {
                    self.summary.chunks_skipped += 1;
                    return Ok(());
                }
                let records: Vec<_> = match mcap::read::ChunkReader::new(header, &data) {
                    Ok(r) => r.collect(),
                    Err(_) => {
                        self.summary.chunks_skipped += 1;
                        return Ok(());
                    }
                };
                // All or nothing per chunk: a chunk that does not parse to its end is damaged.
                if records.iter().any(|r| r.is_err()) {
                    self.summary.chunks_skipped += 1;
                    return Ok(());
                }
                for r in records.into_iter().flatten() {
                    self.record(r)?;
                }
                self.summary.chunks += 1;
            }
            Record::Metadata(m) => self
                .writer
                .write_metadata(&m)
                .context("cannot write metadata")?,
            Record::Attachment { header, data, .. } => self
                .writer
                .attach(&mcap::Attachment {
                    log_time: header.log_time,
                    create_time: header.create_time,
                    name: header.name,
                    media_type: header.media_type,
                    data,
                })
                .context("cannot write an attachment")?,
            // The old summary, indexes and footer are rebuilt by the writer.
            _ => {}
        }
        Ok(())
    }
}

/// Recover `bytes` (an MCAP file, possibly cut short) into `out`.
pub fn recover_bytes<W: Write + std::io::Seek>(bytes: &[u8], out: W) -> Result<RecoverySummary> {
    if !bytes.starts_with(MCAP_MAGIC) {
        bail!("not an MCAP file (no MCAP magic at its start)");
    }
    let writer = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .compression_level(1)
        .compression_threads(0)
        .chunk_size(Some(1 << 20))
        .profile("")
        .library(concat!("tier2 ", env!("CARGO_PKG_VERSION"), " recover"))
        .create(out)
        .context("cannot start the recovered file")?;
    let mut rw = Rewriter {
        writer,
        schemas: BTreeMap::new(),
        channels: BTreeMap::new(),
        summary: RecoverySummary::default(),
    };
    // The linear reader limits every record to the bytes present.
    let reader = mcap::read::LinearReader::new_with_options(
        bytes,
        mcap::read::Options::IgnoreEndMagic.into(),
    )
    .context("not a readable MCAP file")?;
    for record in reader {
        match record {
            Ok(r) => rw.record(r)?,
            Err(e) => {
                rw.summary.stopped = Some(e.to_string());
                break;
            }
        }
    }
    rw.writer
        .finish()
        .context("cannot finish the recovered file")?;
    Ok(rw.summary)
}

/// `tier2 recover`: read `input`, write the recovered file to `output` (never in place).
pub fn recover(input: &Path, output: &Path) -> Result<RecoverySummary> {
    let same = std::fs::canonicalize(input)
        .ok()
        .is_some_and(|a| std::fs::canonicalize(output).ok().is_some_and(|b| a == b));
    if same {
        bail!("recover writes a new file: OUT must not be IN");
    }
    let bytes = std::fs::read(input).with_context(|| format!("cannot read {}", input.display()))?;
    // The MCAP writer seeks back to patch lengths, so the output is assembled in memory and
    // written through a safe output file.
    let mut buffer = std::io::Cursor::new(Vec::new());
    let summary =
        recover_bytes(&bytes, &mut buffer).with_context(|| format!("in {}", input.display()))?;
    let mut out = Output::create(output)?;
    out.write_all(buffer.get_ref())
        .with_context(|| format!("cannot write {}", output.display()))?;
    out.commit()?;
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A recording with two channels and `chunks` closed chunks, then an open one whose length
    /// is still the writer's placeholder — the bytes a SIGKILL leaves.
    fn killed_recording(chunks: usize) -> Vec<u8> {
        let mut w = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .create(std::io::Cursor::new(Vec::new()))
            .unwrap();
        let s = w.add_schema("etextile.X", "jsonschema", b"{}").unwrap();
        let a = w.add_channel(s, "/a", "json", &BTreeMap::new()).unwrap();
        let mut seq = 0;
        for _ in 0..=chunks {
            for _ in 0..10 {
                let h = mcap::records::MessageHeader {
                    channel_id: a,
                    sequence: seq,
                    log_time: u64::from(seq),
                    publish_time: u64::from(seq),
                };
                w.write_to_known_channel(&h, b"{\"v\":1}").unwrap();
                seq += 1;
            }
            w.flush().unwrap();
        }
        let bytes = w.into_inner().into_inner();
        // Cut inside the last chunk and mark it open, as a killed writer leaves it.
        let mut offsets = Vec::new();
        let mut i = MCAP_MAGIC.len();
        while i + 9 <= bytes.len() {
            let len = u64::from_le_bytes(bytes[i + 1..i + 9].try_into().unwrap()) as usize;
            if bytes[i] == 0x06 {
                offsets.push(i);
            }
            i += 9 + len;
        }
        let last = *offsets.last().unwrap();
        let mut cut = bytes[..last + 40].to_vec();
        cut[last + 1..last + 9].copy_from_slice(&u64::MAX.to_le_bytes());
        cut
    }

    #[test]
    fn a_killed_recording_becomes_an_indexed_file_of_its_closed_chunks() {
        let killed = killed_recording(3);
        // Before: no summary an indexed reader could use.
        assert!(
            mcap::read::Summary::read(&killed).is_err() || {
                mcap::read::Summary::read(&killed).unwrap().is_none()
            }
        );
        let mut out = std::io::Cursor::new(Vec::new());
        let s = recover_bytes(&killed, &mut out).unwrap();
        assert_eq!(s.total(), 30, "{s:?}");
        assert!(s.stopped.is_some(), "the open chunk stops the read");
        let bytes = out.into_inner();
        let summary = mcap::read::Summary::read(&bytes).unwrap().unwrap();
        assert_eq!(summary.stats.unwrap().message_count, 30);
        assert_eq!(mcap::MessageStream::new(&bytes).unwrap().count(), 30);
    }

    #[test]
    fn a_chunk_claiming_an_implausible_size_is_skipped_not_allocated() {
        let killed = killed_recording(2);
        let mut damaged = killed.clone();
        // The second chunk (the first defines the channel): walk the records to it.
        let mut i = MCAP_MAGIC.len();
        let mut chunks = Vec::new();
        while i.saturating_add(9) <= damaged.len() {
            if damaged[i] == 0x06 {
                chunks.push(i);
            }
            let len = u64::from_le_bytes(damaged[i + 1..i + 9].try_into().unwrap());
            i = i.saturating_add(9).saturating_add(len as usize);
        }
        let chunk = chunks[1];
        // uncompressed_size: after opcode, length and the two u64 times.
        damaged[chunk + 25..chunk + 33].copy_from_slice(&(1u64 << 61).to_le_bytes());
        let s = recover_bytes(&damaged, std::io::Cursor::new(Vec::new())).unwrap();
        assert_eq!(s.chunks_skipped, 1, "{s:?}");
        assert_eq!(s.total(), 10, "{s:?}");
        assert!(recover_bytes(b"not mcap", std::io::Cursor::new(Vec::new())).is_err());
    }
}
