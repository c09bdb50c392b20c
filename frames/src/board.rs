//! The wiring of a Tier-1 board that the simulated world and the firmware must agree on: the ten
//! analog gyroscope lines and the converter's range (thesis sec. 3.1.4, fig. 3.1; SENSORS.md).

/// The ten analog gyroscope outputs of one Tier-1 board: two LPR530AL chips, five outputs each.
/// Chip A is mounted to give the board's x and z rates, chip B (turned +90° about z) the board's
/// y and z rates; each axis at 4× and 1× gain, and each chip's reference voltage.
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
    /// All ten outputs, in a fixed order (board channel maps index into it).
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
