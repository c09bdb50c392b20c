//! The pipeline's counters and the snapshot of them it emits once a second
//! ([`crate::Event::Diagnostics`]; recorded as `etextile.Diagnostics`).

use serde::{Deserialize, Serialize};

/// Counters of the pipeline itself.
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema,
)]
pub struct PipelineCounters {
    /// Chunks taken.
    pub chunks: u64,
    /// Packets decoded, all sources.
    pub packets: u64,
    /// Packets from sensor ids the configuration does not place.
    pub unplaced_packets: u64,
    /// Estimates produced.
    pub estimates: u64,
    /// Stick-figure frames produced.
    pub body_frames: u64,
    /// Decode errors, all sources.
    pub decode_errors: u64,
}

/// A snapshot of the decoders', the queue's and every sensor's counters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Diagnostics {
    /// When, pipeline ns (the recorded message carries it as its `timestamp`).
    #[serde(skip)]
    pub t_ns: u64,
    /// Frames accepted, all sources.
    pub frames_accepted: u64,
    /// Frames rejected, all sources.
    pub frames_rejected: u64,
    /// CRC errors, all sources.
    pub crc_errors: u64,
    /// Bytes of rejected frames.
    pub bytes_discarded: u64,
    /// Bytes dropped before decoding (queue full).
    pub bytes_dropped: u64,
    /// Pipeline counters.
    pub pipeline: PipelineCounters,
    /// Per sensor.
    pub sensors: Vec<SensorDiagnostics>,
}

/// One sensor's line in [`Diagnostics`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct SensorDiagnostics {
    /// Id.
    pub sensor: u8,
    /// Segment.
    pub segment: String,
    /// Data packets.
    pub packets: u64,
    /// Lost packets.
    pub lost: u64,
    /// Arrival rate, Hz.
    pub rate_hz: f64,
    /// Current faults.
    pub faults: Vec<String>,
    /// Current compass frame.
    pub frame: String,
}

/// The names of the faults set in `f`, as recorded.
pub fn fault_names(f: &protocol::Faults) -> Vec<String> {
    [
        (f.accel, "accel"),
        (f.gyro_a, "gyro_a"),
        (f.gyro_b, "gyro_b"),
        (f.compass, "compass"),
    ]
    .into_iter()
    .filter(|(on, _)| *on)
    .map(|(_, n)| n.to_string())
    .collect()
}

/// The compass frames by their lower-case names, as recorded.
pub const COMPASS_FRAMES: [(protocol::CompassFrame, &str); 3] = [
    (protocol::CompassFrame::Level, "level"),
    (protocol::CompassFrame::UprightSideways, "upright_sideways"),
    (protocol::CompassFrame::UprightFront, "upright_front"),
];

/// Lower-case name of a compass frame, as recorded.
pub fn frame_name(frame: protocol::CompassFrame) -> &'static str {
    COMPASS_FRAMES
        .iter()
        .find(|(f, _)| *f == frame)
        .map_or("level", |(_, n)| n)
}

/// The compass frame of a recorded name.
pub fn frame_from_name(name: &str) -> Option<protocol::CompassFrame> {
    COMPASS_FRAMES
        .iter()
        .find(|(_, n)| *n == name)
        .map(|(f, _)| *f)
}
