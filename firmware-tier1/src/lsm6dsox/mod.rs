//! ST LSM6DSOX 6-axis IMU (accelerometer + gyroscope) on I²C: the current part that replaces
//! the thesis' ADXL345 and both LPR530AL gyros on one chip (issue 29; `docs/hardware.md`).
//!
//! # Chip facts (ST datasheet DS12814; in SENSORS.md's form)
//!
//! - 7-bit address 0x6A (SDO/SA0 low) or 0x6B (high) (sec. 6.1.1, "I²C operation"). Multi-byte
//!   reads auto-increment while `CTRL3_C.IF_INC` is set, which it is after reset (sec. 9.16).
//! - Registers (sec. 8): `0x0F WHO_AM_I` = 0x6C (the LSM6DSO reads the same); `0x10 CTRL1_XL`
//!   (ODR_XL bits 7:4, FS_XL bits 3:2: 00 ±2 g, 01 ±16 g, 10 ±4 g, 11 ±8 g); `0x11 CTRL2_G`
//!   (ODR_G bits 7:4, FS_G bits 3:2: 00 ±250, 01 ±500, 10 ±1000, 11 ±2000 °/s; bit 1 FS_125);
//!   `0x12 CTRL3_C` (bit 6 BDU, bit 2 IF_INC, bit 0 SW_RESET; reset value 0x04); `0x18 CTRL9_XL`
//!   (bit 1 I3C_disable); `0x1E STATUS_REG` (bit 2 TDA, bit 1 GDA, bit 0 XLDA);
//!   `0x20..0x21 OUT_TEMP`; `0x22..0x27 OUTX/Y/Z_G`; `0x28..0x2D OUTX/Y/Z_A` — each word
//!   little-endian (low byte first), two's complement.
//! - ODR codes (both sensors, Tables 52/55): 0 power-down, 1 12.5 Hz, 2 26 Hz, 3 52 Hz,
//!   4 104 Hz, 5 208 Hz, 6 416 Hz, 7 833 Hz, 8 1.66 kHz, 9 3.33 kHz, 10 6.66 kHz. Power-up state:
//!   both sensors in power-down, so the data registers hold 0 until an ODR is written.
//! - Sensitivity (Table 2, typical): accel 0.061 / 0.122 / 0.244 / 0.488 mg/LSB at ±2/4/8/16 g;
//!   gyro 4.375 / 8.75 / 17.5 / 35 / 70 m°/s per LSB at ±125/250/500/1000/2000 °/s.
//! - Offsets (Table 2, typical): zero-g level ±20 mg; zero-rate level ±1 °/s.
//! - Noise density, high-performance mode (Table 2, typical): accel 70 µg/√Hz at ±2 g (larger at
//!   higher full scales); gyro 3.8 m°/s/√Hz, independent of ODR and full scale. At 104 Hz with
//!   the ODR/2 bandwidth that is about 0.5 mg and 0.03 °/s rms, against the ADXL345's 3.9 mg
//!   and the LPR530AL's ≈ 0.5 °/s (`docs/hardware.md`).
//! - `CTRL8_XL.XL_FS_MODE` (left at its reset 0) keeps FS_XL 01 meaning ±16 g; set, 01 means
//!   ±2 g. The register codes above agree with ST's own `lsm6dsox_reg.h`
//!   (github.com/STMicroelectronics/lsm6dsox-pid); the Table 2 figures are from the datasheet
//!   and still to be re-checked against the PDF.
//! - `BDU` keeps a word's two bytes from one sample; without it a read straddling an update can
//!   mix bytes of two samples. This driver sets it.
//!
//! Chip axes: x, y, z as printed on the breakout; the board mounts the breakout square, so
//! they are the board's axes (docs/frames.md). Angular rate is positive counter-clockwise seen
//! from the axis' tip (sec. 4.6.1), the same sense as the thesis gyros.
//!
//! ```
//! # use embedded_hal_mock::eh1::i2c::{Mock, Transaction};
//! use firmware_tier1::lsm6dsox::{Lsm6dsox, Config, ADDRESS_SA0_LOW};
//! # let bus = Mock::new(&[
//! #     Transaction::write_read(0x6A, vec![0x0F], vec![0x6C]),
//! #     Transaction::write(0x6A, vec![0x12, 0x44]),
//! #     Transaction::write(0x6A, vec![0x18, 0xE2]),
//! #     Transaction::write(0x6A, vec![0x10, 0x44]),
//! #     Transaction::write(0x6A, vec![0x11, 0x4C]),
//! #     Transaction::write_read(0x6A, vec![0x22], vec![1, 0, 0xFF, 0xFF, 0, 1, 0, 0, 0, 0, 0x00, 0x08]),
//! # ]);
//! let mut imu = Lsm6dsox::new(bus, ADDRESS_SA0_LOW, Config::default());
//! imu.init().unwrap();
//! let s = imu.read_raw().unwrap();
//! assert_eq!((s.gyro.x, s.gyro.y, s.gyro.z), (1, -1, 256));
//! assert_eq!(s.accel.z, 2048); // 1 g at ±16 g: 1000 / 0.488
//! # imu.release().done();
//! ```

mod config;
pub mod registers;

pub use config::{AccelRange, Config, DataRate, GyroRange};

use embedded_hal::i2c::I2c;
use registers::*;

/// 7-bit address with SDO/SA0 low (Adafruit's LSM6DSOX breakout as shipped).
pub const ADDRESS_SA0_LOW: u8 = 0x6A;
/// 7-bit address with SDO/SA0 high.
pub const ADDRESS_SA0_HIGH: u8 = 0x6B;

/// What can go wrong talking to the LSM6DSOX.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Error<E> {
    /// The I²C bus reported an error (NACK: the part is absent or unpowered).
    Bus(E),
    /// `WHO_AM_I` did not read 0x6C: something else answers at this address.
    WrongDeviceId(u8),
}

/// Three axes in raw counts, as the output registers hold them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct RawAxes {
    /// Chip (and board) x.
    pub x: i16,
    /// Chip y.
    pub y: i16,
    /// Chip z.
    pub z: i16,
}

/// One burst of both sensors: the gyro and accel words of the latest samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct RawSample {
    /// Angular rate counts ([`GyroRange::udps_per_lsb`] each).
    pub gyro: RawAxes,
    /// Acceleration counts ([`AccelRange::ug_per_lsb`] each).
    pub accel: RawAxes,
}

/// Which sensors have a sample not yet read (`STATUS_REG`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct DataReady {
    /// XLDA.
    pub accel: bool,
    /// GDA.
    pub gyro: bool,
}

/// The LSM6DSOX driver; owns its bus (share one with `embedded-hal-bus` devices).
#[derive(Debug)]
pub struct Lsm6dsox<I2C> {
    i2c: I2C,
    address: u8,
    /// Shadow of what `init` wrote, so a setting change needs no read-modify-write.
    config: Config,
}

impl<I2C: I2c> Lsm6dsox<I2C> {
    /// A driver for the part at `address`; nothing is sent until [`Lsm6dsox::init`].
    pub fn new(i2c: I2C, address: u8, config: Config) -> Self {
        Lsm6dsox {
            i2c,
            address,
            config,
        }
    }

    /// Check `WHO_AM_I`, then set BDU with auto-increment, turn I3C off (plain I²C bus) and
    /// start both sensors at the configured rate and ranges. Also the re-initialisation after
    /// the part was lost.
    pub fn init(&mut self) -> Result<(), Error<I2C::Error>> {
        let id = self.read_register(WHO_AM_I)?;
        if id != DEVICE_ID {
            return Err(Error::WrongDeviceId(id));
        }
        self.write_register(CTRL3_C, CTRL3_C_BDU | CTRL3_C_IF_INC)?;
        self.write_register(CTRL9_XL, CTRL9_XL_RESET | CTRL9_XL_I3C_DISABLE)?;
        self.write_register(CTRL1_XL, self.config.ctrl1_xl())?;
        self.write_register(CTRL2_G, self.config.ctrl2_g())
    }

    /// The configuration last written (or to be written by `init`).
    pub fn config(&self) -> Config {
        self.config
    }

    /// The 7-bit address the driver talks to.
    pub fn address(&self) -> u8 {
        self.address
    }

    /// Change the accelerometer full scale; written at once from the shadow copy.
    pub fn set_accel_range(&mut self, range: AccelRange) -> Result<(), Error<I2C::Error>> {
        let mut config = self.config;
        config.accel_range = range;
        self.write_register(CTRL1_XL, config.ctrl1_xl())?;
        self.config = config;
        Ok(())
    }

    /// Change the gyroscope full scale; written at once from the shadow copy.
    pub fn set_gyro_range(&mut self, range: GyroRange) -> Result<(), Error<I2C::Error>> {
        let mut config = self.config;
        config.gyro_range = range;
        self.write_register(CTRL2_G, config.ctrl2_g())?;
        self.config = config;
        Ok(())
    }

    /// Change both sensors' output data rate; written at once from the shadow copy. Two
    /// writes: if the second fails the accelerometer already runs at the new rate while the
    /// shadow keeps the old one, so call this (or `init`) again.
    pub fn set_rate(&mut self, rate: DataRate) -> Result<(), Error<I2C::Error>> {
        let mut config = self.config;
        config.rate = rate;
        self.write_register(CTRL1_XL, config.ctrl1_xl())?;
        self.write_register(CTRL2_G, config.ctrl2_g())?;
        self.config = config;
        Ok(())
    }

    /// Which sensors have a sample not read yet.
    pub fn data_ready(&mut self) -> Result<DataReady, Error<I2C::Error>> {
        let s = self.read_register(STATUS_REG)?;
        Ok(DataReady {
            accel: s & STATUS_XLDA != 0,
            gyro: s & STATUS_GDA != 0,
        })
    }

    /// Read gyro and accel in one 12-byte burst from `OUTX_L_G` (auto-increment; with BDU set
    /// each word is whole).
    pub fn read_raw(&mut self) -> Result<RawSample, Error<I2C::Error>> {
        let mut d = [0u8; 12];
        self.i2c
            .write_read(self.address, &[OUTX_L_G], &mut d)
            .map_err(Error::Bus)?;
        let word = |i: usize| i16::from_le_bytes([d[2 * i], d[2 * i + 1]]);
        Ok(RawSample {
            gyro: RawAxes {
                x: word(0),
                y: word(1),
                z: word(2),
            },
            accel: RawAxes {
                x: word(3),
                y: word(4),
                z: word(5),
            },
        })
    }

    /// Give the bus back.
    pub fn release(self) -> I2C {
        self.i2c
    }

    fn read_register(&mut self, register: u8) -> Result<u8, Error<I2C::Error>> {
        let mut value = [0u8];
        self.i2c
            .write_read(self.address, &[register], &mut value)
            .map_err(Error::Bus)?;
        Ok(value[0])
    }

    fn write_register(&mut self, register: u8, value: u8) -> Result<(), Error<I2C::Error>> {
        self.i2c
            .write(self.address, &[register, value])
            .map_err(Error::Bus)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use embedded_hal::i2c::ErrorKind;
    use embedded_hal_mock::eh1::i2c::{Mock, Transaction as T};

    const A: u8 = ADDRESS_SA0_LOW;

    fn init_transactions(address: u8, ctrl1: u8, ctrl2: u8) -> [T; 5] {
        [
            T::write_read(address, vec![0x0F], vec![0x6C]),
            T::write(address, vec![0x12, 0x44]),
            T::write(address, vec![0x18, 0xE2]),
            T::write(address, vec![0x10, ctrl1]),
            T::write(address, vec![0x11, ctrl2]),
        ]
    }

    #[test]
    fn init_default_is_104hz_16g_2000dps() {
        let mut dev = Lsm6dsox::new(
            Mock::new(&init_transactions(A, 0x44, 0x4C)),
            A,
            Config::default(),
        );
        dev.init().unwrap();
        dev.release().done();
    }

    #[test]
    fn range_codes_follow_the_datasheet_order() {
        // FS_XL: 01 is ±16 g, 10 ±4 g, 11 ±8 g (CTRL1_XL table); FS_125 is bit 1 of CTRL2_G.
        let config = Config {
            accel_range: AccelRange::G4,
            gyro_range: GyroRange::Dps125,
            rate: DataRate::Hz208,
        };
        let b = ADDRESS_SA0_HIGH;
        let mut dev = Lsm6dsox::new(Mock::new(&init_transactions(b, 0x58, 0x52)), b, config);
        dev.init().unwrap();
        assert_eq!(dev.address(), 0x6B);
        dev.release().done();
        let c = |accel_range, gyro_range| Config {
            accel_range,
            gyro_range,
            rate: DataRate::Hz52,
        };
        assert_eq!(c(AccelRange::G2, GyroRange::Dps250).ctrl1_xl(), 0x30);
        assert_eq!(c(AccelRange::G8, GyroRange::Dps500).ctrl1_xl(), 0x3C);
        assert_eq!(c(AccelRange::G16, GyroRange::Dps500).ctrl2_g(), 0x34);
        assert_eq!(c(AccelRange::G16, GyroRange::Dps1000).ctrl2_g(), 0x38);
    }

    #[test]
    fn wrong_device_id_stops_init() {
        // 0x69 is the LSM6DS3's WHO_AM_I: a different register map, so not accepted.
        let mut dev = Lsm6dsox::new(
            Mock::new(&[T::write_read(A, vec![0x0F], vec![0x69])]),
            A,
            Config::default(),
        );
        assert_eq!(dev.init(), Err(Error::WrongDeviceId(0x69)));
        dev.release().done();
    }

    #[test]
    fn nack_is_a_bus_error() {
        let mut dev = Lsm6dsox::new(
            Mock::new(&[T::write_read(A, vec![0x0F], vec![0x00]).with_error(
                ErrorKind::NoAcknowledge(embedded_hal::i2c::NoAcknowledgeSource::Address),
            )]),
            A,
            Config::default(),
        );
        assert!(matches!(
            dev.init(),
            Err(Error::Bus(ErrorKind::NoAcknowledge(_)))
        ));
        dev.release().done();
    }

    #[test]
    fn read_raw_is_gyro_then_accel_little_endian() {
        let mut dev = Lsm6dsox::new(
            Mock::new(&[T::write_read(
                A,
                vec![0x22],
                vec![
                    0x00, 0x80, 0xFF, 0x7F, 0x34, 0x12, // gyro x, y, z
                    0xFE, 0xFF, 0x00, 0x00, 0x00, 0x08, // accel x, y, z
                ],
            )]),
            A,
            Config::default(),
        );
        let s = dev.read_raw().unwrap();
        assert_eq!(
            s.gyro,
            RawAxes {
                x: i16::MIN,
                y: i16::MAX,
                z: 0x1234
            }
        );
        assert_eq!(
            s.accel,
            RawAxes {
                x: -2,
                y: 0,
                z: 2048
            }
        );
        dev.release().done();
    }

    #[test]
    fn data_ready_reads_the_status_bits() {
        let mut dev = Lsm6dsox::new(
            Mock::new(&[
                T::write_read(A, vec![0x1E], vec![0x02]),
                T::write_read(A, vec![0x1E], vec![0x07]),
            ]),
            A,
            Config::default(),
        );
        assert_eq!(
            dev.data_ready().unwrap(),
            DataReady {
                accel: false,
                gyro: true
            }
        );
        assert_eq!(
            dev.data_ready().unwrap(),
            DataReady {
                accel: true,
                gyro: true
            }
        );
        dev.release().done();
    }

    #[test]
    fn setting_changes_write_from_the_shadow_copy() {
        let mut dev = Lsm6dsox::new(
            Mock::new(&[
                T::write(A, vec![0x10, 0x48]),
                T::write(A, vec![0x11, 0x44]),
                T::write(A, vec![0x10, 0x68]),
                T::write(A, vec![0x11, 0x64]),
            ]),
            A,
            Config::default(),
        );
        dev.set_accel_range(AccelRange::G4).unwrap();
        dev.set_gyro_range(GyroRange::Dps500).unwrap();
        dev.set_rate(DataRate::Hz416).unwrap();
        assert_eq!(
            dev.config(),
            Config {
                accel_range: AccelRange::G4,
                gyro_range: GyroRange::Dps500,
                rate: DataRate::Hz416
            }
        );
        dev.release().done();
    }

    #[test]
    fn failed_setting_change_keeps_the_shadow() {
        let mut dev = Lsm6dsox::new(
            Mock::new(&[T::write(A, vec![0x10, 0x4C]).with_error(ErrorKind::Bus)]),
            A,
            Config::default(),
        );
        assert_eq!(
            dev.set_accel_range(AccelRange::G8),
            Err(Error::Bus(ErrorKind::Bus))
        );
        assert_eq!(dev.config(), Config::default());
        dev.release().done();
    }

    #[test]
    fn sensitivities_are_table_2s() {
        assert_eq!(AccelRange::G16.ug_per_lsb(), 488);
        assert_eq!(AccelRange::G2.full_scale_g(), 2);
        assert_eq!(GyroRange::Dps2000.udps_per_lsb(), 70_000);
        assert_eq!(GyroRange::Dps125.full_scale_dps(), 125);
        assert_eq!(DataRate::Hz104.hz(), 104);
    }
}
