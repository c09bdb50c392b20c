//! What a recording is read into: per-sensor orientation tracks, packets with their arrival
//! times, raw bridge bytes, stick figures, alignment changes.

use std::collections::BTreeMap;

use nalgebra::UnitQuaternion;
use protocol::Packet;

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

/// A packet and when it arrived.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TimedPacket {
    /// Arrival time, ns; `None` for packets decoded from raw bytes (a capture file, or a
    /// recording's `/raw` channel), whose times are the chunks', not the packets'.
    pub t_ns: Option<u64>,
    /// The packet.
    pub packet: Packet,
}

/// One `/raw` message: bridge bytes as they arrived.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawChunk {
    /// Arrival time, ns.
    pub t_ns: u64,
    /// Source (serial port) index.
    pub source: usize,
    /// The bytes.
    pub bytes: Vec<u8>,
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

/// A change of the boards' alignment to their segments (`/body/calibration`: the one in force
/// at the start, and each N-pose re-take; the repeats between are dropped).
#[derive(Debug, Clone, PartialEq)]
pub struct AlignmentChange {
    /// When it took effect (`taken_at`), ns.
    pub t_ns: u64,
    /// Who asked: `configuration`, or the re-take's requester (`stdin`, `SIGUSR1`, …).
    pub source: String,
    /// The stages it came from.
    pub stage: String,
    /// `board_to_segment` per sensor id.
    pub sensors: BTreeMap<u8, UnitQuaternion<f32>>,
}
