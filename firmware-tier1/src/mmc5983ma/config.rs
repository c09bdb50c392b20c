//! MMC5983MA settings the firmware chooses, as register values (datasheet Rev A, "Internal
//! Control 1" and "Internal Control 2").

/// Measurement bandwidth, `Internal Control 1` BW bits 1:0: a longer measurement is quieter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Bandwidth {
    /// 100 Hz, 8 ms per measurement, 0.4 mG rms: the datasheet's headline noise.
    #[default]
    Hz100,
    /// 200 Hz, 4 ms.
    Hz200,
    /// 400 Hz, 2 ms.
    Hz400,
    /// 800 Hz, 0.5 ms.
    Hz800,
}

impl Bandwidth {
    /// The BW bits.
    pub const fn bits(self) -> u8 {
        match self {
            Bandwidth::Hz100 => 0b00,
            Bandwidth::Hz200 => 0b01,
            Bandwidth::Hz400 => 0b10,
            Bandwidth::Hz800 => 0b11,
        }
    }

    /// Duration of one measurement, µs.
    pub const fn measurement_us(self) -> u32 {
        match self {
            Bandwidth::Hz100 => 8_000,
            Bandwidth::Hz200 => 4_000,
            Bandwidth::Hz400 => 2_000,
            Bandwidth::Hz800 => 500,
        }
    }
}

/// Continuous-mode rate, `Internal Control 2` Cm_freq bits 2:0.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum DataRate {
    /// 1 Hz.
    Hz1,
    /// 10 Hz.
    Hz10,
    /// 20 Hz.
    Hz20,
    /// 50 Hz.
    Hz50,
    /// 100 Hz: faster than the 60 Hz tick, and the quietest bandwidth still keeps up.
    #[default]
    Hz100,
    /// 200 Hz (needs a bandwidth of 200 Hz or more).
    Hz200,
    /// 1000 Hz (needs the 800 Hz bandwidth).
    Hz1000,
}

impl DataRate {
    /// The Cm_freq code.
    pub const fn code(self) -> u8 {
        match self {
            DataRate::Hz1 => 0b001,
            DataRate::Hz10 => 0b010,
            DataRate::Hz20 => 0b011,
            DataRate::Hz50 => 0b100,
            DataRate::Hz100 => 0b101,
            DataRate::Hz200 => 0b110,
            DataRate::Hz1000 => 0b111,
        }
    }

    /// The rate in hertz.
    pub const fn hz(self) -> u16 {
        match self {
            DataRate::Hz1 => 1,
            DataRate::Hz10 => 10,
            DataRate::Hz20 => 20,
            DataRate::Hz50 => 50,
            DataRate::Hz100 => 100,
            DataRate::Hz200 => 200,
            DataRate::Hz1000 => 1000,
        }
    }
}

/// How often continuous mode runs a SET pulse (`Prd_set`, bits 6:4, with `En_prd_set`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum PeriodicSet {
    /// Never: the offset drifts with temperature and after strong fields.
    Off,
    /// Every measurement.
    Every1,
    /// Every 25 measurements.
    Every25,
    /// Every 100 measurements: once a second at 100 Hz.
    #[default]
    Every100,
    /// Every 1000 measurements.
    Every1000,
}

impl PeriodicSet {
    /// `En_prd_set` and `Prd_set`, in place (bits 7:4).
    pub const fn bits(self) -> u8 {
        match self {
            PeriodicSet::Off => 0,
            PeriodicSet::Every1 => 0x80,
            PeriodicSet::Every25 => 0x80 | (0b001 << 4),
            PeriodicSet::Every100 => 0x80 | (0b011 << 4),
            PeriodicSet::Every1000 => 0x80 | (0b110 << 4),
        }
    }
}

/// The configuration the driver writes in [`super::Mmc5983ma::init`] and keeps as its shadow
/// (the part's control registers cannot be read back).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Config {
    /// Measurement bandwidth.
    pub bandwidth: Bandwidth,
    /// Continuous-mode rate.
    pub rate: DataRate,
    /// Automatic SET/RESET (`Auto_SR_en`).
    pub auto_set_reset: bool,
    /// Periodic SET in continuous mode (only acts with `auto_set_reset`).
    pub periodic_set: PeriodicSet,
}

impl Default for Config {
    /// 100 Hz bandwidth, 100 Hz continuous, automatic SET/RESET with a SET every 100
    /// measurements: what the garment runs.
    fn default() -> Self {
        Config {
            bandwidth: Bandwidth::Hz100,
            rate: DataRate::Hz100,
            auto_set_reset: true,
            periodic_set: PeriodicSet::Every100,
        }
    }
}

impl Config {
    /// Whether one measurement at this bandwidth fits in one period of the rate (datasheet:
    /// 200 Hz needs BW = 01 or faster, 1000 Hz BW = 11).
    pub const fn is_valid(&self) -> bool {
        (self.bandwidth.measurement_us() as u64) * (self.rate.hz() as u64) <= 1_000_000
    }

    /// The `Internal Control 0` value (its other bits are one-shot commands, written as 0).
    pub const fn internal_control_0(&self) -> u8 {
        if self.auto_set_reset {
            super::registers::IC0_AUTO_SR_EN
        } else {
            0
        }
    }

    /// The `Internal Control 1` value: bandwidth, all three channels on.
    pub const fn internal_control_1(&self) -> u8 {
        self.bandwidth.bits()
    }

    /// The `Internal Control 2` value: continuous mode at the rate, and the periodic SET.
    pub const fn internal_control_2(&self) -> u8 {
        let set = if self.auto_set_reset {
            self.periodic_set.bits()
        } else {
            0
        };
        set | super::registers::IC2_CMM_EN | self.rate.code()
    }
}
