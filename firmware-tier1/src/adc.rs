//! The analog side of a Tier-1 board: embedded-hal 1.0 has no ADC trait, so the firmware defines
//! the one it needs. A board HAL implements it over its ADC pins; `sim-bus` implements it over
//! its LPR530AL models.

/// The ten analog gyroscope outputs of one Tier-1 board (thesis sec. 3.1.4: two LPR530AL chips,
/// five outputs each). Chip A is mounted to give the board's x and z rates, chip B the board's
/// y and z rates (thesis fig. 3.1, SENSORS.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum GyroChannel {
    /// Chip A, x axis, 4× amplified output (±300 °/s).
    AX4,
    /// Chip A, z axis, 4× amplified output.
    AZ4,
    /// Chip A, x axis, 1× output (±1200 °/s).
    AX1,
    /// Chip A, z axis, 1× output.
    AZ1,
    /// Chip A reference voltage (zero-rate level).
    AVref,
    /// Chip B, y axis, 4× amplified output.
    BY4,
    /// Chip B, z axis, 4× amplified output.
    BZ4,
    /// Chip B, y axis, 1× output.
    BY1,
    /// Chip B, z axis, 1× output.
    BZ1,
    /// Chip B reference voltage.
    BVref,
}

impl GyroChannel {
    /// All ten channels, in a fixed order (board channel maps index into it).
    pub const ALL: [GyroChannel; 10] = [
        GyroChannel::AX4,
        GyroChannel::AZ4,
        GyroChannel::AX1,
        GyroChannel::AZ1,
        GyroChannel::AVref,
        GyroChannel::BY4,
        GyroChannel::BZ4,
        GyroChannel::BY1,
        GyroChannel::BZ1,
        GyroChannel::BVref,
    ];
}

/// Full-scale count of the 10-bit converter the thesis' PIC18 uses (sec. 3.1.4); boards with a
/// wider ADC scale their readings down to this so the wire format stays the same.
pub const ADC_MAX_COUNT: u16 = 1023;

/// One-shot conversions of the gyroscope outputs, in 10-bit counts (0..=1023).
pub trait GyroAdc {
    /// Error of the underlying converter (timeout, overrun, device absent).
    type Error: core::fmt::Debug;

    /// Convert one channel and return its count, 0..=[`ADC_MAX_COUNT`].
    fn read(&mut self, channel: GyroChannel) -> Result<u16, Self::Error>;
}
