//! The analog side of a Tier-1 board: embedded-hal 1.0 has no ADC trait, so the firmware defines
//! the one it needs. A board HAL implements it over its ADC pins; `sim-bus` implements it over
//! its LPR530AL models.

/// The board's ten gyro lines and the converter range, shared with the simulated world.
pub use frames::board::{GyroChannel, ADC_MAX_COUNT};

/// One-shot conversions of the gyroscope outputs, in 10-bit counts (0..=1023).
pub trait GyroAdc {
    /// Error of the underlying converter (timeout, overrun, device absent).
    type Error: core::fmt::Debug;

    /// Convert one channel and return its count, 0..=[`ADC_MAX_COUNT`].
    fn read(&mut self, channel: GyroChannel) -> Result<u16, Self::Error>;
}
