//! ADXL345 settings the firmware chooses, as register values.

use super::registers::{BW_RATE_LOW_POWER, DATA_FORMAT_FULL_RES};

/// Measurement range, `DATA_FORMAT` bits 1:0.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Range {
    /// ±2 g.
    G2,
    /// ±4 g.
    G4,
    /// ±8 g.
    G8,
    /// ±16 g: the thesis did not know the peak limb acceleration in advance (sec. 3.1.1), so
    /// the firmware default leaves the most headroom.
    #[default]
    G16,
}

impl Range {
    /// The `DATA_FORMAT` range bits.
    pub const fn bits(self) -> u8 {
        match self {
            Range::G2 => 0b00,
            Range::G4 => 0b01,
            Range::G8 => 0b10,
            Range::G16 => 0b11,
        }
    }
}

/// Output data rate, `BW_RATE` bits 3:0 (the bandwidth is half of it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum DataRate {
    /// 25 Hz.
    Hz25,
    /// 50 Hz.
    Hz50,
    /// 100 Hz: above the 60 Hz tick, so every tick reads a fresh sample.
    #[default]
    Hz100,
    /// 200 Hz.
    Hz200,
}

impl DataRate {
    /// The `BW_RATE` rate code.
    pub const fn code(self) -> u8 {
        match self {
            DataRate::Hz25 => 0x08,
            DataRate::Hz50 => 0x09,
            DataRate::Hz100 => 0x0A,
            DataRate::Hz200 => 0x0B,
        }
    }

    /// The rate in hertz.
    pub const fn hz(self) -> u16 {
        match self {
            DataRate::Hz25 => 25,
            DataRate::Hz50 => 50,
            DataRate::Hz100 => 100,
            DataRate::Hz200 => 200,
        }
    }
}

/// The configuration the driver writes in [`super::Adxl345::init`] and keeps as its shadow copy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Config {
    /// Measurement range.
    pub range: Range,
    /// FULL_RES: 3.9 mg/LSB on every range instead of 10 bits over the range.
    pub full_resolution: bool,
    /// Output data rate.
    pub rate: DataRate,
    /// LOW_POWER: saves about a third of the current at the cost of noise (datasheet table 8).
    pub low_power: bool,
}

impl Default for Config {
    /// ±16 g, full resolution, 100 Hz, normal power: what the garment runs.
    fn default() -> Self {
        Config {
            range: Range::G16,
            full_resolution: true,
            rate: DataRate::Hz100,
            low_power: false,
        }
    }
}

impl Config {
    /// The `DATA_FORMAT` value: right-justified, 4-wire SPI bit clear, interrupts active high.
    pub const fn data_format(&self) -> u8 {
        let mut v = self.range.bits();
        if self.full_resolution {
            v |= DATA_FORMAT_FULL_RES;
        }
        v
    }

    /// The `BW_RATE` value.
    pub const fn bw_rate(&self) -> u8 {
        let mut v = self.rate.code();
        if self.low_power {
            v |= BW_RATE_LOW_POWER;
        }
        v
    }
}
