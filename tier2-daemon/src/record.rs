//! The MCAP recording: chunked, zstd-compressed, a chunk closed at least once a second (of
//! wall-clock or of recorded time, whichever comes first) so that a daemon killed with SIGKILL
//! leaves a file whose closed chunks a standard reader still reads.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use serde::Serialize;

use crate::messages::{base64, OrientationMsg, PacketMsg, Quat, RawChunkMsg, Time, Vec3};
use crate::schemas;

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
    /// A message was written.
    fn publish(&mut self, channel: Channel, t_ns: u64, json: &[u8]);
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
    tap: Option<Box<dyn Tap>>,
    schema_ids: BTreeMap<&'static str, u16>,
    channels: Vec<ChannelRef>,
    by_topic: std::collections::HashMap<String, usize>,
    last_flush_wall: Instant,
    last_flush_data_ns: u64,
    chunks: u64,
    scratch: Vec<u8>,
}

/// The first numbered file after `after` that does not exist yet: a restarted daemon continues
/// the series instead of overwriting yesterday's recordings.
fn next_free(base: &Path, after: usize) -> (usize, PathBuf) {
    let mut n = after + 1;
    loop {
        let p = numbered(base, n);
        if !p.exists() {
            return (n, p);
        }
        n += 1;
    }
}

fn numbered(base: &Path, n: usize) -> PathBuf {
    let stem = base
        .file_stem()
        .map_or_else(|| "recording".into(), |s| s.to_string_lossy());
    let ext = base
        .extension()
        .map_or_else(|| "mcap".into(), |s| s.to_string_lossy());
    base.with_file_name(format!("{stem}-{n:04}.{ext}"))
}

fn open_writer(path: &Path) -> Result<mcap::Writer<BufWriter<File>>> {
    let file = File::create(path)
        .with_context(|| format!("cannot create recording {}", path.display()))?;
    let options = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        // zstd level 1: the SBC's core is better spent on fusion than on 10 % smaller files.
        .compression_level(1)
        .compression_threads(0)
        .chunk_size(Some(1 << 20))
        .profile("")
        .library(concat!("tier2 ", env!("CARGO_PKG_VERSION")));
    options
        .create(BufWriter::with_capacity(1 << 16, file))
        .with_context(|| format!("cannot start MCAP in {}", path.display()))
}

impl Recorder {
    /// Create (or truncate) `path`: one file, no rotation.
    pub fn create(path: &Path) -> Result<Recorder> {
        Recorder::with_rotation(path, Rotation::default())
    }

    /// A recording at `path`, rotating as `rotation` says (numbered files beside `path`).
    pub fn with_rotation(path: &Path, rotation: Rotation) -> Result<Recorder> {
        let first = if rotation.is_off() {
            path.to_path_buf()
        } else {
            next_free(path, 0).1
        };
        let writer = open_writer(&first)?;
        Ok(Recorder {
            path: first.clone(),
            base: path.to_path_buf(),
            rotation,
            files: vec![first],
            file_start_ns: None,
            writer,
            tap: None,

            schema_ids: BTreeMap::new(),
            channels: Vec::new(),
            by_topic: std::collections::HashMap::new(),
            last_flush_wall: Instant::now(),
            last_flush_data_ns: 0,
            chunks: 0,
            scratch: Vec::with_capacity(4096),
        })
    }

    /// The file being written now.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Send every channel and message to `tap` as well (the live view). Channels added before
    /// are advertised to it now.
    pub fn set_tap(&mut self, mut tap: Box<dyn Tap>) {
        for (i, c) in self.channels.iter().enumerate() {
            tap.advertise(Channel(i), &c.topic, c.schema, &schemas::schema(c.schema));
        }
        self.tap = Some(tap);
    }

    fn add_to_file(
        writer: &mut mcap::Writer<BufWriter<File>>,
        schema_ids: &mut BTreeMap<&'static str, u16>,
        topic: &str,
        schema: &'static str,
    ) -> Result<u16> {
        let schema_id = match schema_ids.get(schema) {
            Some(&id) => id,
            None => {
                let id = writer
                    .add_schema(schema, "jsonschema", schemas::schema(schema).as_bytes())
                    .context("cannot add MCAP schema")?;
                schema_ids.insert(schema, id);
                id
            }
        };
        writer
            .add_channel(schema_id, topic, "json", &BTreeMap::new())
            .context("cannot add MCAP channel")
    }

    /// Finish the current file and continue in the next numbered one, with every channel.
    fn rotate(&mut self) -> Result<()> {
        let last = self
            .files
            .last()
            .and_then(|p| p.file_stem()?.to_str()?.rsplit('-').next()?.parse().ok())
            .unwrap_or(0);
        let (_, next) = next_free(&self.base, last);
        let mut writer = open_writer(&next)?;
        let mut schema_ids = BTreeMap::new();
        for c in &mut self.channels {
            c.id = Recorder::add_to_file(&mut writer, &mut schema_ids, &c.topic, c.schema)?;
        }
        let mut old = std::mem::replace(&mut self.writer, writer);
        old.finish()
            .with_context(|| format!("cannot finish {}", self.path.display()))?;
        tracing::info!(finished = %self.path.display(), next = %next.display(), "recording rotated");
        self.schema_ids = schema_ids;
        self.path = next.clone();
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
        let id = Recorder::add_to_file(&mut self.writer, &mut self.schema_ids, topic, schema)?;
        self.channels.push(ChannelRef {
            topic: topic.to_string(),
            schema,
            id,
            seq: 0,
            count: 0,
        });
        let channel = Channel(self.channels.len() - 1);
        self.by_topic.insert(topic.to_string(), channel.0);
        if let Some(tap) = self.tap.as_mut() {
            tap.advertise(channel, topic, schema, &schemas::schema(schema));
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

    /// Serialise `msg` as JSON onto a channel from [`Recorder::channel`].
    pub fn write_to<T: Serialize>(&mut self, channel: Channel, t_ns: u64, msg: &T) -> Result<()> {
        self.scratch.clear();
        serde_json::to_writer(&mut self.scratch, msg).context("cannot serialise message")?;
        let c = &mut self.channels[channel.0];
        let header = mcap::records::MessageHeader {
            channel_id: c.id,
            sequence: c.seq,
            log_time: t_ns,
            publish_time: t_ns,
        };
        c.seq = c.seq.wrapping_add(1);
        c.count += 1;
        self.writer
            .write_to_known_channel(&header, &self.scratch)
            .with_context(|| format!("cannot write to {}", self.path.display()))?;
        if let Some(tap) = self.tap.as_mut() {
            tap.publish(channel, t_ns, &self.scratch);
        }
        self.file_start_ns.get_or_insert(t_ns);
        self.maybe_flush(t_ns)
    }

    /// Raw bytes as received.
    pub fn raw(&mut self, t_ns: u64, source: usize, bytes: &[u8]) -> Result<()> {
        let msg = RawChunkMsg {
            timestamp: Time::from_ns(t_ns),
            source,
            data: base64(bytes),
        };
        self.write(topics::RAW, schemas::RAW_CHUNK, t_ns, &msg)
    }

    /// One decoded packet, on its sensor's packet channel.
    pub fn packet(&mut self, channel: Channel, t_ns: u64, packet: &protocol::Packet) -> Result<()> {
        self.write_to(channel, t_ns, &PacketMsg::new(t_ns, packet))
    }

    /// One orientation estimate.
    pub fn orientation(&mut self, channel: Channel, msg: &OrientationMsg) -> Result<()> {
        let t = u64::from(msg.timestamp.sec) * 1_000_000_000 + u64::from(msg.timestamp.nsec);
        self.write_to(channel, t, msg)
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
        let (scene, tf) = foxglove_body(t_ns, body, prefix, color);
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
            // Rotation happens at chunk boundaries, so no chunk spans two files.
            if !self.rotation.is_off() && self.rotation_due(t_ns) {
                self.rotate()?;
            }
        }
        Ok(())
    }

    /// Close the open chunk and push it to the file now.
    pub fn flush(&mut self) -> Result<()> {
        self.writer
            .flush()
            .with_context(|| format!("cannot flush {}", self.path.display()))?;
        self.chunks += 1;
        self.last_flush_wall = Instant::now();
        Ok(())
    }

    /// Write the summary and close the file.
    pub fn finish(mut self) -> Result<RecordingSummary> {
        self.writer
            .finish()
            .with_context(|| format!("cannot finish {}", self.path.display()))?;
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

#[derive(Serialize)]
struct Color {
    r: f32,
    g: f32,
    b: f32,
    a: f32,
}

#[derive(Serialize)]
struct Pose {
    position: Vec3,
    orientation: Quat,
}

#[derive(Serialize)]
struct Cube {
    pose: Pose,
    size: Vec3,
    color: Color,
}

#[derive(Serialize)]
struct Line {
    #[serde(rename = "type")]
    kind: u8,
    pose: Pose,
    thickness: f32,
    scale_invariant: bool,
    points: Vec<Vec3>,
    color: Color,
    colors: Vec<Color>,
    indices: Vec<u32>,
}

#[derive(Serialize)]
struct KeyValue {
    key: String,
    value: String,
}

#[derive(Serialize)]
struct Entity {
    timestamp: Time,
    frame_id: &'static str,
    id: String,
    lifetime: Time,
    frame_locked: bool,
    metadata: Vec<KeyValue>,
    arrows: [(); 0],
    cubes: Vec<Cube>,
    spheres: [(); 0],
    cylinders: [(); 0],
    lines: Vec<Line>,
    triangles: [(); 0],
    texts: [(); 0],
    models: [(); 0],
}

#[derive(Serialize)]
struct SceneUpdate {
    deletions: [(); 0],
    entities: Vec<Entity>,
}

#[derive(Serialize)]
struct Transform {
    timestamp: Time,
    parent_frame_id: &'static str,
    child_frame_id: String,
    translation: Vec3,
    rotation: Quat,
}

#[derive(Serialize)]
struct FrameTransforms {
    transforms: Vec<Transform>,
}

/// The world frame every figure is drawn in.
pub const WORLD_FRAME: &str = "world";

fn identity() -> Quat {
    Quat {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    }
}

fn foxglove_body(
    t_ns: u64,
    body: &BodyFrame,
    prefix: &str,
    [r, g, b, a]: [f32; 4],
) -> (SceneUpdate, FrameTransforms) {
    let timestamp = Time::from_ns(t_ns);
    let color = || Color { r, g, b, a };
    let mut points = Vec::with_capacity(body.limbs.len() * 2);
    for limb in &body.limbs {
        points.push(Vec3::from(limb.start));
        points.push(Vec3::from(limb.end));
    }
    let entity = Entity {
        timestamp,
        frame_id: WORLD_FRAME,
        id: format!("{prefix}body"),
        lifetime: Time { sec: 0, nsec: 0 },
        frame_locked: false,
        metadata: Vec::new(),
        arrows: [],
        cubes: vec![Cube {
            pose: Pose {
                position: Vec3::from(body.torso_center),
                orientation: Quat::from(body.torso_orientation),
            },
            size: Vec3::from(body.torso_size),
            color: color(),
        }],
        spheres: [],
        cylinders: [],
        lines: vec![Line {
            kind: 2, // LINE_LIST: one segment per limb
            pose: Pose {
                position: Vec3 {
                    x: 0.0,
                    y: 0.0,
                    z: 0.0,
                },
                orientation: identity(),
            },
            thickness: 0.03,
            scale_invariant: false,
            points,
            color: color(),
            colors: Vec::new(),
            indices: Vec::new(),
        }],
        triangles: [],
        texts: [],
        models: [],
    };
    let mut transforms = Vec::with_capacity(body.limbs.len() + 1);
    transforms.push(Transform {
        timestamp,
        parent_frame_id: WORLD_FRAME,
        child_frame_id: format!("{prefix}torso"),
        translation: Vec3::from(body.torso_center),
        rotation: Quat::from(body.torso_orientation),
    });
    for limb in &body.limbs {
        transforms.push(Transform {
            timestamp,
            parent_frame_id: WORLD_FRAME,
            child_frame_id: format!("{prefix}{}", limb.name),
            translation: Vec3::from(limb.start),
            rotation: Quat::from(limb.orientation),
        });
    }
    (
        SceneUpdate {
            deletions: [],
            entities: vec![entity],
        },
        FrameTransforms { transforms },
    )
}
