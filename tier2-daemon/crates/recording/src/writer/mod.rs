//! The MCAP recording: chunked, zstd-compressed, a chunk closed at least once a second (of
//! wall-clock or of recorded time, whichever comes first) so that a daemon killed with SIGKILL
//! leaves a file whose closed chunks a standard reader still reads (and `tier2 recover` turns
//! into an indexed file).
//!
//! Time: the pipeline counts nanoseconds from its own zero (a run's start, a simulation's
//! t = 0); the recorder anchors that zero to the wall clock when it is created, so every time in
//! the file — log time, publish time and the messages' `timestamp` — is Unix time, and files of
//! separate runs never overlap. The anchor and each file's first time are in the file's
//! `tier2.recording` metadata record. Publish time is the sample's acquisition time; log time
//! is when it was written, never before the previous message's, so no chunk steps back in time
//! or overlaps the next.

mod error;
mod series;
#[cfg(test)]
mod tests;

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use serde::Serialize;
pub use tier2_pipeline::config::Rotation;

pub use error::RecordError;
pub use series::MAX_SERIES_NUMBER;
use series::{next_number, numbered, open_writer};

use crate::clock::{unix_now_ns, utc_string};
use crate::free_space::{self, FileShape, Probe};
use crate::messages::Time;
use crate::schemas;

type Result<T> = std::result::Result<T, RecordError>;

/// Name of the metadata record each file carries.
pub const METADATA_NAME: &str = "tier2.recording";

/// The longest a chunk stays open.
pub const CHUNK_INTERVAL: Duration = Duration::from_secs(1);

/// What a finished recording held.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RecordingSummary {
    /// Messages per topic.
    pub messages: BTreeMap<String, u64>,
    /// Chunks closed.
    pub chunks: u64,
    /// The files written, in order.
    pub files: Vec<PathBuf>,
}

#[derive(Debug, Clone)]
struct ChannelRef {
    topic: String,
    schema: &'static str,
    /// Its id in the current file.
    id: u16,
    seq: u32,
    count: u64,
}

/// A channel of a [`Recorder`], for writing without looking its topic up again.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Channel(usize);

impl Channel {
    /// Its index, in the order channels were added (0, 1, …).
    pub fn index(self) -> usize {
        self.0
    }
}

/// Writes an MCAP recording: one file, or a numbered series when rotation is on
/// (`suit.mcap` → `suit-0001.mcap`, `suit-0002.mcap`, …), each file complete on its own.
pub struct Recorder {
    path: PathBuf,
    base: PathBuf,
    rotation: Rotation,
    files: Vec<PathBuf>,
    file_start_ns: Option<u64>,
    writer: mcap::Writer<BufWriter<File>>,
    /// Unix time of the pipeline's zero, ns.
    clock_zero_ns: u64,
    /// When the recording started, Unix ns (the metadata's `recording_start_unix_ns`).
    started_unix_ns: u64,
    /// The last log time written (log times never step back).
    last_log_ns: u64,
    schema_ids: BTreeMap<&'static str, u16>,
    channels: Vec<ChannelRef>,
    by_topic: std::collections::HashMap<String, usize>,
    last_flush_wall: Instant,
    last_flush_data_ns: u64,
    chunks: u64,
    scratch: Vec<u8>,
    /// How full the current file's summary will be, for the free-space reserve.
    shape: FileShape,
    /// The current file's length at the last check.
    checked_len: u64,
    free_space: Probe,
    /// Set once the recording stopped on a nearly full disk: the file is finished.
    stopped: Option<(u64, u64)>,
}

impl Recorder {
    /// Create (or truncate) `path`: one file, no rotation.
    pub fn create(path: &Path) -> Result<Recorder> {
        Recorder::with_rotation(path, Rotation::default())
    }

    /// A recording at `path`, rotating as `rotation` says (numbered files beside `path`). The
    /// pipeline's zero is now, on the wall clock.
    pub fn with_rotation(path: &Path, rotation: Rotation) -> Result<Recorder> {
        Recorder::with_clock_zero(path, rotation, unix_now_ns())
    }

    /// One file whose pipeline times are Unix times already (a replay of a recording, a
    /// studio's copies of its suits' samples), started at Unix time `started_unix_ns` (the
    /// replayed recording's first bytes, the studio's start).
    pub fn create_keeping_times(path: &Path, started_unix_ns: u64) -> Result<Recorder> {
        Recorder::with_start(path, Rotation::default(), 0, started_unix_ns)
    }

    /// A recording whose pipeline time 0 is Unix time `clock_zero_ns`.
    pub fn with_clock_zero(
        path: &Path,
        rotation: Rotation,
        clock_zero_ns: u64,
    ) -> Result<Recorder> {
        Recorder::with_start(path, rotation, clock_zero_ns, clock_zero_ns)
    }

    fn with_start(
        path: &Path,
        rotation: Rotation,
        clock_zero_ns: u64,
        started_unix_ns: u64,
    ) -> Result<Recorder> {
        Recorder::open(
            path,
            rotation,
            (clock_zero_ns, started_unix_ns),
            free_space::available,
        )
    }

    /// As [`Recorder::with_clock_zero`], with the disk's free space read by `free_space` (the
    /// tests give a disk that fills).
    pub fn with_free_space(
        path: &Path,
        rotation: Rotation,
        clock_zero_ns: u64,
        free_space: Probe,
    ) -> Result<Recorder> {
        Recorder::open(path, rotation, (clock_zero_ns, clock_zero_ns), free_space)
    }

    fn open(
        path: &Path,
        rotation: Rotation,
        (clock_zero_ns, started_unix_ns): (u64, u64),
        free_space: Probe,
    ) -> Result<Recorder> {
        let first = if rotation.is_off() {
            path.to_path_buf()
        } else {
            let n = next_number(path, 0).ok_or_else(|| RecordError::SeriesFull {
                base: path.to_path_buf(),
                highest: MAX_SERIES_NUMBER,
            })?;
            numbered(path, n)
        };
        let writer = open_writer(&first, !rotation.is_off(), free_space)?;
        let mut recorder = Recorder {
            path: first.clone(),
            base: path.to_path_buf(),
            rotation,
            files: vec![first],
            file_start_ns: None,
            writer,
            clock_zero_ns,
            started_unix_ns,
            last_log_ns: 0,
            schema_ids: BTreeMap::new(),
            channels: Vec::new(),
            by_topic: std::collections::HashMap::new(),
            last_flush_wall: Instant::now(),
            last_flush_data_ns: 0,
            chunks: 0,
            scratch: Vec::with_capacity(4096),
            shape: FileShape::default(),
            checked_len: 0,
            free_space,
            stopped: None,
        };
        recorder.write_metadata()?;
        Ok(recorder)
    }

    /// The file being written now.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Unix time of the pipeline's zero, ns.
    pub fn clock_zero_ns(&self) -> u64 {
        self.clock_zero_ns
    }

    /// The recorded time of pipeline time `t_ns`.
    pub fn time(&self, t_ns: u64) -> Time {
        Time::from_ns(self.clock_zero_ns.saturating_add(t_ns))
    }

    fn add_to_file(
        writer: &mut mcap::Writer<BufWriter<File>>,
        path: &Path,
        schema_ids: &mut BTreeMap<&'static str, u16>,
        topic: &str,
        schema: &'static str,
    ) -> Result<u16> {
        let mcap_error = |what| {
            move |source| RecordError::Mcap {
                what,
                path: path.to_path_buf(),
                source,
            }
        };
        let schema_id = match schema_ids.get(schema) {
            Some(&id) => id,
            None => {
                let text = schemas::schema(schema)
                    .ok_or_else(|| RecordError::UnknownSchema(schema.to_string()))?;
                let id = writer
                    .add_schema(schema, "jsonschema", text.as_bytes())
                    .map_err(mcap_error("add a schema to"))?;
                schema_ids.insert(schema, id);
                id
            }
        };
        writer
            .add_channel(schema_id, topic, "json", &BTreeMap::new())
            .map_err(mcap_error("add a channel to"))
    }

    /// The file's metadata record, first in the file: the recording's start on the wall clock
    /// (each file's first and last times are in its summary's statistics).
    fn write_metadata(&mut self) -> Result<()> {
        let mut metadata = BTreeMap::new();
        let zero = self.started_unix_ns;
        // Times kept as recorded (a replay, a studio): each message carries its source's Unix
        // times; the start is still when this recording began.
        let clock = if self.clock_zero_ns == 0 {
            "as recorded"
        } else {
            "unix_ns"
        };
        metadata.insert("clock".to_string(), clock.to_string());
        metadata.insert("recording_start_unix_ns".to_string(), zero.to_string());
        metadata.insert("recording_start_utc".to_string(), utc_string(zero));
        metadata.insert(
            "writer".to_string(),
            concat!("tier2 ", env!("CARGO_PKG_VERSION")).to_string(),
        );
        self.writer
            .write_metadata(&mcap::records::Metadata {
                name: METADATA_NAME.to_string(),
                metadata,
            })
            .map_err(|source| RecordError::Mcap {
                what: "write metadata to",
                path: self.path.clone(),
                source,
            })?;
        Ok(())
    }

    /// A metadata record `name` (e.g. a studio's copy of a suit's configuration).
    pub fn metadata(&mut self, name: &str, metadata: BTreeMap<String, String>) -> Result<()> {
        self.still_recording()?;
        self.writer
            .write_metadata(&mcap::records::Metadata {
                name: name.to_string(),
                metadata,
            })
            .map_err(|source| RecordError::Mcap {
                what: "write metadata to",
                path: self.path.clone(),
                source,
            })
    }

    /// Finish the current file and continue in the next numbered one, with every channel.
    fn rotate(&mut self) -> Result<()> {
        let last = self
            .files
            .last()
            .and_then(|p| p.file_stem()?.to_str()?.rsplit('-').next()?.parse().ok())
            .unwrap_or(0);
        let n = next_number(&self.base, last).ok_or_else(|| RecordError::SeriesFull {
            base: self.base.clone(),
            highest: MAX_SERIES_NUMBER,
        })?;
        let next = numbered(&self.base, n);
        let writer = open_writer(&next, true, self.free_space)?;
        let mut old = std::mem::replace(&mut self.writer, writer);
        let finished = old.finish().map_err(|source| RecordError::Mcap {
            what: "finish",
            path: self.path.clone(),
            source,
        });
        let old_path = std::mem::replace(&mut self.path, next.clone());
        finished?;
        self.write_metadata()?;
        self.schema_ids.clear();
        self.shape = FileShape::default();
        self.checked_len = 0;
        for c in &mut self.channels {
            c.id = Recorder::add_to_file(
                &mut self.writer,
                &self.path,
                &mut self.schema_ids,
                &c.topic,
                c.schema,
            )?;
            Recorder::count_channel(&mut self.shape, &self.schema_ids, &c.topic, c.schema);
        }
        tracing::info!(finished = %old_path.display(), next = %next.display(), "recording rotated");
        self.files.push(next);
        self.file_start_ns = None;
        Ok(())
    }

    fn rotation_due(&self, t_ns: u64) -> bool {
        let long = match (self.rotation.max_duration_ns, self.file_start_ns) {
            (Some(max), Some(start)) => t_ns.saturating_sub(start) >= max,
            _ => false,
        };
        let big = self
            .rotation
            .max_bytes
            .is_some_and(|max| std::fs::metadata(&self.path).is_ok_and(|m| m.len() >= max));
        long || big
    }

    /// The channel for `topic`, added (with its schema) on first use.
    pub fn channel(&mut self, topic: &str, schema: &'static str) -> Result<Channel> {
        if let Some(&i) = self.by_topic.get(topic) {
            return Ok(Channel(i));
        }
        self.still_recording()?;
        let id = Recorder::add_to_file(
            &mut self.writer,
            &self.path,
            &mut self.schema_ids,
            topic,
            schema,
        )?;
        Recorder::count_channel(&mut self.shape, &self.schema_ids, topic, schema);
        self.channels.push(ChannelRef {
            topic: topic.to_string(),
            schema,
            id,
            seq: 0,
            count: 0,
        });
        let channel = Channel(self.channels.len() - 1);
        self.by_topic.insert(topic.to_string(), channel.0);
        Ok(channel)
    }

    /// Serialise `msg` as JSON onto `topic`.
    pub fn write<T: Serialize>(
        &mut self,
        topic: &str,
        schema: &'static str,
        t_ns: u64,
        msg: &T,
    ) -> Result<()> {
        let channel = self.channel(topic, schema)?;
        self.write_to(channel, t_ns, msg)
    }

    /// Serialise `msg` as JSON onto a channel from [`Recorder::channel`], acquired at pipeline
    /// time `t_ns`.
    pub fn write_to<T: Serialize>(&mut self, channel: Channel, t_ns: u64, msg: &T) -> Result<()> {
        self.still_recording()?;
        self.scratch.clear();
        let c = &mut self.channels[channel.0];
        serde_json::to_writer(&mut self.scratch, msg).map_err(|source| RecordError::Serialise {
            topic: c.topic.clone(),
            source,
        })?;
        self.record_scratch(channel, t_ns)
    }

    /// A message that is JSON already (a studio's copy of a suit's sample), as it is.
    pub fn write_json(&mut self, channel: Channel, t_ns: u64, json: &[u8]) -> Result<()> {
        self.still_recording()?;
        self.scratch.clear();
        self.scratch.extend_from_slice(json);
        self.record_scratch(channel, t_ns)
    }

    /// Write the message in `scratch` to `channel`, acquired at pipeline time `t_ns`.
    fn record_scratch(&mut self, channel: Channel, t_ns: u64) -> Result<()> {
        let publish_ns = self.clock_zero_ns.saturating_add(t_ns);
        let log_ns = publish_ns.max(self.last_log_ns);
        let json = std::mem::take(&mut self.scratch);
        let written = self.write_stamped(channel, t_ns, (log_ns, publish_ns), &json);
        self.scratch = json;
        written
    }

    /// A serialised message with its log and publish times (Unix ns) already decided (the
    /// outlets' fan-out stamps each message once for every peer); `t_ns` is its pipeline
    /// time, for the chunk and rotation clocks. Log times never step back.
    pub fn write_stamped(
        &mut self,
        channel: Channel,
        t_ns: u64,
        (log_ns, publish_ns): (u64, u64),
        json: &[u8],
    ) -> Result<()> {
        self.still_recording()?;
        let log_ns = log_ns.max(self.last_log_ns);
        self.last_log_ns = log_ns;
        let c = &mut self.channels[channel.0];
        let header = mcap::records::MessageHeader {
            channel_id: c.id,
            sequence: c.seq,
            log_time: log_ns,
            publish_time: publish_ns,
        };
        c.seq = c.seq.wrapping_add(1);
        c.count += 1;
        self.writer
            .write_to_known_channel(&header, json)
            .map_err(|source| RecordError::Mcap {
                what: "write to",
                path: self.path.clone(),
                source,
            })?;
        self.file_start_ns.get_or_insert(t_ns);
        self.maybe_flush(t_ns)
    }

    /// Close the open chunk if it has been open for [`CHUNK_INTERVAL`] of wall-clock or of
    /// recorded time.
    pub fn maybe_flush(&mut self, t_ns: u64) -> Result<()> {
        let data_due =
            t_ns.saturating_sub(self.last_flush_data_ns) >= CHUNK_INTERVAL.as_nanos() as u64;
        if data_due || self.last_flush_wall.elapsed() >= CHUNK_INTERVAL {
            self.flush()?;
            self.last_flush_data_ns = t_ns;
            self.keep_room_to_finish()?;
            // Rotation happens at chunk boundaries, so no chunk spans two files.
            if !self.rotation.is_off() && self.rotation_due(t_ns) {
                self.rotate()?;
            }
        }
        Ok(())
    }

    /// Close the open chunk and push it to the file now.
    pub fn flush(&mut self) -> Result<()> {
        self.still_recording()?;
        self.writer.flush().map_err(|source| RecordError::Mcap {
            what: "flush",
            path: self.path.clone(),
            source,
        })?;
        self.chunks += 1;
        self.shape.chunks += 1;
        self.last_flush_wall = Instant::now();
        Ok(())
    }

    fn count_channel(
        shape: &mut FileShape,
        schema_ids: &BTreeMap<&'static str, u16>,
        topic: &str,
        schema: &'static str,
    ) {
        // A schema's text is counted with the first channel that brings it into the file.
        if schema_ids.len() as u64 > shape.schemas {
            shape.schemas += 1;
            shape.schema_bytes += schemas::schema(schema).map_or(0, |t| t.len() as u64);
        }
        shape.channels += 1;
        shape.topic_bytes += topic.len() as u64;
    }

    /// After a chunk close: finish the file now if the disk would not hold one more interval
    /// and the summary (`free_space.rs`).
    fn keep_room_to_finish(&mut self) -> Result<()> {
        let Ok(len) = std::fs::metadata(&self.path).map(|m| m.len()) else {
            return Ok(());
        };
        self.shape.last_interval_bytes = len.saturating_sub(self.checked_len);
        self.checked_len = len;
        let Ok(free) = (self.free_space)(&self.path) else {
            return Ok(());
        };
        let needed = self.shape.reserve();
        if free >= needed {
            return Ok(());
        }
        self.writer.finish().map_err(|source| RecordError::Mcap {
            what: "finish",
            path: self.path.clone(),
            source,
        })?;
        self.stopped = Some((free, needed));
        tracing::error!(file = %self.path.display(), free, needed, "disk nearly full: recording finished");
        self.still_recording()
    }

    /// `Err` once the recording stopped on a nearly full disk (the writer is finished: writing
    /// on would be refused by mcap).
    fn still_recording(&self) -> Result<()> {
        match self.stopped {
            None => Ok(()),
            Some((free, needed)) => Err(RecordError::DiskNearlyFull {
                path: self.path.clone(),
                free,
                needed,
            }),
        }
    }

    /// Write the summary and close the file.
    pub fn finish(mut self) -> Result<RecordingSummary> {
        self.writer.finish().map_err(|source| RecordError::Mcap {
            what: "finish",
            path: self.path.clone(),
            source,
        })?;
        Ok(RecordingSummary {
            messages: self
                .channels
                .into_iter()
                .map(|c| (c.topic, c.count))
                .collect(),
            chunks: self.chunks,
            files: self.files,
        })
    }
}
