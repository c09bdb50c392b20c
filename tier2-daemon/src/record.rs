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

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime};

use serde::Serialize;

use crate::free_space::{self, FileShape, Probe, FLOOR_BYTES};
use crate::messages::{base64, OrientationMsg, PacketMsg, RawChunkMsg, Time};
use crate::pipeline::Diagnostics;
use crate::scene::foxglove_body;
pub use crate::scene::WORLD_FRAME;
use crate::schemas;

/// Why a recording could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The file could not be created or inspected.
    #[error("cannot create recording {}: {source}", path.display())]
    Create {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The MCAP writer failed (usually an I/O error: a full disk, a removed device).
    #[error("cannot {what} {}: {source}", path.display())]
    Mcap {
        /// What it was doing.
        what: &'static str,
        /// The file.
        path: PathBuf,
        /// Why.
        source: mcap::McapError,
    },
    /// A message could not be serialised.
    #[error("cannot serialise a message for {topic}: {source}")]
    Serialise {
        /// Its topic.
        topic: String,
        /// Why.
        source: serde_json::Error,
    },
    /// A channel was asked for with a schema the daemon does not define.
    #[error("no schema named {0:?}")]
    UnknownSchema(String),
    /// Too little room on the disk to start a file (and later finish it).
    #[error(
        "cannot start recording {}: {free} bytes free on its disk, at least {needed} needed",
        path.display()
    )]
    NoRoom {
        /// The file that was not created.
        path: PathBuf,
        /// Bytes free.
        free: u64,
        /// Bytes a new file needs.
        needed: u64,
    },
    /// The disk is nearly full: the file was finished (summary and footer written) while it
    /// still could be, and nothing more is recorded. A write that returns this was recorded;
    /// it is the file's last message.
    #[error(
        "recording stopped, disk nearly full: {free} bytes left, {needed} kept to finish {}; \
         that file is finished and complete up to here",
        path.display()
    )]
    DiskNearlyFull {
        /// The finished file.
        path: PathBuf,
        /// Bytes free when it stopped.
        free: u64,
        /// Bytes the reserve asked for.
        needed: u64,
    },
}

type Result<T> = std::result::Result<T, RecordError>;

/// Name of the metadata record each file carries.
pub const METADATA_NAME: &str = "tier2.recording";

/// The longest a chunk stays open.
pub const CHUNK_INTERVAL: Duration = Duration::from_secs(1);

/// Topic names.
pub mod topics {
    /// Raw bridge bytes.
    pub const RAW: &str = "/raw";
    /// The stick figure (foxglove.SceneUpdate).
    pub const BODY_SCENE: &str = "/body/scene";
    /// One frame per segment (foxglove.FrameTransforms).
    pub const BODY_TF: &str = "/body/tf";
    /// Counters.
    pub const DIAGNOSTICS: &str = "/diagnostics";
    /// ISB joint angles and the pelvis (etextile.JointAngles).
    pub const JOINT_ANGLES: &str = "/body/joint_angles";
    /// The boards' alignment to their segments: at the start, at each re-take, every 2 s.
    pub const BODY_CALIBRATION: &str = "/body/calibration";
    /// Ground-truth joint angles (simulation).
    pub const TRUTH_JOINT_ANGLES: &str = "/truth/body/joint_angles";
    /// Ground-truth stick figure (simulation).
    pub const TRUTH_SCENE: &str = "/truth/body/scene";
    /// Ground-truth frames (simulation).
    pub const TRUTH_TF: &str = "/truth/body/tf";

    /// Decoded packets of one sensor.
    pub fn packet(sensor: u8) -> String {
        format!("/sensor/{sensor}/packet")
    }

    /// Orientation of one sensor.
    pub fn orientation(sensor: u8) -> String {
        format!("/sensor/{sensor}/orientation")
    }

    /// Ground-truth orientation of one sensor's segment (simulation).
    pub fn truth_orientation(sensor: u8) -> String {
        format!("/truth/sensor/{sensor}/orientation")
    }
}

/// One segment of the stick figure, in the world frame (ENU, metres).
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentPose {
    /// Frame name, e.g. `left_forearm`.
    pub name: &'static str,
    /// Proximal joint.
    pub start: [f32; 3],
    /// Distal joint.
    pub end: [f32; 3],
    /// Segment orientation (board → ENU of its sensor, or the segment frame).
    pub orientation: nalgebra::UnitQuaternion<f32>,
}

/// The whole figure at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyFrame {
    /// Torso box centre.
    pub torso_center: [f32; 3],
    /// Torso orientation.
    pub torso_orientation: nalgebra::UnitQuaternion<f32>,
    /// Torso box size (x forward/depth, y width, z height), m.
    pub torso_size: [f32; 3],
    /// The limb segments.
    pub limbs: Vec<SegmentPose>,
}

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

/// Unix time now, ns (0 if the clock is before 1970).
pub fn unix_now_ns() -> u64 {
    SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// `YYYY-MM-DDTHH:MM:SS.sssZ` of a Unix time in ns (proleptic Gregorian, UTC).
pub fn utc_string(unix_ns: u64) -> String {
    let secs = unix_ns / 1_000_000_000;
    let ms = unix_ns % 1_000_000_000 / 1_000_000;
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    // Days to civil date: H. Hinnant, "chrono-Compatible Low-Level Date Algorithms".
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}.{ms:03}Z",
        rem / 3600,
        rem / 60 % 60,
        rem % 60
    )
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

/// When a recording moves on to a new file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Rotation {
    /// Start a new file once the current one reaches this many bytes.
    pub max_bytes: Option<u64>,
    /// Start a new file once the current one spans this much recorded time, ns.
    pub max_duration_ns: Option<u64>,
}

impl Rotation {
    /// True when neither limit is set.
    pub fn is_off(&self) -> bool {
        self.max_bytes.is_none() && self.max_duration_ns.is_none()
    }
}

/// Where every recorded message also goes (the live view).
pub trait Tap: Send {
    /// A channel was added.
    fn advertise(&mut self, channel: Channel, topic: &str, schema_name: &str, schema: &str);
    /// A message was written: its log time and its publish (acquisition) time, Unix ns.
    fn publish(&mut self, channel: Channel, log_ns: u64, acquired_ns: u64, json: &[u8]);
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
    /// The last log time written (log times never step back).
    last_log_ns: u64,
    taps: Vec<Box<dyn Tap>>,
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

/// The number of the next file of the series at `base`: one past the highest present, so a
/// restarted daemon continues the series (never filling a gap left by deleted files, which
/// would put a newer recording before an older one) and never overwrites a recording.
fn next_number(base: &Path, after: usize) -> usize {
    let highest = series_numbers(base).into_iter().max().unwrap_or(0);
    highest.max(after) + 1
}

/// The numbers of the files `STEM-NNNN.EXT` beside `base`.
fn series_numbers(base: &Path) -> Vec<usize> {
    let dir = match base.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let (stem, ext) = stem_and_ext(base);
    let prefix = format!("{stem}-");
    let suffix = format!(".{ext}");
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    entries
        .filter_map(|e| {
            let name = e.ok()?.file_name().into_string().ok()?;
            let digits = name.strip_prefix(&prefix)?.strip_suffix(&suffix)?;
            if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
                return None;
            }
            digits.parse().ok()
        })
        .collect()
}

fn stem_and_ext(base: &Path) -> (String, String) {
    let stem = base
        .file_stem()
        .map_or_else(|| "recording".into(), |s| s.to_string_lossy().into_owned());
    let ext = base
        .extension()
        .map_or_else(|| "mcap".into(), |s| s.to_string_lossy().into_owned());
    (stem, ext)
}

fn numbered(base: &Path, n: usize) -> PathBuf {
    let (stem, ext) = stem_and_ext(base);
    base.with_file_name(format!("{stem}-{n:04}.{ext}"))
}

/// A new MCAP file at `path`. A file this creates but cannot start (a full disk) is removed
/// again, so a service restarted on failure does not leave an empty file per attempt.
fn open_writer(path: &Path, free_space: Probe) -> Result<mcap::Writer<BufWriter<File>>> {
    // Room for the header, the first chunks and their summary; a restart on a full disk then
    // refuses at once instead of leaving a file it cannot finish.
    let needed = 2 * FLOOR_BYTES;
    if let Ok(free) = free_space(path) {
        if free < needed {
            return Err(RecordError::NoRoom {
                path: path.to_path_buf(),
                free,
                needed,
            });
        }
    }
    let existed = path.exists();
    let file = File::create(path).map_err(|source| RecordError::Create {
        path: path.to_path_buf(),
        source,
    })?;
    let options = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        // zstd level 1: the SBC's core is better spent on fusion than on 10 % smaller files.
        .compression_level(1)
        .compression_threads(0)
        .chunk_size(Some(1 << 20))
        .profile("")
        .library(concat!("tier2 ", env!("CARGO_PKG_VERSION")));
    let started = options
        .create(BufWriter::with_capacity(1 << 16, file))
        .and_then(|mut w| w.flush().map(|()| w));
    started.map_err(|source| {
        if !existed {
            let _ = std::fs::remove_file(path);
        }
        RecordError::Mcap {
            what: "start MCAP in",
            path: path.to_path_buf(),
            source,
        }
    })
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

    /// One file whose pipeline times are Unix times already (a replay of a recording).
    pub fn create_keeping_times(path: &Path) -> Result<Recorder> {
        Recorder::with_clock_zero(path, Rotation::default(), 0)
    }

    /// A recording whose pipeline time 0 is Unix time `clock_zero_ns`.
    pub fn with_clock_zero(
        path: &Path,
        rotation: Rotation,
        clock_zero_ns: u64,
    ) -> Result<Recorder> {
        Recorder::with_free_space(path, rotation, clock_zero_ns, free_space::available)
    }

    /// As [`Recorder::with_clock_zero`], with the disk's free space read by `free_space` (the
    /// tests give a disk that fills).
    pub fn with_free_space(
        path: &Path,
        rotation: Rotation,
        clock_zero_ns: u64,
        free_space: Probe,
    ) -> Result<Recorder> {
        let first = if rotation.is_off() {
            path.to_path_buf()
        } else {
            numbered(path, next_number(path, 0))
        };
        let writer = open_writer(&first, free_space)?;
        let mut recorder = Recorder {
            path: first.clone(),
            base: path.to_path_buf(),
            rotation,
            files: vec![first],
            file_start_ns: None,
            writer,
            clock_zero_ns,
            last_log_ns: 0,
            taps: Vec::new(),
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

    /// Send every channel and message to `tap` as well (the live view, the network). Channels
    /// added before are advertised to it now.
    pub fn add_tap(&mut self, mut tap: Box<dyn Tap>) {
        for (i, c) in self.channels.iter().enumerate() {
            let text = schemas::schema(c.schema).unwrap_or_default();
            tap.advertise(Channel(i), &c.topic, c.schema, &text);
        }
        self.taps.push(tap);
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
        let zero = self.clock_zero_ns;
        let clock = if zero == 0 { "as recorded" } else { "unix_ns" };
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
        let next = numbered(&self.base, next_number(&self.base, last));
        let writer = open_writer(&next, self.free_space)?;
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
        if !self.taps.is_empty() {
            let text = schemas::schema(schema).unwrap_or_default();
            for tap in &mut self.taps {
                tap.advertise(channel, topic, schema, &text);
            }
        }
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

    /// Write the message in `scratch` to `channel` and every tap.
    fn record_scratch(&mut self, channel: Channel, t_ns: u64) -> Result<()> {
        let c = &mut self.channels[channel.0];
        let publish_ns = self.clock_zero_ns.saturating_add(t_ns);
        let log_ns = publish_ns.max(self.last_log_ns);
        self.last_log_ns = log_ns;
        let header = mcap::records::MessageHeader {
            channel_id: c.id,
            sequence: c.seq,
            log_time: log_ns,
            publish_time: publish_ns,
        };
        c.seq = c.seq.wrapping_add(1);
        c.count += 1;
        self.writer
            .write_to_known_channel(&header, &self.scratch)
            .map_err(|source| RecordError::Mcap {
                what: "write to",
                path: self.path.clone(),
                source,
            })?;
        for tap in &mut self.taps {
            tap.publish(channel, log_ns, publish_ns, &self.scratch);
        }
        self.file_start_ns.get_or_insert(t_ns);
        self.maybe_flush(t_ns)
    }

    /// Raw bytes as received.
    pub fn raw(&mut self, t_ns: u64, source: usize, bytes: &[u8]) -> Result<()> {
        let msg = RawChunkMsg {
            timestamp: self.time(t_ns),
            source,
            data: base64(bytes),
        };
        self.write(topics::RAW, schemas::RAW_CHUNK, t_ns, &msg)
    }

    /// One decoded packet, on its sensor's packet channel.
    pub fn packet(&mut self, channel: Channel, t_ns: u64, packet: &protocol::Packet) -> Result<()> {
        let mut msg = PacketMsg::new(t_ns, packet);
        msg.timestamp = self.time(t_ns);
        self.write_to(channel, t_ns, &msg)
    }

    /// One orientation estimate; its `timestamp` is pipeline time (the sample's) and is
    /// recorded as Unix time.
    pub fn orientation(&mut self, channel: Channel, msg: &OrientationMsg) -> Result<()> {
        let t = u64::from(msg.timestamp.sec) * 1_000_000_000 + u64::from(msg.timestamp.nsec);
        let mut stamped = msg.clone();
        stamped.timestamp = self.time(t);
        self.write_to(channel, t, &stamped)
    }

    /// A diagnostics snapshot taken at pipeline time `t_ns`.
    pub fn diagnostics(&mut self, t_ns: u64, mut msg: Diagnostics) -> Result<()> {
        msg.timestamp = self.time(t_ns);
        self.write(topics::DIAGNOSTICS, schemas::DIAGNOSTICS, t_ns, &msg)
    }

    /// Joint angles taken at pipeline time `t_ns`, onto `topic`.
    pub fn joint_angles(
        &mut self,
        topic: &str,
        t_ns: u64,
        mut msg: crate::messages::JointAnglesMsg,
    ) -> Result<()> {
        msg.timestamp = self.time(t_ns);
        self.write(topic, schemas::JOINT_ANGLES, t_ns, &msg)
    }

    /// The boards' alignment from pipeline time `t_ns` on.
    pub fn body_calibration(
        &mut self,
        t_ns: u64,
        mut msg: crate::messages::BodyCalibrationMsg,
    ) -> Result<()> {
        msg.timestamp = self.time(t_ns);
        let taken = u64::from(msg.taken_at.sec) * 1_000_000_000 + u64::from(msg.taken_at.nsec);
        msg.taken_at = self.time(taken);
        self.write(
            topics::BODY_CALIBRATION,
            schemas::BODY_CALIBRATION,
            t_ns,
            &msg,
        )
    }

    /// The stick figure as a scene and as a transform tree.
    pub fn body(
        &mut self,
        t_ns: u64,
        body: &BodyFrame,
        scene_topic: &str,
        tf_topic: &str,
        prefix: &str,
        color: [f32; 4],
    ) -> Result<()> {
        let (scene, tf) = foxglove_body(self.time(t_ns), body, prefix, color);
        self.write(scene_topic, schemas::SCENE_UPDATE, t_ns, &scene)?;
        self.write(tf_topic, schemas::FRAME_TRANSFORMS, t_ns, &tf)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_continues_after_the_highest_number_not_in_a_gap() {
        let dir = std::env::temp_dir().join(format!("tier2-rotation-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        // suit-0001 and suit-0002 were deleted; suit-0003 is the newest recording left.
        std::fs::write(dir.join("suit-0003.mcap"), b"old").unwrap();
        std::fs::write(dir.join("suit-notes.mcap"), b"not numbered").unwrap();
        let rotation = Rotation {
            max_bytes: Some(1 << 20),
            max_duration_ns: None,
        };
        let r = Recorder::with_rotation(&dir.join("suit.mcap"), rotation).unwrap();
        assert_eq!(r.path(), dir.join("suit-0004.mcap"));
        r.finish().unwrap();
        assert_eq!(std::fs::read(dir.join("suit-0003.mcap")).unwrap(), b"old");
    }

    #[test]
    fn times_are_unix_times_and_log_times_never_step_back() {
        let dir = std::env::temp_dir().join(format!("tier2-clock-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("clock.mcap");
        let zero = 1_800_000_000_000_000_000;
        let mut r = Recorder::with_clock_zero(&path, Rotation::default(), zero).unwrap();
        let c = r
            .channel(topics::DIAGNOSTICS, schemas::DIAGNOSTICS)
            .unwrap();
        // An estimate stamped before the packet that produced it was written.
        r.write_to(c, 50, &serde_json::json!({})).unwrap();
        r.write_to(c, 10, &serde_json::json!({})).unwrap();
        assert_eq!(r.time(10), Time::from_ns(zero + 10));
        r.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let times: Vec<(u64, u64)> = mcap::MessageStream::new(&bytes)
            .unwrap()
            .map(|m| m.unwrap())
            .map(|m| (m.log_time, m.publish_time))
            .collect();
        assert_eq!(times, [(zero + 50, zero + 50), (zero + 50, zero + 10)]);
        assert!(utc_string(zero).starts_with("2027-01-15T08:00:00"));
    }

    /// The disk the recorder sees in `a_nearly_full_disk_ends_the_recording_with_a_finished_file`.
    static FREE: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(u64::MAX);

    fn filling_disk(_: &Path) -> std::io::Result<u64> {
        Ok(FREE.load(std::sync::atomic::Ordering::Relaxed))
    }

    #[test]
    fn a_nearly_full_disk_ends_the_recording_with_a_finished_file() {
        use std::sync::atomic::Ordering::Relaxed;
        let dir = crate::free_space::tests_dir("reserve");
        let path = dir.join("full.mcap");
        FREE.store(u64::MAX, Relaxed);
        let mut r = Recorder::with_free_space(&path, Rotation::default(), 0, filling_disk).unwrap();
        let c = r
            .channel(topics::DIAGNOSTICS, schemas::DIAGNOSTICS)
            .unwrap();
        let mut written = 0;
        let mut stopped = None;
        for i in 0..20_000u64 {
            // 100 ms of recorded time per message: a chunk closes every 10 messages.
            let t = i * 100_000_000;
            if i == 300 {
                // Less than the reserve: its floor plus this file's summary.
                FREE.store(FLOOR_BYTES + 1000, Relaxed);
            }
            match r.write_to(c, t, &serde_json::json!({ "i": i, "pad": "x".repeat(200) })) {
                Ok(()) => written += 1,
                Err(e) => {
                    stopped = Some(e);
                    break;
                }
            }
        }
        let e = stopped.expect("the recorder never stopped on a nearly full disk");
        assert!(matches!(e, RecordError::DiskNearlyFull { .. }), "{e}");
        assert!(e.to_string().contains("disk nearly full"), "{e}");
        // Stopped at the first chunk close after the disk filled, and refuses more, politely.
        assert!((300..=310).contains(&written), "{written}");
        let again = r.write_to(c, 1 << 40, &serde_json::json!({}));
        assert!(matches!(again, Err(RecordError::DiskNearlyFull { .. })));
        let summary = r.finish().unwrap();
        // Every message is in a finished file, the one whose chunk close met the full disk
        // last: summary and footer, so an indexed reader (the mcap crate's, which needs the
        // summary) reads it.
        let bytes = std::fs::read(&path).unwrap();
        let s = mcap::Summary::read(&bytes).unwrap().expect("no summary");
        let stats = s.stats.expect("no statistics");
        let kept = written as u64 + 1;
        assert_eq!(stats.message_count, kept);
        assert_eq!(summary.messages[topics::DIAGNOSTICS], kept);
        assert_eq!(
            mcap::MessageStream::new(&bytes).unwrap().count() as u64,
            kept
        );

        // A restart on that disk refuses at once and leaves no file.
        FREE.store(1000, Relaxed);
        let again = dir.join("again.mcap");
        let e = Recorder::with_free_space(&again, Rotation::default(), 0, filling_disk)
            .err()
            .expect("started on a full disk");
        assert!(matches!(e, RecordError::NoRoom { free: 1000, .. }), "{e}");
        assert!(!again.exists());
        FREE.store(u64::MAX, Relaxed);
    }
}
