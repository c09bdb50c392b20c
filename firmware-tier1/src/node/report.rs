//! What a tick did and what a node has done since boot.

use embedded_hal::i2c::ErrorKind;
use protocol::{CompassFrame, Faults, PacketKind, Saturation};

/// What became of one frame on the link.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Delivery {
    /// The bridge took it after `attempts` tries.
    Sent {
        /// Writes issued, 1 without a collision.
        attempts: u8,
    },
    /// Arbitration lost until the tick's time (or the attempt limit) ran out: dropped.
    OutOfTime {
        /// Writes issued.
        attempts: u8,
    },
    /// A link error other than arbitration loss (bridge NACK, bus fault): dropped at once.
    LinkError(ErrorKind),
}

impl Delivery {
    /// The bridge took the frame.
    pub const fn sent(&self) -> bool {
        matches!(self, Delivery::Sent { .. })
    }
}

/// What one tick did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TickReport {
    /// The data packet's sequence number.
    pub seq: u8,
    /// Half or full.
    pub kind: PacketKind,
    /// Its fate on the link.
    pub delivery: Delivery,
    /// The announce sent before it this tick, if one was due.
    pub announce: Option<Delivery>,
    /// Fault bits in the packet.
    pub faults: Faults,
    /// Compass frame in the packet's header.
    pub compass_frame: CompassFrame,
    /// Saturation bits in the packet.
    pub saturation: Saturation,
    /// Time the tick took, µs (by the board's clock).
    pub busy_us: u32,
}

/// Counters since boot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NodeStats {
    /// Data packets built (delivered or not).
    pub data_packets: u32,
    /// Data packets the bridge took.
    pub delivered: u32,
    /// Announce packets the bridge took.
    pub announces: u32,
    /// Writes repeated after an arbitration loss.
    pub retries: u32,
    /// Frames dropped because the tick's time ran out.
    pub dropped_out_of_time: u32,
    /// Frames dropped on other link errors.
    pub dropped_link_error: u32,
    /// Times a device went from good to faulty.
    pub device_faults: u32,
    /// Successful re-initialisations of a faulty device.
    pub recoveries: u32,
    /// Compass frame changes.
    pub frame_switches: u32,
    /// Longest tick, µs.
    pub max_busy_us: u32,
}
