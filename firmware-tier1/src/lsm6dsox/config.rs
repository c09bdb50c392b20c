//! LSM6DSOX settings the firmware chooses, as register values (datasheet DS12814 sec. 9.14,
//! 9.15: CTRL1_XL and CTRL2_G; Table 2 for the sensitivities).

/// Accelerometer full scale, `CTRL1_XL` FS_XL bits 3:2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum AccelRange {
    /// ±2 g, 0.061 mg/LSB.
    G2,
    /// ±4 g, 0.122 mg/LSB.
    G4,
    /// ±8 g, 0.244 mg/LSB.
    G8,
    /// ±16 g, 0.488 mg/LSB: the most headroom, as the ADXL345 default (thesis sec. 3.1.1).
    #[default]
    G16,
}

impl AccelRange {
    /// The FS_XL bits (note the order: 01 is ±16 g, not ±4 g).
    pub const fn bits(self) -> u8 {
        match self {
            AccelRange::G2 => 0b00,
            AccelRange::G16 => 0b01,
            AccelRange::G4 => 0b10,
            AccelRange::G8 => 0b11,
        }
    }

    /// Typical sensitivity, µg/LSB (Table 2 LA_So: 0.061, 0.122, 0.244, 0.488 mg/LSB).
    pub const fn ug_per_lsb(self) -> u32 {
        match self {
            AccelRange::G2 => 61,
            AccelRange::G4 => 122,
            AccelRange::G8 => 244,
            AccelRange::G16 => 488,
        }
    }

    /// Full scale, g.
    pub const fn full_scale_g(self) -> u8 {
        match self {
            AccelRange::G2 => 2,
            AccelRange::G4 => 4,
            AccelRange::G8 => 8,
            AccelRange::G16 => 16,
        }
    }
}

/// Gyroscope full scale, `CTRL2_G` FS_G bits 3:2 and FS_125 bit 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum GyroRange {
    /// ±125 °/s, 4.375 m°/s per LSB.
    Dps125,
    /// ±250 °/s, 8.75 m°/s per LSB.
    Dps250,
    /// ±500 °/s, 17.5 m°/s per LSB.
    Dps500,
    /// ±1000 °/s, 35 m°/s per LSB.
    Dps1000,
    /// ±2000 °/s, 70 m°/s per LSB: a swung forearm passes 1000 °/s, and even here one LSB
    /// (0.07 °/s) is 14× finer than the thesis' 10-bit ADC on the LPR530AL's 4× output.
    #[default]
    Dps2000,
}

impl GyroRange {
    /// The FS_G and FS_125 bits, in place (bits 3:1).
    pub const fn bits(self) -> u8 {
        match self {
            GyroRange::Dps125 => 0b0010,
            GyroRange::Dps250 => 0b0000,
            GyroRange::Dps500 => 0b0100,
            GyroRange::Dps1000 => 0b1000,
            GyroRange::Dps2000 => 0b1100,
        }
    }

    /// Typical sensitivity, µ°/s per LSB (Table 2 G_So: 4.375 … 70 mdps/LSB).
    pub const fn udps_per_lsb(self) -> u32 {
        match self {
            GyroRange::Dps125 => 4_375,
            GyroRange::Dps250 => 8_750,
            GyroRange::Dps500 => 17_500,
            GyroRange::Dps1000 => 35_000,
            GyroRange::Dps2000 => 70_000,
        }
    }

    /// Full scale, °/s.
    pub const fn full_scale_dps(self) -> u16 {
        match self {
            GyroRange::Dps125 => 125,
            GyroRange::Dps250 => 250,
            GyroRange::Dps500 => 500,
            GyroRange::Dps1000 => 1000,
            GyroRange::Dps2000 => 2000,
        }
    }
}

/// Output data rate in high-performance mode, the ODR_XL / ODR_G code (bits 7:4; the same code
/// table for both sensors, datasheet Tables 52 and 55).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum DataRate {
    /// 52 Hz.
    Hz52,
    /// 104 Hz: above the 60 Hz tick, so every tick reads a fresh sample.
    #[default]
    Hz104,
    /// 208 Hz.
    Hz208,
    /// 416 Hz.
    Hz416,
}

impl DataRate {
    /// The ODR code (bits 7:4 of CTRL1_XL / CTRL2_G, unshifted).
    pub const fn code(self) -> u8 {
        match self {
            DataRate::Hz52 => 0b0011,
            DataRate::Hz104 => 0b0100,
            DataRate::Hz208 => 0b0101,
            DataRate::Hz416 => 0b0110,
        }
    }

    /// The nominal rate in hertz (12.5 · 2^(code − 1), rounded as the datasheet writes it).
    pub const fn hz(self) -> u16 {
        match self {
            DataRate::Hz52 => 52,
            DataRate::Hz104 => 104,
            DataRate::Hz208 => 208,
            DataRate::Hz416 => 416,
        }
    }
}

/// The configuration the driver writes in [`super::Lsm6dsox::init`] and keeps as its shadow.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Config {
    /// Accelerometer full scale.
    pub accel_range: AccelRange,
    /// Gyroscope full scale.
    pub gyro_range: GyroRange,
    /// Output data rate of both sensors (one rate keeps their samples paired).
    pub rate: DataRate,
}

impl Config {
    /// The `CTRL1_XL` value: ODR and full scale, LPF2 off (bandwidth ODR/2).
    pub const fn ctrl1_xl(&self) -> u8 {
        (self.rate.code() << 4) | (self.accel_range.bits() << 2)
    }

    /// The `CTRL2_G` value: ODR and full scale.
    pub const fn ctrl2_g(&self) -> u8 {
        (self.rate.code() << 4) | self.gyro_range.bits()
    }
}
