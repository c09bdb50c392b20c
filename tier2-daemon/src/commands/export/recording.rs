//! Reading a tier2 MCAP recording back: orientation estimates, ground truth, decoded packets
//! and the stick figure, per sensor, in time order. Shared by `tier2 export`, `tier2 plot` and
//! `tier2 calibrate`. Every problem names the file and what is missing or malformed.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use nalgebra::{Quaternion, UnitQuaternion};
use serde::Deserialize;

use crate::commands::progress::Progress;
use crate::record::topics;

/// Which channels to load (the others are skipped without parsing).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Want {
    /// `/sensor/N/orientation`.
    pub orientation: bool,
    /// `/truth/sensor/N/orientation`.
    pub truth: bool,
    /// `/sensor/N/packet`.
    pub packets: bool,
    /// `/raw`.
    pub raw: bool,
    /// `/body/scene` and `/truth/body/scene`.
    pub scene: bool,
}

/// One orientation message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrientationSample {
    /// Sample time, ns.
    pub t_ns: u64,
    /// Board → ENU.
    pub board: UnitQuaternion<f32>,
    /// Limb vector (segment x axis), ENU.
    pub limb: [f32; 3],
}

/// A sensor's orientation channel.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct OrientationTrack {
    /// Segment name as recorded (e.g. `left_forearm`).
    pub segment: String,
    /// Samples in time order.
    pub samples: Vec<OrientationSample>,
}

/// One decoded data or announce packet.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PacketSample {
    /// Arrival time, ns (0 for a raw capture without times).
    pub t_ns: u64,
    /// `half`, `full` or `announce`.
    pub kind: String,
    /// Compass frame named by the header.
    pub compass_frame: String,
    /// Devices flagged faulty.
    pub faults: Vec<String>,
    /// Gyro outputs sent from the 1× output.
    pub saturated: Vec<String>,
    /// ADXL345 counts.
    pub accel: Option<[i16; 3]>,
    /// Gyro counts A x, A z, B y, B z.
    pub gyro: Option<[u16; 4]>,
    /// Compass words heading, pitch, roll (tenths of a degree).
    pub compass: Option<[i32; 3]>,
    /// Announced data packets per second (announce packets).
    pub sample_rate_hz: Option<u16>,
}

/// One stick figure: the line list's point pairs (ENU, m).
#[derive(Debug, Clone, PartialEq)]
pub struct SceneFrame {
    /// Time, ns.
    pub t_ns: u64,
    /// Limb segments as (start, end).
    pub segments: Vec<([f32; 3], [f32; 3])>,
    /// Torso box centre.
    pub torso_center: [f32; 3],
    /// Torso box orientation.
    pub torso: UnitQuaternion<f32>,
    /// Torso box size.
    pub torso_size: [f32; 3],
}

/// What was read.
#[derive(Debug, Clone, Default)]
pub struct Recording {
    /// The file.
    pub path: PathBuf,
    /// Estimates per sensor id.
    pub orientation: BTreeMap<u8, OrientationTrack>,
    /// Truth per sensor id (simulated recordings).
    pub truth: BTreeMap<u8, OrientationTrack>,
    /// Packets per sensor id.
    pub packets: BTreeMap<u8, Vec<PacketSample>>,
    /// Raw bridge bytes, in order.
    pub raw: Vec<u8>,
    /// Estimated figures.
    pub scene: Vec<SceneFrame>,
    /// True figures.
    pub truth_scene: Vec<SceneFrame>,
    /// True if the file ended in a damaged record (what precedes it was read).
    pub truncated: bool,
}

#[derive(Deserialize)]
struct QuatJson {
    x: f32,
    y: f32,
    z: f32,
    w: f32,
}

#[derive(Deserialize)]
struct Vec3Json {
    x: f32,
    y: f32,
    z: f32,
}

#[derive(Deserialize)]
struct OrientationJson {
    segment: String,
    orientation: QuatJson,
    limb: Vec3Json,
}

#[derive(Deserialize)]
struct AnnounceJson {
    sample_rate_hz: u16,
}

#[derive(Deserialize)]
struct PacketJson {
    kind: String,
    #[serde(default)]
    compass_frame: String,
    #[serde(default)]
    faults: Vec<String>,
    #[serde(default)]
    saturated: Vec<String>,
    accel: Option<[i16; 3]>,
    gyro: Option<[u16; 4]>,
    compass: Option<[i32; 3]>,
    announce: Option<AnnounceJson>,
}

#[derive(Deserialize)]
struct RawJson {
    data: String,
}

#[derive(Deserialize)]
struct PoseJson {
    position: Vec3Json,
    orientation: QuatJson,
}

#[derive(Deserialize)]
struct CubeJson {
    pose: PoseJson,
    size: Vec3Json,
}

#[derive(Deserialize)]
struct LineJson {
    points: Vec<Vec3Json>,
}

#[derive(Deserialize)]
struct EntityJson {
    #[serde(default)]
    cubes: Vec<CubeJson>,
    #[serde(default)]
    lines: Vec<LineJson>,
}

#[derive(Deserialize)]
struct SceneJson {
    entities: Vec<EntityJson>,
}

fn quat(q: &QuatJson) -> Option<UnitQuaternion<f32>> {
    let v = Quaternion::new(q.w, q.x, q.y, q.z);
    let n = v.norm();
    (n.is_finite() && n > 1e-6).then(|| UnitQuaternion::from_quaternion(v))
}

fn v3(v: &Vec3Json) -> [f32; 3] {
    [v.x, v.y, v.z]
}

/// The sensor id in `/sensor/N/<leaf>` (or `/truth/sensor/N/<leaf>`).
fn sensor_of(topic: &str, prefix: &str, leaf: &str) -> Option<u8> {
    topic
        .strip_prefix(prefix)?
        .strip_suffix(leaf)?
        .parse::<u8>()
        .ok()
}

fn scene(t_ns: u64, s: &SceneJson) -> Option<SceneFrame> {
    let e = s.entities.first()?;
    let cube = e.cubes.first()?;
    let mut segments = Vec::new();
    for line in &e.lines {
        for pair in line.points.chunks_exact(2) {
            segments.push((v3(&pair[0]), v3(&pair[1])));
        }
    }
    Some(SceneFrame {
        t_ns,
        segments,
        torso_center: v3(&cube.pose.position),
        torso: quat(&cube.pose.orientation)?,
        torso_size: v3(&cube.size),
    })
}

/// Read the channels `want` names from the tier2 recording at `path`.
pub fn read(path: &Path, want: Want) -> Result<Recording> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    if !bytes.starts_with(b"\x89MCAP0\r\n") {
        bail!(
            "{} is not an MCAP recording (no MCAP magic at its start)",
            path.display()
        );
    }
    let mut rec = Recording {
        path: path.to_path_buf(),
        ..Recording::default()
    };
    let options: enumset::EnumSet<mcap::read::Options> = mcap::read::Options::IgnoreEndMagic.into();
    let stream = mcap::MessageStream::new_with_options(&bytes, options)
        .with_context(|| format!("{} is not a readable MCAP file", path.display()))?;
    let progress = Progress::spinner(&format!("reading {}, messages:", path.display()));
    for (n, item) in stream.enumerate() {
        if n % 4096 == 0 {
            progress.set_position(n as u64);
        }
        let msg = match item {
            Ok(m) => m,
            Err(e) => {
                tracing::warn!(file = %path.display(), error = %e,
                    "recording ends in a damaged record; using what precedes it");
                rec.truncated = true;
                break;
            }
        };
        let topic = msg.channel.topic.as_str();
        let t = msg.log_time;
        let bad = |what: &str| {
            format!(
                "{}: message {} on {topic} is not {what}",
                path.display(),
                msg.sequence
            )
        };
        if want.orientation || want.truth {
            let (map, id) = if let Some(id) = sensor_of(topic, "/sensor/", "/orientation") {
                (want.orientation.then_some(&mut rec.orientation), id)
            } else if let Some(id) = sensor_of(topic, "/truth/sensor/", "/orientation") {
                (want.truth.then_some(&mut rec.truth), id)
            } else {
                (None, 0)
            };
            if let Some(map) = map {
                let o: OrientationJson = serde_json::from_slice(&msg.data)
                    .with_context(|| bad("an etextile.Orientation"))?;
                let board = quat(&o.orientation)
                    .with_context(|| bad("an orientation with a non-zero quaternion"))?;
                let track = map.entry(id).or_default();
                if track.segment.is_empty() {
                    track.segment = o.segment;
                }
                track.samples.push(OrientationSample {
                    t_ns: t,
                    board,
                    limb: v3(&o.limb),
                });
                continue;
            }
        }
        if want.packets {
            if let Some(id) = sensor_of(topic, "/sensor/", "/packet") {
                let p: PacketJson =
                    serde_json::from_slice(&msg.data).with_context(|| bad("an etextile.Packet"))?;
                rec.packets.entry(id).or_default().push(PacketSample {
                    t_ns: t,
                    kind: p.kind,
                    compass_frame: p.compass_frame,
                    faults: p.faults,
                    saturated: p.saturated,
                    accel: p.accel,
                    gyro: p.gyro,
                    compass: p.compass,
                    sample_rate_hz: p.announce.map(|a| a.sample_rate_hz),
                });
                continue;
            }
        }
        if want.raw && topic == topics::RAW {
            let r: RawJson =
                serde_json::from_slice(&msg.data).with_context(|| bad("an etextile.RawChunk"))?;
            let data = crate::messages::unbase64(&r.data)
                .with_context(|| bad("a raw chunk with valid base64 data"))?;
            rec.raw.extend_from_slice(&data);
            continue;
        }
        if want.scene && (topic == topics::BODY_SCENE || topic == topics::TRUTH_SCENE) {
            let s: SceneJson =
                serde_json::from_slice(&msg.data).with_context(|| bad("a foxglove.SceneUpdate"))?;
            if let Some(f) = scene(t, &s) {
                if topic == topics::BODY_SCENE {
                    rec.scene.push(f);
                } else {
                    rec.truth_scene.push(f);
                }
            }
        }
    }
    progress.finish();
    for track in rec.orientation.values_mut().chain(rec.truth.values_mut()) {
        track.samples.sort_by_key(|s| s.t_ns);
    }
    for p in rec.packets.values_mut() {
        p.sort_by_key(|s| s.t_ns);
    }
    rec.scene.sort_by_key(|s| s.t_ns);
    rec.truth_scene.sort_by_key(|s| s.t_ns);
    Ok(rec)
}

/// Packets decoded from raw bridge bytes (a capture file or a recording's `/raw` channel), per
/// sensor. Frames that do not decode are skipped (the decoder resynchronises); times are 0.
pub fn packets_from_bytes(bytes: &[u8]) -> BTreeMap<u8, Vec<PacketSample>> {
    let mut out: BTreeMap<u8, Vec<PacketSample>> = BTreeMap::new();
    let mut decoder = protocol::Decoder::new();
    let mut push = |packet: &protocol::Packet| {
        let m = crate::messages::PacketMsg::new(0, packet);
        out.entry(m.sensor).or_default().push(PacketSample {
            t_ns: 0,
            kind: m.kind.to_string(),
            compass_frame: m.compass_frame.to_string(),
            faults: m.faults.names().iter().map(|s| s.to_string()).collect(),
            saturated: m.saturated.names().iter().map(|s| s.to_string()).collect(),
            accel: m.accel,
            gyro: m.gyro,
            compass: m.compass,
            sample_rate_hz: m.announce.map(|a| a.sample_rate_hz),
        });
    };
    for chunk in bytes.chunks(64 * 1024) {
        for packet in decoder.feed(chunk).flatten() {
            push(&packet);
        }
    }
    out
}

/// Nanoseconds → seconds.
pub fn secs(t_ns: u64) -> f64 {
    t_ns as f64 * 1e-9
}
