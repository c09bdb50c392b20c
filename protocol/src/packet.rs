//! The packets a Tier-1 board sends (thesis sec. 4.2, fig. 4.2), as plain values.
//!
//! Every field is a raw count exactly as the chip or ADC produced it; conversion to SI units
//! needs the board's calibration and happens on the Tier-2 side.

use serde::{Deserialize, Serialize};

/// Number of distinct sensor ids the header can carry (4 bits).
pub const MAX_SENSORS: usize = 16;

/// A Tier-1 board's id, 0..=15.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct SensorId(u8);

impl SensorId {
    /// The id, if it fits the header's four bits.
    pub const fn new(id: u8) -> Option<SensorId> {
        if (id as usize) < MAX_SENSORS {
            Some(SensorId(id))
        } else {
            None
        }
    }

    /// The id in the low four bits of `byte` (the header's id nibble).
    pub const fn from_nibble(byte: u8) -> SensorId {
        SensorId(byte & 0x0F)
    }

    /// The id as a number, 0..=15.
    pub const fn get(self) -> u8 {
        self.0
    }

    /// The id as an index into per-sensor tables of [`MAX_SENSORS`] entries.
    pub const fn index(self) -> usize {
        self.0 as usize
    }
}

/// The frame the HMC6343's heading/pitch/roll words are expressed in (its orientation
/// commands 0x72–0x74; thesis sec. 3.1.3, 4.4). See `docs/frames.md`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub enum CompassFrame {
    /// Level: X forward, Z up (the default).
    #[default]
    Level,
    /// Upright sideways: X forward, Y up.
    UprightSideways,
    /// Upright flat front: Z forward, −X up (used when |pitch| > 60°).
    UprightFront,
}

/// Devices that did not answer when this packet was built. Their fields hold the last good
/// value (or zero) and must not be used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub struct Faults {
    /// The ADXL345 accelerometer.
    pub accel: bool,
    /// LPR530AL chip A (board x and z).
    pub gyro_a: bool,
    /// LPR530AL chip B (board y and z).
    pub gyro_b: bool,
    /// The HMC6343 compass.
    pub compass: bool,
}

impl Faults {
    /// True when no device is faulty.
    pub const fn none(&self) -> bool {
        !(self.accel || self.gyro_a || self.gyro_b || self.compass)
    }
}

/// Per gyro axis: the 4× output was saturated, so the 1× output's count was sent in its slot
/// (thesis sec. 3.1.2: 4× mode is ±300 °/s, 1× is ±1200 °/s).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub struct Saturation {
    /// Chip A, x axis.
    pub a_x: bool,
    /// Chip A, z axis.
    pub a_z: bool,
    /// Chip B, y axis.
    pub b_y: bool,
    /// Chip B, z axis.
    pub b_z: bool,
}

/// What every packet starts with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Header {
    /// Which board sent it.
    pub sensor: SensorId,
    /// Frame of the compass words (in half packets: the frame the board's compass is in now).
    pub compass_frame: CompassFrame,
    /// Devices not answering.
    pub faults: Faults,
    /// Gyro axes sent from the 1× output.
    pub saturation: Saturation,
    /// Per-sensor data-packet counter, wrapping at 256; gaps are lost packets and the step
    /// times the sample period is dt.
    pub seq: u8,
}

/// Raw ADXL345 counts, right-justified two's complement (DATAX0..DATAZ1). Fits 13 bits signed
/// (full resolution at ±16 g), so −4096..=4095.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub struct AccelCounts {
    /// Board x.
    pub x: i16,
    /// Board y.
    pub y: i16,
    /// Board z.
    pub z: i16,
}

/// Raw 10-bit ADC counts of the four rate outputs (4×, or 1× where saturated), 0..=1023.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub struct GyroCounts {
    /// Chip A, x axis (board x rate).
    pub a_x: u16,
    /// Chip A, z axis (board z rate).
    pub a_z: u16,
    /// Chip B, y axis (board y rate).
    pub b_y: u16,
    /// Chip B, z axis (board z rate, measured twice).
    pub b_z: u16,
}

/// HMC6343 heading data words, tenths of a degree, as the part sends them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub struct CompassWords {
    /// 0..=3600.
    pub heading: u16,
    /// −900..=900.
    pub pitch: i16,
    /// −1800..=1800.
    pub roll: i16,
}

/// Which LPR530AL a reference-voltage reading belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum GyroChip {
    /// Chip A (board x and z).
    A,
    /// Chip B (board y and z).
    B,
}

/// One chip's Vref (zero-rate reference) in 10-bit ADC counts. Full packets carry the two chips
/// in turn, so each chip's Vref arrives at half the compass rate (SPEC.md explains why).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct VrefReading {
    /// The chip measured.
    pub chip: GyroChip,
    /// 0..=1023.
    pub counts: u16,
}

/// Accelerometer and gyros only: sent on ticks without a compass reading.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct HalfPacket {
    /// Header.
    pub header: Header,
    /// ADXL345 counts.
    pub accel: AccelCounts,
    /// Gyro counts.
    pub gyro: GyroCounts,
}

/// Compass, accelerometer and gyros: sent on compass ticks (≤ 10 Hz).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct FullPacket {
    /// Header.
    pub header: Header,
    /// ADXL345 counts.
    pub accel: AccelCounts,
    /// Gyro counts.
    pub gyro: GyroCounts,
    /// HMC6343 heading/pitch/roll words.
    pub compass: CompassWords,
    /// One gyro chip's Vref.
    pub vref: VrefReading,
}

/// ADXL345 measurement range (DATA_FORMAT bits 1:0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub enum AccelRange {
    /// ±2 g.
    G2,
    /// ±4 g.
    G4,
    /// ±8 g.
    G8,
    /// ±16 g.
    #[default]
    G16,
}

/// How the gyro counts were produced.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub enum GyroMode {
    /// 4× outputs, the 1× output sent for a saturated axis (flagged per axis).
    #[default]
    Amplified4xWith1xFallback,
    /// 4× outputs only.
    Amplified4x,
    /// 1× outputs only.
    Normal1x,
}

/// The three numbers of a firmware release.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub struct FirmwareVersion {
    /// Major.
    pub major: u8,
    /// Minor.
    pub minor: u8,
    /// Patch.
    pub patch: u8,
}

/// Sent at boot and then periodically: what the per-sample packets need not repeat.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Announce {
    /// Protocol version the node speaks ([`crate::PROTOCOL_VERSION`]).
    pub protocol_version: u8,
    /// Firmware release.
    pub firmware: FirmwareVersion,
    /// Data packets per second (30 or 60 in the thesis).
    pub sample_rate_hz: u16,
    /// A full packet every this many data packets (6 at 60 Hz gives the 10 Hz compass).
    pub compass_every: u8,
    /// Accelerometer range.
    pub accel_range: AccelRange,
    /// ADXL345 FULL_RES bit (3.9 mg/LSB on every range).
    pub accel_full_resolution: bool,
    /// Gyro output selection.
    pub gyro_mode: GyroMode,
    /// ADC reference in millivolts (3300 on the thesis' board).
    pub adc_reference_mv: u16,
    /// Chip A's Vref now, 10-bit counts.
    pub vref_a: u16,
    /// Chip B's Vref now, 10-bit counts.
    pub vref_b: u16,
    /// An announce every this many data packets (0: only at boot).
    pub announce_every: u16,
}

/// The announce packet: header plus [`Announce`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct AnnouncePacket {
    /// Header; `seq` is the sequence number the next data packet will carry.
    pub header: Header,
    /// The node's configuration.
    pub announce: Announce,
}

/// Any packet on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Packet {
    /// Accelerometer + gyros.
    Half(HalfPacket),
    /// Compass + accelerometer + gyros.
    Full(FullPacket),
    /// Boot / periodic configuration.
    Announce(AnnouncePacket),
}

impl Packet {
    /// The header every kind carries.
    pub const fn header(&self) -> &Header {
        match self {
            Packet::Half(p) => &p.header,
            Packet::Full(p) => &p.header,
            Packet::Announce(p) => &p.header,
        }
    }

    /// The kind of this packet.
    pub const fn kind(&self) -> PacketKind {
        match self {
            Packet::Half(_) => PacketKind::Half,
            Packet::Full(_) => PacketKind::Full,
            Packet::Announce(_) => PacketKind::Announce,
        }
    }
}

/// The packet kinds, as the header's top two bits name them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PacketKind {
    /// 0b00.
    Half,
    /// 0b01.
    Full,
    /// 0b10.
    Announce,
}
