//! `tier2 recover IN OUT`: turn a recording cut short (a daemon killed with SIGKILL, a lost
//! power supply) into a complete, indexed MCAP file that Foxglove and other indexed readers open.
//!
//! Why a recovery command rather than a writer whose files need none: an indexed reader finds
//! messages through the summary at the end of the file, which only a finished writer can write;
//! a killed writer also leaves its open chunk with a placeholder length (`u64::MAX`), which makes
//! indexed readers give up on the whole file. Streaming readers already read a killed file's
//! closed chunks; `recover` rewrites what can be read with a summary, as `mcap recover` does.
//!
//! The file is read by the one MCAP walker of the house (`recording::container`), which trusts
//! no length it has not checked against the bytes present, skips (and counts) damaged chunks and
//! records, reads on past them, and reads the complete records of a chunk cut short. Messages,
//! their channels and schemas, and metadata records are copied; attachments (tier2 writes none)
//! are not.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

use anyhow::{bail, Context, Result};

use crate::atomic_file::Output;
use crate::reader::container::{self, Channel, RawMessage, Visitor};
use crate::reader::Damage;
use crate::MCAP_MAGIC;

/// What a recovery found.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RecoverySummary {
    /// Messages written, per topic.
    pub messages: BTreeMap<String, u64>,
    /// Metadata records written.
    pub metadata: u64,
    /// What the reader skipped (damaged chunks and records, a tail cut short).
    pub damage: Damage,
}

impl RecoverySummary {
    /// Messages written, all topics.
    pub fn total(&self) -> u64 {
        self.messages.values().sum()
    }
}

struct Rewriter<W: Write + std::io::Seek> {
    writer: mcap::Writer<W>,
    /// Input channel (as defined when its first message came) → output channel id.
    channels: BTreeMap<u16, (Channel, u16)>,
    summary: RecoverySummary,
    /// The first write that failed; nothing is written after it.
    failed: Option<anyhow::Error>,
}

impl<W: Write + std::io::Seek> Rewriter<W> {
    /// The output channel for `channel`, defined (with its schema) on first use, and again if
    /// the input redefines the id.
    fn channel(&mut self, channel: &Channel) -> Result<u16> {
        if let Some((known, id)) = self.channels.get(&channel.id) {
            if known == channel {
                return Ok(*id);
            }
        }
        let schema = match &channel.schema {
            Some(s) => self
                .writer
                .add_schema(&s.name, &s.encoding, &s.data)
                .context("cannot write a schema")?,
            None => 0,
        };
        let id = self
            .writer
            .add_channel(
                schema,
                &channel.topic,
                &channel.message_encoding,
                &channel.metadata,
            )
            .context("cannot write a channel")?;
        self.channels.insert(channel.id, (channel.clone(), id));
        Ok(id)
    }

    fn copy(&mut self, m: RawMessage<'_>) -> Result<()> {
        let header = mcap::records::MessageHeader {
            channel_id: self.channel(m.channel)?,
            sequence: m.sequence,
            log_time: m.log_time,
            publish_time: m.publish_time,
        };
        self.writer
            .write_to_known_channel(&header, m.data)
            .context("cannot write a message")?;
        *self
            .summary
            .messages
            .entry(m.topic.to_string())
            .or_default() += 1;
        Ok(())
    }
}

impl<W: Write + std::io::Seek> Visitor for Rewriter<W> {
    fn message(&mut self, m: RawMessage<'_>) {
        if self.failed.is_none() {
            self.failed = self.copy(m).err();
        }
    }

    fn metadata(&mut self, name: &str, entries: &BTreeMap<String, String>) {
        if self.failed.is_none() {
            let m = mcap::records::Metadata {
                name: name.to_string(),
                metadata: entries.clone(),
            };
            match self.writer.write_metadata(&m) {
                Ok(()) => self.summary.metadata += 1,
                Err(e) => {
                    self.failed = Some(anyhow::Error::new(e).context("cannot write metadata"))
                }
            }
        }
    }
}

/// Recover `bytes` (an MCAP file, possibly cut short or damaged) into `out`.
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
        channels: BTreeMap::new(),
        summary: RecoverySummary::default(),
        failed: None,
    };
    rw.summary.damage = container::walk(bytes, &mut rw);
    if let Some(e) = rw.failed {
        return Err(e);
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
        // Metadata first, as tier2 writes it (`record.rs`).
        w.write_metadata(&mcap::records::Metadata {
            name: "tier2.recording".into(),
            metadata: BTreeMap::from([("clock".into(), "unix".into())]),
        })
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
        assert!(s.damage.truncated, "the open chunk is cut short: {s:?}");
        let bytes = out.into_inner();
        let summary = mcap::read::Summary::read(&bytes).unwrap().unwrap();
        assert_eq!(summary.stats.unwrap().message_count, 30);
        assert_eq!(mcap::MessageStream::new(&bytes).unwrap().count(), 30);
        // Channels keep their schema; the metadata record is copied.
        let channel = &summary.channels.values().next().unwrap();
        let schema = channel.schema.as_ref().unwrap();
        assert_eq!(
            (schema.name.as_str(), &schema.data[..]),
            ("etextile.X", &b"{}"[..])
        );
        assert_eq!((s.metadata, summary.metadata_indexes.len()), (1, 1));
    }

    /// Where each top-level chunk record of an undamaged file starts (opcode 0x06).
    fn chunk_offsets(file: &[u8]) -> Vec<usize> {
        let mut i = MCAP_MAGIC.len();
        let mut chunks = Vec::new();
        while i.saturating_add(9) <= file.len() {
            if file[i] == 0x06 {
                chunks.push(i);
            }
            let len = u64::from_le_bytes(file[i + 1..i + 9].try_into().unwrap());
            i = i.saturating_add(9).saturating_add(len as usize);
        }
        chunks
    }

    /// The mcap crate's linear reader, which `recover` used before, stopped at the first
    /// damaged length: a flipped bit in the second chunk's length lost the chunks after it.
    #[test]
    fn damage_in_the_middle_loses_only_its_chunk() {
        let killed = killed_recording(4);
        let mut damaged = killed.clone();
        let chunks = chunk_offsets(&damaged);
        // Its length's top byte: 2^42 bytes more than the file holds.
        damaged[chunks[1] + 6] ^= 0x04;
        let s = recover_bytes(&damaged, std::io::Cursor::new(Vec::new())).unwrap();
        // Five chunks of 10, the last cut short: the damaged one is read from the bytes
        // present (its CRC matches), and so are the two after it.
        assert_eq!(s.total(), 40, "{s:?}");
        assert_eq!(s.damage.records, 1, "{s:?}");
        // With its compressed bytes damaged too, only its 10 messages are lost.
        let len = u64::from_le_bytes(killed[chunks[1] + 1..chunks[1] + 9].try_into().unwrap());
        // The compressed records are the chunk's last bytes.
        damaged[chunks[1] + 9 + len as usize * 7 / 8] ^= 0x01;
        let s = recover_bytes(&damaged, std::io::Cursor::new(Vec::new())).unwrap();
        assert_eq!(s.total(), 30, "{s:?}");
    }

    #[test]
    fn a_chunk_claiming_an_implausible_size_is_skipped_not_allocated() {
        let killed = killed_recording(2);
        let mut damaged = killed.clone();
        // The second chunk (the first defines the channel).
        let chunk = chunk_offsets(&damaged)[1];
        // uncompressed_size: after opcode, length and the two u64 times.
        damaged[chunk + 25..chunk + 33].copy_from_slice(&(1u64 << 61).to_le_bytes());
        let s = recover_bytes(&damaged, std::io::Cursor::new(Vec::new())).unwrap();
        assert_eq!(s.damage.chunks, 1, "{s:?}");
        assert_eq!(s.total(), 10, "{s:?}");
        assert!(recover_bytes(b"not mcap", std::io::Cursor::new(Vec::new())).is_err());
    }
}
