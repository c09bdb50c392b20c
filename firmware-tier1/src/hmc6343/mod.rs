//! Honeywell HMC6343 tilt-compensated compass on I²C (thesis sec. 3.1.3; SENSORS.md).
//!
//! The part computes heading, pitch and roll itself; the driver posts a command, waits the
//! part's response time on a [`DelayNs`] and reads the three big-endian words back. It also
//! runs the part's own hard-iron user calibration (0x71 … 0x7E, thesis sec. 3.4.3).
//!
//! ```
//! # use embedded_hal_mock::eh1::i2c::{Mock, Transaction};
//! # use embedded_hal_mock::eh1::delay::NoopDelay;
//! use firmware_tier1::hmc6343::{Hmc6343, Config, Orientation};
//! # let bus = Mock::new(&[
//! #     Transaction::write(0x19, vec![0xE1, 0x00]),
//! #     Transaction::read(0x19, vec![0x32]),
//! #     Transaction::write(0x19, vec![0x72]),
//! #     Transaction::write(0x19, vec![0x50]),
//! #     Transaction::read(0x19, vec![0x0E, 0x10, 0xFF, 0xF6, 0x00, 0x64]),
//! # ]);
//! let mut delay = NoopDelay::new();
//! let mut compass = Hmc6343::new(bus, Config { rate: None });
//! compass.init(&mut delay).unwrap();
//! assert_eq!(compass.orientation(), Orientation::Level);
//! let h = compass.read_heading(&mut delay).unwrap();
//! assert_eq!((h.heading, h.pitch, h.roll), (3600, -10, 100));
//! # compass.release().done();
//! ```

pub mod registers;

use embedded_hal::delay::DelayNs;
use embedded_hal::i2c::I2c;
use registers::*;

/// The part's 7-bit address (0x32 / 0x33 as 8-bit write / read bytes).
pub const ADDRESS: u8 = 0x19;

/// What can go wrong talking to the HMC6343.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Error<E> {
    /// The I²C bus reported an error.
    Bus(E),
    /// The EEPROM address register did not hold 0x32: not an HMC6343 at its factory address.
    NotPresent(u8),
    /// Heading words out of the part's range (heading 0..=3600, pitch ±900, roll ±1800): the
    /// read was corrupted, so the sample must not be used.
    InvalidData,
}

/// Which way the part is told it is mounted (orientation commands 0x72–0x74; docs/frames.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Orientation {
    /// Level: X forward, +Z up.
    #[default]
    Level,
    /// Upright sideways: X forward, +Y up.
    UprightSideways,
    /// Upright flat front: Z forward, −X up (thesis sec. 3.1.3: used when |pitch| > 60°).
    UprightFront,
}

impl Orientation {
    /// The command that selects this orientation.
    pub const fn command(self) -> u8 {
        match self {
            Orientation::Level => ORIENT_LEVEL,
            Orientation::UprightSideways => ORIENT_UPRIGHT_SIDEWAYS,
            Orientation::UprightFront => ORIENT_UPRIGHT_FRONT,
        }
    }
}

/// Measurement rate, EEPROM OP mode 2 bits 1:0.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum OutputRate {
    /// 1 Hz.
    Hz1,
    /// 5 Hz (factory default).
    Hz5,
    /// 10 Hz, the most the part gives (thesis sec. 4.3).
    Hz10,
}

impl OutputRate {
    /// The OP mode 2 rate bits.
    pub const fn bits(self) -> u8 {
        match self {
            OutputRate::Hz1 => 0b00,
            OutputRate::Hz5 => 0b01,
            OutputRate::Hz10 => 0b10,
        }
    }
}

/// Driver settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Config {
    /// Measurement rate to make sure of at `init`: the EEPROM is read and, only if it differs,
    /// rewritten and the part reset so it takes effect (an EEPROM write wears the cell, so it
    /// is never done on every boot). `None` leaves the part's setting alone.
    pub rate: Option<OutputRate>,
}

/// Heading data words, tenths of a degree, in the frame of the current [`Orientation`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Heading {
    /// 0..=3600, clockwise from magnetic north.
    pub heading: u16,
    /// −900..=900, positive nose up.
    pub pitch: i16,
    /// −1800..=1800.
    pub roll: i16,
}

/// Three signed words of the part's own accelerometer or magnetometer (x, y, z).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct RawVector {
    /// x.
    pub x: i16,
    /// y.
    pub y: i16,
    /// z.
    pub z: i16,
}

/// The HMC6343 driver; owns its bus (share one with `embedded-hal-bus` devices).
#[derive(Debug)]
pub struct Hmc6343<I2C> {
    i2c: I2C,
    config: Config,
    /// Shadow of the orientation last commanded (the part cannot be asked for it cheaply).
    orientation: Orientation,
}

impl<I2C: I2c> Hmc6343<I2C> {
    /// A driver for the part at [`ADDRESS`]; nothing is sent until [`Hmc6343::init`].
    pub fn new(i2c: I2C, config: Config) -> Self {
        Hmc6343 {
            i2c,
            config,
            orientation: Orientation::Level,
        }
    }

    /// Presence check through the EEPROM address register, the measurement rate if configured,
    /// then level orientation. Also the re-initialisation after the part was lost: a reset or
    /// brown-out loses the orientation command, so it is always sent again.
    pub fn init<D: DelayNs>(&mut self, delay: &mut D) -> Result<(), Error<I2C::Error>> {
        let address = self.read_eeprom(EE_SLAVE_ADDRESS, delay)?;
        if address != FACTORY_SLAVE_ADDRESS {
            return Err(Error::NotPresent(address));
        }
        if let Some(rate) = self.config.rate {
            let mode2 = self.read_eeprom(EE_OP_MODE2, delay)?;
            let wanted = (mode2 & !0b11) | rate.bits();
            if wanted != mode2 {
                self.write_eeprom(EE_OP_MODE2, wanted, delay)?;
                // The part reads its EEPROM at start-up only.
                self.command(RESET)?;
                delay.delay_us(RESET_DELAY_US);
            }
        }
        self.set_orientation(Orientation::Level, delay)
    }

    /// Re-initialise a part that stopped answering: the presence check and level orientation,
    /// without [`Config::rate`] (the rate lives in EEPROM, which a power loss keeps, and its
    /// check would add 10 ms the caller's tick may not have).
    pub fn recover<D: DelayNs>(&mut self, delay: &mut D) -> Result<(), Error<I2C::Error>> {
        let address = self.read_eeprom(EE_SLAVE_ADDRESS, delay)?;
        if address != FACTORY_SLAVE_ADDRESS {
            return Err(Error::NotPresent(address));
        }
        self.set_orientation(Orientation::Level, delay)
    }

    /// The orientation last commanded.
    pub fn orientation(&self) -> Orientation {
        self.orientation
    }

    /// Tell the part how it is mounted; its next words are in that frame.
    pub fn set_orientation<D: DelayNs>(
        &mut self,
        orientation: Orientation,
        delay: &mut D,
    ) -> Result<(), Error<I2C::Error>> {
        self.command(orientation.command())?;
        delay.delay_us(ORIENT_DELAY_US);
        self.orientation = orientation;
        Ok(())
    }

    /// Start the hard-iron user calibration (thesis sec. 3.4.3; SENSORS.md): until
    /// [`Hmc6343::exit_user_calibration`] the part records each magnetometer axis' extremes
    /// while the board is turned steadily, twice. Posts keep answering meanwhile.
    pub fn enter_user_calibration<D: DelayNs>(
        &mut self,
        delay: &mut D,
    ) -> Result<(), Error<I2C::Error>> {
        self.command(ENTER_USER_CALIBRATION)?;
        delay.delay_us(ENTER_CALIBRATION_DELAY_US);
        Ok(())
    }

    /// End the user calibration: the part stores the extremes' midpoints as its hard-iron
    /// offsets in EEPROM (0x0E–0x13), then uses them. Waits the 50 ms this takes.
    pub fn exit_user_calibration<D: DelayNs>(
        &mut self,
        delay: &mut D,
    ) -> Result<(), Error<I2C::Error>> {
        self.send_exit_user_calibration()?;
        delay.delay_us(EXIT_CALIBRATION_DELAY_US);
        Ok(())
    }

    /// The exit command of [`Hmc6343::exit_user_calibration`] without its wait, for a caller
    /// with other work for those 50 ms (the node's tick is shorter): the part must not be
    /// addressed again before [`EXIT_CALIBRATION_DELAY_US`] have passed, as it is still
    /// storing the offsets.
    pub fn send_exit_user_calibration(&mut self) -> Result<(), Error<I2C::Error>> {
        self.command(EXIT_USER_CALIBRATION)
    }

    /// Post heading data, wait the 1 ms response time, read heading, pitch and roll.
    pub fn read_heading<D: DelayNs>(
        &mut self,
        delay: &mut D,
    ) -> Result<Heading, Error<I2C::Error>> {
        let [h, p, r] = self.post(POST_HEADING, delay)?;
        let heading = Heading {
            heading: h as u16,
            pitch: p,
            roll: r,
        };
        let valid = (0..=3600).contains(&h)
            && (-900..=900).contains(&heading.pitch)
            && (-1800..=1800).contains(&heading.roll);
        if valid {
            Ok(heading)
        } else {
            Err(Error::InvalidData)
        }
    }

    /// Post accel data and read the part's own accelerometer words.
    pub fn read_raw_accel<D: DelayNs>(
        &mut self,
        delay: &mut D,
    ) -> Result<RawVector, Error<I2C::Error>> {
        let [x, y, z] = self.post(POST_ACCEL, delay)?;
        Ok(RawVector { x, y, z })
    }

    /// Post mag data and read the part's own magnetometer words.
    pub fn read_raw_mag<D: DelayNs>(
        &mut self,
        delay: &mut D,
    ) -> Result<RawVector, Error<I2C::Error>> {
        let [x, y, z] = self.post(POST_MAG, delay)?;
        Ok(RawVector { x, y, z })
    }

    /// Read one EEPROM byte (10 ms).
    pub fn read_eeprom<D: DelayNs>(
        &mut self,
        address: u8,
        delay: &mut D,
    ) -> Result<u8, Error<I2C::Error>> {
        self.i2c
            .write(ADDRESS, &[EEPROM_READ, address])
            .map_err(Error::Bus)?;
        delay.delay_us(EEPROM_DELAY_US);
        let mut value = [0u8];
        self.i2c.read(ADDRESS, &mut value).map_err(Error::Bus)?;
        Ok(value[0])
    }

    /// Write one EEPROM byte (10 ms).
    pub fn write_eeprom<D: DelayNs>(
        &mut self,
        address: u8,
        value: u8,
        delay: &mut D,
    ) -> Result<(), Error<I2C::Error>> {
        self.i2c
            .write(ADDRESS, &[EEPROM_WRITE, address, value])
            .map_err(Error::Bus)?;
        delay.delay_us(EEPROM_DELAY_US);
        Ok(())
    }

    /// Give the bus back.
    pub fn release(self) -> I2C {
        self.i2c
    }

    fn command(&mut self, command: u8) -> Result<(), Error<I2C::Error>> {
        self.i2c.write(ADDRESS, &[command]).map_err(Error::Bus)
    }

    /// A post command: the command byte, the response delay, then six bytes as three
    /// big-endian signed words (MSB first, datasheet "Command Protocol").
    fn post<D: DelayNs>(
        &mut self,
        command: u8,
        delay: &mut D,
    ) -> Result<[i16; 3], Error<I2C::Error>> {
        self.command(command)?;
        delay.delay_us(POST_DELAY_US);
        let mut data = [0u8; 6];
        self.i2c.read(ADDRESS, &mut data).map_err(Error::Bus)?;
        Ok([
            i16::from_be_bytes([data[0], data[1]]),
            i16::from_be_bytes([data[2], data[3]]),
            i16::from_be_bytes([data[4], data[5]]),
        ])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use embedded_hal::i2c::{ErrorKind, NoAcknowledgeSource};
    use embedded_hal_mock::eh1::delay::{CheckedDelay, Transaction as D};
    use embedded_hal_mock::eh1::i2c::{Mock, Transaction as T};

    const A: u8 = ADDRESS;

    fn presence() -> [T; 2] {
        [T::write(A, vec![0xE1, 0x00]), T::read(A, vec![0x32])]
    }

    #[test]
    fn init_checks_presence_then_sets_level() {
        let mut bus = presence().to_vec();
        bus.push(T::write(A, vec![0x72]));
        let mut delay = CheckedDelay::new(&[D::delay_us(10_000), D::delay_us(1_000)]);
        let mut dev = Hmc6343::new(Mock::new(&bus), Config::default());
        dev.init(&mut delay).unwrap();
        assert_eq!(dev.orientation(), Orientation::Level);
        dev.release().done();
        delay.done();
    }

    #[test]
    fn init_absent_part_is_a_bus_error() {
        let nack = ErrorKind::NoAcknowledge(NoAcknowledgeSource::Address);
        let mut delay = CheckedDelay::new(&[]);
        let mut dev = Hmc6343::new(
            Mock::new(&[T::write(A, vec![0xE1, 0x00]).with_error(nack)]),
            Config::default(),
        );
        assert_eq!(dev.init(&mut delay), Err(Error::Bus(nack)));
        dev.release().done();
        delay.done();
    }

    #[test]
    fn init_other_part_is_not_present() {
        let mut delay = CheckedDelay::new(&[D::delay_us(10_000)]);
        let mut dev = Hmc6343::new(
            Mock::new(&[T::write(A, vec![0xE1, 0x00]), T::read(A, vec![0x30])]),
            Config::default(),
        );
        assert_eq!(dev.init(&mut delay), Err(Error::NotPresent(0x30)));
        dev.release().done();
        delay.done();
    }

    #[test]
    fn init_rewrites_the_rate_only_when_it_differs() {
        // Factory 5 Hz (0x11 with other OP mode 2 bits set) → 10 Hz, then reset.
        let mut bus = presence().to_vec();
        bus.extend([
            T::write(A, vec![0xE1, 0x05]),
            T::read(A, vec![0x11]),
            T::write(A, vec![0xF1, 0x05, 0x12]),
            T::write(A, vec![0x82]),
            T::write(A, vec![0x72]),
        ]);
        let mut delay = CheckedDelay::new(&[
            D::delay_us(10_000),
            D::delay_us(10_000),
            D::delay_us(10_000),
            D::delay_us(500_000),
            D::delay_us(1_000),
        ]);
        let config = Config {
            rate: Some(OutputRate::Hz10),
        };
        let mut dev = Hmc6343::new(Mock::new(&bus), config);
        dev.init(&mut delay).unwrap();
        dev.release().done();
        delay.done();

        // Already 10 Hz: no EEPROM write, no reset.
        let mut bus = presence().to_vec();
        bus.extend([
            T::write(A, vec![0xE1, 0x05]),
            T::read(A, vec![0x12]),
            T::write(A, vec![0x72]),
        ]);
        let mut delay =
            CheckedDelay::new(&[D::delay_us(10_000), D::delay_us(10_000), D::delay_us(1_000)]);
        let mut dev = Hmc6343::new(Mock::new(&bus), config);
        dev.init(&mut delay).unwrap();
        dev.release().done();
        delay.done();
    }

    #[test]
    fn recover_skips_the_rate_check() {
        let mut bus = presence().to_vec();
        bus.push(T::write(A, vec![0x72]));
        let mut delay = CheckedDelay::new(&[D::delay_us(10_000), D::delay_us(1_000)]);
        let config = Config {
            rate: Some(OutputRate::Hz10),
        };
        let mut dev = Hmc6343::new(Mock::new(&bus), config);
        dev.recover(&mut delay).unwrap();
        dev.release().done();
        delay.done();
    }

    #[test]
    fn orientation_commands() {
        let mut delay =
            CheckedDelay::new(&[D::delay_us(1_000), D::delay_us(1_000), D::delay_us(1_000)]);
        let mut dev = Hmc6343::new(
            Mock::new(&[
                T::write(A, vec![0x74]),
                T::write(A, vec![0x73]),
                T::write(A, vec![0x72]),
            ]),
            Config::default(),
        );
        dev.set_orientation(Orientation::UprightFront, &mut delay)
            .unwrap();
        assert_eq!(dev.orientation(), Orientation::UprightFront);
        dev.set_orientation(Orientation::UprightSideways, &mut delay)
            .unwrap();
        dev.set_orientation(Orientation::Level, &mut delay).unwrap();
        assert_eq!(dev.orientation(), Orientation::Level);
        dev.release().done();
        delay.done();
    }

    #[test]
    fn failed_orientation_command_keeps_the_shadow() {
        let mut delay = CheckedDelay::new(&[]);
        let mut dev = Hmc6343::new(
            Mock::new(&[T::write(A, vec![0x74]).with_error(ErrorKind::Bus)]),
            Config::default(),
        );
        assert!(dev
            .set_orientation(Orientation::UprightFront, &mut delay)
            .is_err());
        assert_eq!(dev.orientation(), Orientation::Level);
        dev.release().done();
        delay.done();
    }

    #[test]
    fn user_calibration_commands_wait_their_response_times() {
        // Enter 1 ms, exit 50 ms while the part stores the offsets (registers.rs).
        let mut delay = CheckedDelay::new(&[D::delay_us(1_000), D::delay_us(50_000)]);
        let mut dev = Hmc6343::new(
            Mock::new(&[T::write(A, vec![0x71]), T::write(A, vec![0x7E])]),
            Config::default(),
        );
        dev.enter_user_calibration(&mut delay).unwrap();
        dev.exit_user_calibration(&mut delay).unwrap();
        // Calibration does not touch the orientation shadow.
        assert_eq!(dev.orientation(), Orientation::Level);
        dev.release().done();
        delay.done();
    }

    #[test]
    fn send_exit_user_calibration_leaves_the_wait_to_the_caller() {
        let mut dev = Hmc6343::new(Mock::new(&[T::write(A, vec![0x7E])]), Config::default());
        dev.send_exit_user_calibration().unwrap();
        dev.release().done();
    }

    #[test]
    fn failed_calibration_commands_are_bus_errors_without_a_wait() {
        let nack = ErrorKind::NoAcknowledge(NoAcknowledgeSource::Address);
        let mut delay = CheckedDelay::new(&[]);
        let mut dev = Hmc6343::new(
            Mock::new(&[
                T::write(A, vec![0x71]).with_error(nack),
                T::write(A, vec![0x7E]).with_error(nack),
                T::write(A, vec![0x7E]).with_error(ErrorKind::Bus),
            ]),
            Config::default(),
        );
        assert_eq!(
            dev.enter_user_calibration(&mut delay),
            Err(Error::Bus(nack))
        );
        assert_eq!(dev.exit_user_calibration(&mut delay), Err(Error::Bus(nack)));
        assert_eq!(
            dev.send_exit_user_calibration(),
            Err(Error::Bus(ErrorKind::Bus))
        );
        dev.release().done();
        delay.done();
    }

    #[test]
    fn heading_waits_the_response_time_and_is_big_endian() {
        let mut delay = CheckedDelay::new(&[D::delay_us(1_000)]);
        let mut dev = Hmc6343::new(
            Mock::new(&[
                T::write(A, vec![0x50]),
                T::read(A, vec![0x0D, 0x05, 0xFC, 0x7C, 0xF8, 0xF8]),
            ]),
            Config::default(),
        );
        let h = dev.read_heading(&mut delay).unwrap();
        assert_eq!(
            h,
            Heading {
                heading: 3333,
                pitch: -900,
                roll: -1800
            }
        );
        dev.release().done();
        delay.done();
    }

    #[test]
    fn out_of_range_heading_words_are_invalid() {
        for bad in [
            [0x0E, 0x11, 0x00, 0x00, 0x00, 0x00], // heading 3601
            [0xFF, 0xFF, 0x00, 0x00, 0x00, 0x00], // heading "−1"
            [0x00, 0x00, 0x03, 0x85, 0x00, 0x00], // pitch 901
            [0x00, 0x00, 0x00, 0x00, 0x07, 0x09], // roll 1801
        ] {
            let mut delay = CheckedDelay::new(&[D::delay_us(1_000)]);
            let mut dev = Hmc6343::new(
                Mock::new(&[T::write(A, vec![0x50]), T::read(A, bad.to_vec())]),
                Config::default(),
            );
            assert_eq!(dev.read_heading(&mut delay), Err(Error::InvalidData));
            dev.release().done();
            delay.done();
        }
    }

    #[test]
    fn raw_accel_and_mag() {
        let mut delay = CheckedDelay::new(&[D::delay_us(1_000), D::delay_us(1_000)]);
        let mut dev = Hmc6343::new(
            Mock::new(&[
                T::write(A, vec![0x40]),
                T::read(A, vec![0x00, 0x10, 0xFF, 0xF0, 0x03, 0xE8]),
                T::write(A, vec![0x45]),
                T::read(A, vec![0x01, 0x00, 0x00, 0x00, 0xFE, 0x00]),
            ]),
            Config::default(),
        );
        assert_eq!(
            dev.read_raw_accel(&mut delay).unwrap(),
            RawVector {
                x: 16,
                y: -16,
                z: 1000
            }
        );
        assert_eq!(
            dev.read_raw_mag(&mut delay).unwrap(),
            RawVector {
                x: 256,
                y: 0,
                z: -512
            }
        );
        dev.release().done();
        delay.done();
    }
}
