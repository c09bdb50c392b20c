//! Analog Devices ADXL345 three-axis accelerometer on I²C (thesis sec. 3.1.1; SENSORS.md).
//!
//! ```
//! # use embedded_hal_mock::eh1::i2c::{Mock, Transaction};
//! use firmware_tier1::adxl345::{Adxl345, Config, ADDRESS_ALT_LOW};
//! # let bus = Mock::new(&[
//! #     Transaction::write_read(0x53, vec![0x00], vec![0xE5]),
//! #     Transaction::write(0x53, vec![0x2D, 0x00]),
//! #     Transaction::write(0x53, vec![0x31, 0x0B]),
//! #     Transaction::write(0x53, vec![0x2C, 0x0A]),
//! #     Transaction::write(0x53, vec![0x2D, 0x08]),
//! #     Transaction::write_read(0x53, vec![0x32], vec![0x01, 0x00, 0xFF, 0xFF, 0x00, 0x01]),
//! # ]);
//! let mut accel = Adxl345::new(bus, ADDRESS_ALT_LOW, Config::default());
//! accel.init().unwrap();
//! let raw = accel.read_raw().unwrap();
//! assert_eq!((raw.x, raw.y, raw.z), (1, -1, 256));
//! # accel.release().done();
//! ```

mod config;
pub mod registers;

pub use config::{Config, DataRate, Range};

use embedded_hal::i2c::I2c;
use registers::*;

/// 7-bit address with the ALT ADDRESS pin low (the Tier-1 board's wiring).
pub const ADDRESS_ALT_LOW: u8 = 0x53;
/// 7-bit address with the ALT ADDRESS pin high.
pub const ADDRESS_ALT_HIGH: u8 = 0x1D;

/// What can go wrong talking to the ADXL345.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Error<E> {
    /// The I²C bus reported an error (NACK: the part is absent or unpowered).
    Bus(E),
    /// `DEVID` did not read 0xE5: something else answers at this address.
    WrongDeviceId(u8),
}

/// One sample in raw counts, right-justified two's complement as the data registers hold it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct RawAcceleration {
    /// Chip (and board) x.
    pub x: i16,
    /// Chip y.
    pub y: i16,
    /// Chip z.
    pub z: i16,
}

/// The ADXL345 driver; owns its bus (share one with `embedded-hal-bus` devices).
#[derive(Debug)]
pub struct Adxl345<I2C> {
    i2c: I2C,
    address: u8,
    /// Shadow of what `init` wrote, so a setting change needs no read-modify-write.
    config: Config,
}

impl<I2C: I2c> Adxl345<I2C> {
    /// A driver for the part at `address`; nothing is sent until [`Adxl345::init`].
    pub fn new(i2c: I2C, address: u8, config: Config) -> Self {
        Adxl345 {
            i2c,
            address,
            config,
        }
    }

    /// Check `DEVID`, then configure in standby and start measuring (datasheet: configure the
    /// part before setting the Measure bit). Also the re-initialisation after the part was lost.
    pub fn init(&mut self) -> Result<(), Error<I2C::Error>> {
        let id = self.read_register(DEVID)?;
        if id != DEVICE_ID {
            return Err(Error::WrongDeviceId(id));
        }
        self.write_register(POWER_CTL, 0)?;
        self.write_register(DATA_FORMAT, self.config.data_format())?;
        self.write_register(BW_RATE, self.config.bw_rate())?;
        self.write_register(POWER_CTL, POWER_CTL_MEASURE)
    }

    /// The configuration last written (or to be written by `init`).
    pub fn config(&self) -> Config {
        self.config
    }

    /// Change the range and resolution; written at once from the shadow copy.
    pub fn set_range(
        &mut self,
        range: Range,
        full_resolution: bool,
    ) -> Result<(), Error<I2C::Error>> {
        let mut config = self.config;
        config.range = range;
        config.full_resolution = full_resolution;
        self.write_register(DATA_FORMAT, config.data_format())?;
        self.config = config;
        Ok(())
    }

    /// Change the output data rate; written at once from the shadow copy.
    pub fn set_rate(&mut self, rate: DataRate) -> Result<(), Error<I2C::Error>> {
        let mut config = self.config;
        config.rate = rate;
        self.write_register(BW_RATE, config.bw_rate())?;
        self.config = config;
        Ok(())
    }

    /// Read x, y and z in one burst: a multi-byte read keeps the six registers of one sample
    /// together (datasheet "Register 0x32 to Register 0x37").
    pub fn read_raw(&mut self) -> Result<RawAcceleration, Error<I2C::Error>> {
        let mut data = [0u8; 6];
        self.i2c
            .write_read(self.address, &[DATAX0], &mut data)
            .map_err(Error::Bus)?;
        Ok(RawAcceleration {
            x: i16::from_le_bytes([data[0], data[1]]),
            y: i16::from_le_bytes([data[2], data[3]]),
            z: i16::from_le_bytes([data[4], data[5]]),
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

    const A: u8 = ADDRESS_ALT_LOW;

    fn init_transactions(format: u8, rate: u8) -> [T; 5] {
        [
            T::write_read(A, vec![0x00], vec![0xE5]),
            T::write(A, vec![0x2D, 0x00]),
            T::write(A, vec![0x31, format]),
            T::write(A, vec![0x2C, rate]),
            T::write(A, vec![0x2D, 0x08]),
        ]
    }

    #[test]
    fn init_default_is_16g_full_res_100hz() {
        let mut dev = Adxl345::new(
            Mock::new(&init_transactions(0x0B, 0x0A)),
            A,
            Config::default(),
        );
        dev.init().unwrap();
        dev.release().done();
    }

    #[test]
    fn init_other_settings_and_alternate_address() {
        let config = Config {
            range: Range::G4,
            full_resolution: false,
            rate: DataRate::Hz50,
            low_power: true,
        };
        let b = ADDRESS_ALT_HIGH;
        let mut dev = Adxl345::new(
            Mock::new(&[
                T::write_read(b, vec![0x00], vec![0xE5]),
                T::write(b, vec![0x2D, 0x00]),
                T::write(b, vec![0x31, 0x01]),
                T::write(b, vec![0x2C, 0x19]),
                T::write(b, vec![0x2D, 0x08]),
            ]),
            b,
            config,
        );
        dev.init().unwrap();
        dev.release().done();
    }

    #[test]
    fn wrong_device_id_stops_init() {
        let mut dev = Adxl345::new(
            Mock::new(&[T::write_read(A, vec![0x00], vec![0x1D])]),
            A,
            Config::default(),
        );
        assert_eq!(dev.init(), Err(Error::WrongDeviceId(0x1D)));
        dev.release().done();
    }

    #[test]
    fn nack_is_a_bus_error() {
        let mut dev = Adxl345::new(
            Mock::new(&[T::write_read(A, vec![0x00], vec![0x00]).with_error(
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
    fn read_raw_is_little_endian_twos_complement() {
        let mut dev = Adxl345::new(
            Mock::new(&[T::write_read(
                A,
                vec![0x32],
                vec![0x00, 0xF0, 0xFF, 0x0F, 0x34, 0x12],
            )]),
            A,
            Config::default(),
        );
        let raw = dev.read_raw().unwrap();
        assert_eq!(
            raw,
            RawAcceleration {
                x: -4096,
                y: 0x0FFF,
                z: 0x1234
            }
        );
        dev.release().done();
    }

    #[test]
    fn setting_changes_write_from_the_shadow_copy() {
        let mut dev = Adxl345::new(
            Mock::new(&[T::write(A, vec![0x31, 0x02]), T::write(A, vec![0x2C, 0x0B])]),
            A,
            Config::default(),
        );
        dev.set_range(Range::G8, false).unwrap();
        dev.set_rate(DataRate::Hz200).unwrap();
        assert_eq!(dev.config().data_format(), 0x02);
        assert_eq!(dev.config().bw_rate(), 0x0B);
        dev.release().done();
    }

    #[test]
    fn failed_setting_change_keeps_the_shadow() {
        let mut dev = Adxl345::new(
            Mock::new(&[T::write(A, vec![0x31, 0x02]).with_error(ErrorKind::Bus)]),
            A,
            Config::default(),
        );
        assert_eq!(
            dev.set_range(Range::G8, false),
            Err(Error::Bus(ErrorKind::Bus))
        );
        assert_eq!(dev.config(), Config::default());
        dev.release().done();
    }
}
