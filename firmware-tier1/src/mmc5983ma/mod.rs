//! MEMSIC MMC5983MA 3-axis AMR magnetometer on I²C: the current part that takes over the
//! thesis HMC6343's magnetic half (issue 29; `docs/hardware.md`). Unlike the HMC6343 it gives
//! the raw field, not heading: tilt compensation moves to the daemon, which already has the
//! accelerometer (`frames::compass`).
//!
//! # Chip facts (MEMSIC datasheet Rev A, 2019; in SENSORS.md's form)
//!
//! - 7-bit address 0x30, fixed ("I²C Interface"): one per local bus. Standard and fast mode
//!   (400 kHz). Multi-byte reads auto-increment from the written register address.
//! - Registers ("Register Map"): `0x00..0x05 Xout0, Xout1, Yout0, Yout1, Zout0, Zout1`
//!   (bits 17:10 then 9:2 of each axis, most significant byte first); `0x06 XYZout2` (bits 1:0
//!   of X in 7:6, Y in 5:4, Z in 3:2); `0x07 Tout`; `0x08 Status` (bit 0 Meas_M_Done, write 1
//!   to clear; bit 4 OTP_Rd_Done); `0x09..0x0C Internal Control 0..3`, **write-only**;
//!   `0x2F Product ID` = 0x30.
//! - Internal Control 0: bit 0 TM_M (one measurement), bit 3 SET, bit 4 RESET, bit 5
//!   Auto_SR_en. Internal Control 1: BW bits 1:0 (00 100 Hz / 8 ms, 01 200 Hz / 4 ms,
//!   10 400 Hz / 2 ms, 11 800 Hz / 0.5 ms), bit 7 SW_RST. Internal Control 2: Cm_freq bits 2:0
//!   (off, 1, 10, 20, 50, 100, 200, 1000 Hz; 200 Hz needs BW ≥ 01, 1000 Hz BW = 11), bit 3
//!   Cmm_en, Prd_set bits 6:4 (SET every 1, 25, 75, 100, 250, 500, 1000, 2000 measurements),
//!   bit 7 En_prd_set.
//! - Output: 18-bit unsigned, offset binary: 131 072 counts at zero field, 16 384 counts/G
//!   (0.0625 mG/count); full scale ±8 G (the Earth's field is about 0.5 G). A 16-bit read of
//!   the first six bytes gives 4096 counts/G around 32 768.
//! - Noise ("Electrical Characteristics", typical): 0.4 mG rms total at the 100 Hz bandwidth;
//!   heading accuracy ±0.5° claimed. The bridge offset is removed by SET/RESET (the two
//!   pulses flip the sensing direction; their difference cancels the offset), which Auto_SR_en
//!   does in hardware.
//!
//! The register map, bit positions and codes agree with SparkFun's MMC5983MA library (the
//! breakout's vendor); the noise figure is the datasheet's headline value.
//!
//! Chip axes: as printed on the breakout, mounted square to the board (docs/frames.md).
//!
//! ```
//! # use embedded_hal_mock::eh1::i2c::{Mock, Transaction};
//! use firmware_tier1::mmc5983ma::{Mmc5983ma, Config, ADDRESS};
//! # let bus = Mock::new(&[
//! #     Transaction::write_read(0x30, vec![0x2F], vec![0x30]),
//! #     Transaction::write(0x30, vec![0x0A, 0x00]),
//! #     Transaction::write(0x30, vec![0x09, 0x20]),
//! #     Transaction::write(0x30, vec![0x0B, 0xBD]),
//! #     Transaction::write_read(0x30, vec![0x00], vec![0x80, 0x00, 0x90, 0x00, 0x80, 0x00, 0x40]),
//! # ]);
//! let mut mag = Mmc5983ma::new(bus, Config::default());
//! mag.init().unwrap();
//! let f = mag.read_raw().unwrap();
//! assert_eq!(f.x, 131_073); // bits 1:0 of X come from XYZout2
//! assert_eq!(f.centred().1, 16_384); // +1 G along y
//! # mag.release().done();
//! ```

mod config;
pub mod registers;

pub use config::{Bandwidth, Config, DataRate, PeriodicSet};

use embedded_hal::i2c::I2c;
use registers::*;

/// The part's 7-bit address (fixed).
pub const ADDRESS: u8 = 0x30;

/// What can go wrong talking to the MMC5983MA.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Error<E> {
    /// The I²C bus reported an error (NACK: the part is absent or unpowered).
    Bus(E),
    /// `Product ID` did not read 0x30: something else answers at this address.
    WrongProductId(u8),
    /// The rate is faster than one measurement at the bandwidth allows
    /// ([`Config::is_valid`]); nothing was written.
    RateTooFastForBandwidth,
}

/// One field sample in raw 18-bit counts (unsigned, [`NULL_FIELD_18BIT`] at zero field).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct RawField {
    /// Chip (and board) x.
    pub x: u32,
    /// Chip y.
    pub y: u32,
    /// Chip z.
    pub z: u32,
}

impl RawField {
    /// Signed counts from the null-field output, x, y, z (16 384 per gauss typical).
    pub const fn centred(&self) -> (i32, i32, i32) {
        let n = NULL_FIELD_18BIT as i32;
        (self.x as i32 - n, self.y as i32 - n, self.z as i32 - n)
    }
}

/// The MMC5983MA driver; owns its bus (share one with `embedded-hal-bus` devices).
#[derive(Debug)]
pub struct Mmc5983ma<I2C> {
    i2c: I2C,
    /// Shadow of what `init` wrote: the control registers are write-only.
    config: Config,
}

impl<I2C: I2c> Mmc5983ma<I2C> {
    /// A driver for the part at [`ADDRESS`]; nothing is sent until [`Mmc5983ma::init`].
    pub fn new(i2c: I2C, config: Config) -> Self {
        Mmc5983ma { i2c, config }
    }

    /// Check the product ID, then set the bandwidth, automatic SET/RESET and continuous
    /// measurement at the configured rate. Also the re-initialisation after the part was lost.
    pub fn init(&mut self) -> Result<(), Error<I2C::Error>> {
        if !self.config.is_valid() {
            return Err(Error::RateTooFastForBandwidth);
        }
        let id = self.read_register(PRODUCT_ID_REG)?;
        if id != PRODUCT_ID {
            return Err(Error::WrongProductId(id));
        }
        self.write_config(self.config)
    }

    /// The configuration last written (or to be written by `init`).
    pub fn config(&self) -> Config {
        self.config
    }

    /// Change the settings: all three control registers are rewritten from `config` (they
    /// cannot be read, so there is nothing to modify in place).
    pub fn set_config(&mut self, config: Config) -> Result<(), Error<I2C::Error>> {
        if !config.is_valid() {
            return Err(Error::RateTooFastForBandwidth);
        }
        self.write_config(config)?;
        self.config = config;
        Ok(())
    }

    /// Whether a measurement completed since the flag was last cleared.
    pub fn data_ready(&mut self) -> Result<bool, Error<I2C::Error>> {
        Ok(self.read_register(STATUS)? & STATUS_MEAS_M_DONE != 0)
    }

    /// Clear Meas_M_Done (write 1 to it).
    pub fn clear_data_ready(&mut self) -> Result<(), Error<I2C::Error>> {
        self.write_register(STATUS, STATUS_MEAS_M_DONE)
    }

    /// Read the latest sample: seven bytes from `Xout0`, the 18-bit words assembled from the
    /// high, middle and `XYZout2` bits.
    pub fn read_raw(&mut self) -> Result<RawField, Error<I2C::Error>> {
        let mut d = [0u8; 7];
        self.i2c
            .write_read(ADDRESS, &[XOUT0], &mut d)
            .map_err(Error::Bus)?;
        let word = |i: usize, shift: u8| {
            ((d[2 * i] as u32) << 10)
                | ((d[2 * i + 1] as u32) << 2)
                | ((d[6] >> shift) & 0b11) as u32
        };
        Ok(RawField {
            x: word(0, 6),
            y: word(1, 4),
            z: word(2, 2),
        })
    }

    /// Give the bus back.
    pub fn release(self) -> I2C {
        self.i2c
    }

    fn write_config(&mut self, config: Config) -> Result<(), Error<I2C::Error>> {
        self.write_register(INTERNAL_CONTROL_1, config.internal_control_1())?;
        self.write_register(INTERNAL_CONTROL_0, config.internal_control_0())?;
        self.write_register(INTERNAL_CONTROL_2, config.internal_control_2())
    }

    fn read_register(&mut self, register: u8) -> Result<u8, Error<I2C::Error>> {
        let mut value = [0u8];
        self.i2c
            .write_read(ADDRESS, &[register], &mut value)
            .map_err(Error::Bus)?;
        Ok(value[0])
    }

    fn write_register(&mut self, register: u8, value: u8) -> Result<(), Error<I2C::Error>> {
        self.i2c
            .write(ADDRESS, &[register, value])
            .map_err(Error::Bus)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use embedded_hal::i2c::ErrorKind;
    use embedded_hal_mock::eh1::i2c::{Mock, Transaction as T};

    const A: u8 = ADDRESS;

    #[test]
    fn init_default_is_continuous_100hz_with_set_reset() {
        let mut dev = Mmc5983ma::new(
            Mock::new(&[
                T::write_read(A, vec![0x2F], vec![0x30]),
                T::write(A, vec![0x0A, 0x00]),
                T::write(A, vec![0x09, 0x20]),
                // En_prd_set, Prd_set 011 (100), Cmm_en, Cm_freq 101 (100 Hz)
                T::write(A, vec![0x0B, 0xBD]),
            ]),
            Config::default(),
        );
        dev.init().unwrap();
        dev.release().done();
    }

    #[test]
    fn init_without_set_reset_and_fast() {
        let config = Config {
            bandwidth: Bandwidth::Hz800,
            rate: DataRate::Hz1000,
            auto_set_reset: false,
            periodic_set: PeriodicSet::Every1,
        };
        let mut dev = Mmc5983ma::new(
            Mock::new(&[
                T::write_read(A, vec![0x2F], vec![0x30]),
                T::write(A, vec![0x0A, 0x03]),
                T::write(A, vec![0x09, 0x00]),
                T::write(A, vec![0x0B, 0x0F]),
            ]),
            config,
        );
        dev.init().unwrap();
        dev.release().done();
    }

    #[test]
    fn wrong_product_id_stops_init() {
        let mut dev = Mmc5983ma::new(
            Mock::new(&[T::write_read(A, vec![0x2F], vec![0x10])]),
            Config::default(),
        );
        assert_eq!(dev.init(), Err(Error::WrongProductId(0x10)));
        dev.release().done();
    }

    #[test]
    fn rate_too_fast_for_bandwidth_writes_nothing() {
        let config = Config {
            bandwidth: Bandwidth::Hz100,
            rate: DataRate::Hz200,
            ..Config::default()
        };
        assert!(!config.is_valid());
        let mut dev = Mmc5983ma::new(Mock::new(&[]), config);
        assert_eq!(dev.init(), Err(Error::RateTooFastForBandwidth));
        assert_eq!(dev.set_config(config), Err(Error::RateTooFastForBandwidth));
        assert!(Config {
            bandwidth: Bandwidth::Hz200,
            ..config
        }
        .is_valid());
        dev.release().done();
    }

    #[test]
    fn nack_is_a_bus_error() {
        let mut dev = Mmc5983ma::new(
            Mock::new(&[T::write_read(A, vec![0x2F], vec![0x00]).with_error(
                ErrorKind::NoAcknowledge(embedded_hal::i2c::NoAcknowledgeSource::Address),
            )]),
            Config::default(),
        );
        assert!(matches!(
            dev.init(),
            Err(Error::Bus(ErrorKind::NoAcknowledge(_)))
        ));
        dev.release().done();
    }

    #[test]
    fn read_raw_assembles_18_bit_words() {
        let mut dev = Mmc5983ma::new(
            Mock::new(&[T::write_read(
                A,
                vec![0x00],
                // X = 0x3FFFF, Y = 0, Z = 0x20000 + 2
                vec![0xFF, 0xFF, 0x00, 0x00, 0x80, 0x00, 0b1100_1000],
            )]),
            Config::default(),
        );
        let f = dev.read_raw().unwrap();
        assert_eq!(
            f,
            RawField {
                x: 0x3FFFF,
                y: 0,
                z: 0x20002
            }
        );
        assert_eq!(f.centred(), (131_071, -131_072, 2));
        dev.release().done();
    }

    #[test]
    fn data_ready_and_clear() {
        let mut dev = Mmc5983ma::new(
            Mock::new(&[
                T::write_read(A, vec![0x08], vec![0x11]),
                T::write(A, vec![0x08, 0x01]),
                T::write_read(A, vec![0x08], vec![0x10]),
            ]),
            Config::default(),
        );
        assert!(dev.data_ready().unwrap());
        dev.clear_data_ready().unwrap();
        assert!(!dev.data_ready().unwrap());
        dev.release().done();
    }

    #[test]
    fn set_config_rewrites_all_three_and_keeps_the_shadow_on_error() {
        let slow = Config {
            rate: DataRate::Hz10,
            periodic_set: PeriodicSet::Every25,
            ..Config::default()
        };
        let mut dev = Mmc5983ma::new(
            Mock::new(&[
                T::write(A, vec![0x0A, 0x00]),
                T::write(A, vec![0x09, 0x20]),
                T::write(A, vec![0x0B, 0x9A]),
                T::write(A, vec![0x0A, 0x01]).with_error(ErrorKind::Bus),
            ]),
            Config::default(),
        );
        dev.set_config(slow).unwrap();
        assert_eq!(dev.config(), slow);
        let faster = Config {
            bandwidth: Bandwidth::Hz200,
            ..slow
        };
        assert_eq!(dev.set_config(faster), Err(Error::Bus(ErrorKind::Bus)));
        assert_eq!(dev.config(), slow);
        dev.release().done();
    }
}
