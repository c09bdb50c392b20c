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
}

#[derive(Debug, Clone)]
struct ChannelRef {
    topic: String,
    id: u16,
    seq: u32,
    count: u64,
}

/// A channel of a [`Recorder`], for writing without looking its topic up again.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Channel(usize);

/// Writes one MCAP file.
pub struct Recorder {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    schema_ids: BTreeMap<&'static str, u16>,
    channels: Vec<ChannelRef>,
    by_topic: std::collections::HashMap<String, usize>,
    last_flush_wall: Instant,
    last_flush_data_ns: u64,
    chunks: u64,
    scratch: Vec<u8>,
}

impl Recorder {
    /// Create (or truncate) `path`.
    pub fn create(path: &Path) -> Result<Recorder> {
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
        let writer = options
            .create(BufWriter::with_capacity(1 << 16, file))
            .with_context(|| format!("cannot start MCAP in {}", path.display()))?;
        Ok(Recorder {
            path: path.to_path_buf(),
            writer,
            schema_ids: BTreeMap::new(),
            channels: Vec::new(),
            by_topic: std::collections::HashMap::new(),
            last_flush_wall: Instant::now(),
            last_flush_data_ns: 0,
            chunks: 0,
            scratch: Vec::with_capacity(4096),
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The channel for `topic`, added (with its schema) on first use.
    pub fn channel(&mut self, topic: &str, schema: &'static str) -> Result<Channel> {
        if let Some(&i) = self.by_topic.get(topic) {
            return Ok(Channel(i));
        }
        let schema_id = match self.schema_ids.get(schema) {
            Some(&id) => id,
            None => {
                let id = self
                    .writer
                    .add_schema(schema, "jsonschema", schemas::schema(schema).as_bytes())
                    .context("cannot add MCAP schema")?;
                self.schema_ids.insert(schema, id);
                id
            }
        };
        let id = self
            .writer
            .add_channel(schema_id, topic, "json", &BTreeMap::new())
            .context("cannot add MCAP channel")?;
        self.channels.push(ChannelRef {
            topic: topic.to_string(),
            id,
            seq: 0,
            count: 0,
        });
        self.by_topic
            .insert(topic.to_string(), self.channels.len() - 1);
        Ok(Channel(self.channels.len() - 1))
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
