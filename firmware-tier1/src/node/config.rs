//! What a node is configured with (rates, addresses, device settings, the link's retry policy)
//! and the settings it refuses.

use protocol::{FirmwareVersion, SensorId};

use super::backoff::Backoff;
use crate::lpr530al::{GyroConfig, OutputSelect};
use crate::{adxl345, hmc6343};

/// Largest [`Backoff::max_exponent`]: 2^16 slots is already far beyond any tick.
pub const MAX_BACKOFF_EXPONENT: u8 = 16;
/// Highest compass rate the HMC6343 gives, Hz (SENSORS.md).
pub const MAX_COMPASS_HZ: u16 = 10;
/// The firmware release this crate is.
pub const FIRMWARE_VERSION: FirmwareVersion = FirmwareVersion {
    major: 0,
    minor: 1,
    patch: 0,
};

/// Packet rate (thesis sec. 4.1: 30 or 60 Hz).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum SampleRate {
    /// 30 packets per second.
    Hz30,
    /// 60 packets per second.
    #[default]
    Hz60,
}

impl SampleRate {
    /// Packets per second.
    pub const fn hz(self) -> u16 {
        match self {
            SampleRate::Hz30 => 30,
            SampleRate::Hz60 => 60,
        }
    }

    /// Tick period, µs (rounded down).
    pub const fn period_us(self) -> u32 {
        1_000_000 / self.hz() as u32
    }
}

/// Everything a node is configured with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NodeConfig {
    /// The board's id in every header.
    pub sensor: SensorId,
    /// Packet rate.
    pub sample_rate: SampleRate,
    /// A full packet (with compass) every this many packets; the compass rate
    /// `sample_rate / compass_every` must not exceed [`MAX_COMPASS_HZ`].
    pub compass_every: u8,
    /// An announce every this many data packets (0: only at boot); see
    /// [`NodeConfig::announce_phase`] for which ones.
    pub announce_every: u16,
    /// 7-bit address of the I²C-to-serial bridge on the Tier-2 link.
    pub bridge_address: u8,
    /// 7-bit address of the ADXL345 on the local bus.
    pub accel_address: u8,
    /// ADXL345 settings.
    pub accel: adxl345::Config,
    /// HMC6343 settings.
    pub compass: hmc6343::Config,
    /// Gyro settings.
    pub gyro: GyroConfig,
    /// Retry policy on the link.
    pub backoff: Backoff,
    /// HMC6343 hard-iron user calibration at boot, ms of node clock from its start to its end
    /// (module docs); 0: never. The wearer turns the board steadily twice in that time: 360°
    /// about a horizontal axis and 360° level (the datasheet's turns; sim-bus `HardIronTurns`
    /// takes 32 s, the stm32f411 board's strap gives 40 s).
    pub hard_iron_calibration_ms: u32,
}

/// The bridge's default 7-bit address on the Tier-2 link (the thesis does not give the Gumstix
/// converter's; `sim-bus` uses the same).
pub const DEFAULT_BRIDGE_ADDRESS: u8 = 0x42;

impl NodeConfig {
    /// The garment's settings for board `sensor`: 60 Hz, compass every 6th packet (10 Hz),
    /// an announce every 10 s, no hard-iron calibration.
    pub const fn garment(sensor: SensorId) -> NodeConfig {
        NodeConfig {
            sensor,
            sample_rate: SampleRate::Hz60,
            compass_every: 6,
            announce_every: 600,
            bridge_address: DEFAULT_BRIDGE_ADDRESS,
            accel_address: adxl345::ADDRESS_ALT_LOW,
            accel: adxl345::Config {
                range: adxl345::Range::G16,
                full_resolution: true,
                rate: adxl345::DataRate::Hz100,
                low_power: false,
            },
            compass: hmc6343::Config {
                rate: Some(hmc6343::OutputRate::Hz10),
            },
            gyro: GyroConfig {
                select: OutputSelect::Amplified4xWith1xFallback,
                adc_reference_mv: 3300,
            },
            backoff: Backoff {
                slot_us: 400,
                max_exponent: 4,
                max_attempts: 12,
                budget_percent: 75,
                frame_time_us: 2_500,
            },
            hard_iron_calibration_ms: 0,
        }
    }

    /// The periodic announce goes before data packet `n` when `n % announce_every` equals
    /// this (and `n > 0`; packet 0 has the boot announce). It is spread by sensor id over the
    /// interval so the garment's nine announces do not reach the bridge's FIFO in the same
    /// tick: 9 × 30 extra bytes on top of a compass tick's 9 × 23 overflow a 256-byte FIFO
    /// draining at 115 200 baud (found on the simulated garment).
    pub const fn announce_phase(&self) -> u32 {
        let every = self.announce_every as u32;
        if every == 0 {
            return 0;
        }
        (1 + self.sensor.get() as u32 * every / protocol::MAX_SENSORS as u32) % every
    }

    /// Refuse settings the node cannot keep. Every [`NodeConfig::hard_iron_calibration_ms`]
    /// is fine: the node sums its time tick by tick, past the clock's wrap.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let rate = self.sample_rate.hz();
        if self.compass_every == 0 || rate > MAX_COMPASS_HZ * self.compass_every as u16 {
            return Err(ConfigError::CompassTooFast {
                sample_rate_hz: rate,
                compass_every: self.compass_every,
            });
        }
        if self.bridge_address > 0x7F || self.accel_address > 0x7F {
            return Err(ConfigError::BadAddress);
        }
        let b = &self.backoff;
        if b.max_attempts == 0 || b.budget_percent > 100 || b.max_exponent > MAX_BACKOFF_EXPONENT {
            return Err(ConfigError::BadBackoff);
        }
        Ok(())
    }
}

/// Settings [`NodeConfig::validate`] refuses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ConfigError {
    /// The compass would be read faster than [`MAX_COMPASS_HZ`] (or `compass_every` is 0).
    CompassTooFast {
        /// The configured packet rate.
        sample_rate_hz: u16,
        /// The configured compass interval.
        compass_every: u8,
    },
    /// An I²C address does not fit 7 bits.
    BadAddress,
    /// No attempts allowed, a budget over 100 %, or a window exponent over
    /// [`MAX_BACKOFF_EXPONENT`].
    BadBackoff,
}
