//! Reading a tier2 MCAP recording back, typed: orientation estimates, ground truth, the
//! packets as [`protocol::Packet`]s, the raw bridge bytes and the stick figure, per sensor, in
//! time order. The one reader of `tier2 export`, `plot`, `replay` and `calibrate`.
//!
//! Nothing in the file is trusted ([`container`]): a damaged chunk, record or message is
//! skipped and counted in [`Damage`], and what precedes and follows it is read; a recording cut
//! short yields its complete chunks. Only a file that cannot be read or is not MCAP at all is
//! an error.

pub mod container;
mod decode;
pub mod track;

pub use container::Damage;
pub use track::{
    AlignmentChange, OrientationSample, OrientationTrack, RawChunk, SceneFrame, TimedPacket,
};

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::topics;

/// Why a recording could not be read at all.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The file could not be read.
    #[error("cannot read {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the system said.
        #[source]
        source: std::io::Error,
    },
    /// A studio's recording (`tier2 studio`: topics `/<suit>/…`) read without naming a suit.
    #[error(
        "{} is a studio recording of {} suit(s): {}; name one with --suit NAME",
        path.display(), suits.len(), list(suits)
    )]
    StudioRecording {
        /// The file.
        path: PathBuf,
        /// The suits it holds.
        suits: Vec<String>,
    },
    /// The suit asked for is not in the recording.
    #[error(
        "{} holds no suit {suit:?}: {}",
        path.display(),
        if suits.is_empty() {
            "it is not a studio recording (read it without --suit)".to_string()
        } else {
            format!("its suits are {}", list(suits))
        }
    )]
    NoSuchSuit {
        /// The file.
        path: PathBuf,
        /// The suit asked for.
        suit: String,
        /// The suits it holds.
        suits: Vec<String>,
    },
    /// The file does not start with the MCAP magic.
    #[error("{} is not an MCAP recording (no MCAP magic at its start)", path.display())]
    NotMcap {
        /// The file.
        path: PathBuf,
    },
}

fn list(suits: &[String]) -> String {
    suits.join(", ")
}

/// Which channels to load (the others are skipped without parsing).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Want {
    /// In a studio's recording (topics `/<suit>/…`, `tier2 studio`), the suit whose channels
    /// to load; `None`: the recording's own, unprefixed channels.
    pub suit: Option<String>,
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
    /// `/body/calibration`.
    pub calibration: bool,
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
    /// Packets per sensor id, in time order.
    pub packets: BTreeMap<u8, Vec<TimedPacket>>,
    /// Raw bridge bytes, in recorded order.
    pub raw: Vec<RawChunk>,
    /// Estimated figures.
    pub scene: Vec<SceneFrame>,
    /// True figures.
    pub truth_scene: Vec<SceneFrame>,
    /// The boards' alignments, in time order, one per change.
    pub calibration: Vec<AlignmentChange>,
    /// The suits of a studio's recording (topics `/<suit>/sensor/…`, `/<suit>/raw`), found
    /// whatever [`Want::suit`] asked for: what to offer when the wanted one is absent.
    pub suits: std::collections::BTreeSet<String>,
    /// What was skipped.
    pub damage: Damage,
}

impl Recording {
    /// Nothing of a garment's own was read: no estimate, truth, packet or raw byte.
    fn has_no_sensor_data(&self) -> bool {
        self.orientation.is_empty()
            && self.truth.is_empty()
            && self.packets.is_empty()
            && self.raw.is_empty()
    }

    /// The packets of the `/raw` channel, decoded per source (each source is its own byte
    /// stream); times are `None`.
    pub fn packets_from_raw(&self) -> BTreeMap<u8, Vec<TimedPacket>> {
        let sources: std::collections::BTreeSet<usize> =
            self.raw.iter().map(|c| c.source).collect();
        let mut out: BTreeMap<u8, Vec<TimedPacket>> = BTreeMap::new();
        for source in sources {
            let mut decoder = protocol::Decoder::new();
            for chunk in self.raw.iter().filter(|c| c.source == source) {
                push_decoded(&mut out, &mut decoder, &chunk.bytes);
            }
        }
        out
    }
}

fn push_decoded(
    out: &mut BTreeMap<u8, Vec<TimedPacket>>,
    decoder: &mut protocol::Decoder,
    bytes: &[u8],
) {
    for packet in decoder.feed(bytes).flatten() {
        out.entry(packet.header().sensor.get())
            .or_default()
            .push(TimedPacket { t_ns: None, packet });
    }
}

/// Packets decoded from raw bridge bytes (a capture file), per sensor. Frames that do not
/// decode are skipped (the decoder resynchronises); times are `None`.
pub fn packets_from_bytes(bytes: &[u8]) -> BTreeMap<u8, Vec<TimedPacket>> {
    let mut out = BTreeMap::new();
    let mut decoder = protocol::Decoder::new();
    for chunk in bytes.chunks(64 * 1024) {
        push_decoded(&mut out, &mut decoder, chunk);
    }
    out
}

/// The sensor id in `/sensor/N/<leaf>` (or `/truth/sensor/N/<leaf>`).
fn sensor_of(topic: &str, prefix: &str, leaf: &str) -> Option<u8> {
    topic
        .strip_prefix(prefix)?
        .strip_suffix(leaf)?
        .parse::<u8>()
        .ok()
}

/// Read the channels `want` names from the tier2 recording at `path`.
pub fn read(path: &Path, want: Want) -> Result<Recording, RecordingError> {
    read_with_progress(path, want, &mut |_| {})
}

/// As [`read`], telling `progress` every 4096 messages how many it has read.
pub fn read_with_progress(
    path: &Path,
    want: Want,
    progress: &mut dyn FnMut(u64),
) -> Result<Recording, RecordingError> {
    let bytes = std::fs::read(path).map_err(|source| RecordingError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    read_bytes_with_progress(path, &bytes, want, progress)
}

/// Read the channels `want` names from a recording's `bytes` (`path` names it in errors and
/// in [`Recording::path`]).
pub fn read_bytes(path: &Path, bytes: &[u8], want: Want) -> Result<Recording, RecordingError> {
    read_bytes_with_progress(path, bytes, want, &mut |_| {})
}

/// As [`read_bytes`], telling `progress` every 4096 messages how many it has read.
pub fn read_bytes_with_progress(
    path: &Path,
    bytes: &[u8],
    want: Want,
    progress: &mut dyn FnMut(u64),
) -> Result<Recording, RecordingError> {
    if !bytes.starts_with(container::MAGIC) {
        return Err(RecordingError::NotMcap {
            path: path.to_path_buf(),
        });
    }
    let mut rec = Recording {
        path: path.to_path_buf(),
        ..Recording::default()
    };
    let mut n = 0u64;
    let mut bad_messages = 0usize;
    let damage = container::walk(bytes, &mut |msg: container::RawMessage<'_>| {
        if n % 4096 == 0 {
            progress(n);
        }
        n += 1;
        if !take(&mut rec, &want, msg) {
            bad_messages += 1;
        }
    });
    rec.damage = Damage {
        messages: bad_messages,
        ..damage
    };
    if !rec.damage.is_none() {
        tracing::warn!(file = %path.display(), "damaged recording: {}; using the rest", rec.damage);
    }
    for track in rec.orientation.values_mut().chain(rec.truth.values_mut()) {
        track.samples.sort_by_key(|s| s.t_ns);
    }
    for p in rec.packets.values_mut() {
        p.sort_by_key(|s| s.t_ns);
    }
    rec.scene.sort_by_key(|s| s.t_ns);
    rec.truth_scene.sort_by_key(|s| s.t_ns);
    rec.calibration.sort_by_key(|c| c.t_ns);
    rec.calibration.dedup_by_key(|c| c.t_ns);
    let suits: Vec<String> = rec.suits.iter().cloned().collect();
    match &want.suit {
        Some(suit) if !rec.suits.contains(suit) => Err(RecordingError::NoSuchSuit {
            path: path.to_path_buf(),
            suit: suit.clone(),
            suits,
        }),
        None if !suits.is_empty() && rec.has_no_sensor_data() => {
            Err(RecordingError::StudioRecording {
                path: path.to_path_buf(),
                suits,
            })
        }
        _ => Ok(rec),
    }
}

/// `topic` (`/alice/sensor/3/orientation`) as suit `alice` and its own topic
/// (`/sensor/3/orientation`), if it is a studio's copy of a suit's sensor or raw channel.
fn studio_topic(topic: &str) -> Option<(&str, &str)> {
    let rest = topic.strip_prefix('/')?;
    let slash = rest.find('/')?;
    let (suit, own) = rest.split_at(slash);
    let known = own.starts_with("/sensor/") || own == topics::RAW;
    (known && suit != "truth" && !suit.is_empty()).then_some((suit, own))
}

/// Files `msg` into `rec` if `want` asks for its channel; `false` if it is on a wanted
/// channel but is not that channel's message.
fn take(rec: &mut Recording, want: &Want, msg: container::RawMessage<'_>) -> bool {
    let t = msg.log_time;
    let studio = studio_topic(msg.topic);
    if let Some((suit, _)) = studio {
        if !rec.suits.contains(suit) {
            rec.suits.insert(suit.to_string());
        }
    }
    let topic = match (&want.suit, studio) {
        (None, _) => msg.topic,
        (Some(wanted), Some((suit, own))) if suit == wanted => own,
        (Some(wanted), None) => {
            // The suit's other channels (`/alice/body/scene`, …).
            match msg
                .topic
                .strip_prefix('/')
                .and_then(|t| t.strip_prefix(wanted.as_str()))
                .filter(|own| own.starts_with('/'))
            {
                Some(own) => own,
                None => return true,
            }
        }
        (Some(_), Some(_)) => return true,
    };
    let orientation = sensor_of(topic, "/sensor/", "/orientation")
        .filter(|_| want.orientation)
        .map(|id| (&mut rec.orientation, id, false))
        .or_else(|| {
            sensor_of(topic, "/truth/sensor/", "/orientation")
                .filter(|_| want.truth)
                .map(|id| (&mut rec.truth, id, true))
        });
    if let Some((map, id, truth)) = orientation {
        // The message's own sensor id and filter must be its channel's.
        let Some((segment, sample)) = decode::orientation(id, truth, msg.data) else {
            return false;
        };
        let track = map.entry(id).or_default();
        if track.segment.is_empty() {
            track.segment = segment;
        }
        track.samples.push(sample);
        return true;
    }
    if want.packets {
        if let Some(id) = sensor_of(topic, "/sensor/", "/packet") {
            // The packet's own id must be its channel's.
            let Some(packet) = decode::packet(msg.data).filter(|p| p.header().sensor.get() == id)
            else {
                return false;
            };
            rec.packets.entry(id).or_default().push(TimedPacket {
                t_ns: Some(t),
                packet,
            });
            return true;
        }
    }
    if want.raw && topic == topics::RAW {
        let Some((source, bytes)) = decode::raw(msg.data) else {
            return false;
        };
        rec.raw.push(RawChunk {
            t_ns: t,
            source,
            bytes,
        });
        return true;
    }
    if want.calibration && topic == topics::BODY_CALIBRATION {
        let Some(change) = decode::body_calibration(msg.data) else {
            return false;
        };
        rec.calibration.push(change);
        return true;
    }
    if want.scene && (topic == topics::BODY_SCENE || topic == topics::TRUTH_SCENE) {
        let Ok(frame) = decode::scene(msg.data) else {
            return false;
        };
        if let Some(f) = frame {
            if topic == topics::BODY_SCENE {
                rec.scene.push(f);
            } else {
                rec.truth_scene.push(f);
            }
        }
    }
    true
}

/// Nanoseconds → seconds.
pub fn secs(t_ns: u64) -> f64 {
    t_ns as f64 * 1e-9
}
