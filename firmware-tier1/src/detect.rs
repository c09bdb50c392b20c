//! Boot-time chip detection (issue 29; DESIGN.md: "a node finds its chips at boot and
//! announces them"). [`detect`] reads the identity register of every part the firmware has a
//! driver for, at each address the part can have, and reports what answered; the board's
//! `main` (or the node) then starts the drivers of the [`ChipSet`] it found.
//!
//! Only identity reads are sent, with one exception: the HMC6343 has no identity register, so
//! its probe is the EEPROM read `0xE1 0x00` the driver's presence check uses (10 ms), sent
//! only if 0x19 acknowledges. Another part at 0x19 (an LSM303AGR accelerometer, say) would
//! take those two bytes as a register write, which is why the probe comes last. Call it after
//! the parts' power-up time (the HMC6343's is 500 ms).
//!
//! The LPR530AL gyros are analog and cannot be probed on I²C: a thesis board is recognised by
//! its ADXL345 and HMC6343.
//!
//! ```
//! # use embedded_hal_mock::eh1::i2c::{Mock, Transaction as T};
//! # use embedded_hal_mock::eh1::delay::NoopDelay;
//! # use embedded_hal::i2c::{ErrorKind, NoAcknowledgeSource};
//! use firmware_tier1::detect::{detect, ChipSet};
//! # let nack = ErrorKind::NoAcknowledge(NoAcknowledgeSource::Address);
//! # let mut bus = Mock::new(&[
//! #     T::write_read(0x6A, vec![0x0F], vec![0x6C]),
//! #     T::write_read(0x6B, vec![0x0F], vec![0]).with_error(nack),
//! #     T::write_read(0x53, vec![0x00], vec![0]).with_error(nack),
//! #     T::write_read(0x1D, vec![0x00], vec![0]).with_error(nack),
//! #     T::write_read(0x30, vec![0x2F], vec![0x30]),
//! #     T::write(0x19, vec![0xE1, 0x00]).with_error(nack),
//! # ]);
//! let found = detect(&mut bus, &mut NoopDelay::new());
//! assert_eq!(found.chip_set(), Some(ChipSet::Lsm6dsoxMmc5983ma { imu_address: 0x6A }));
//! # bus.done();
//! ```

use crate::{adxl345, hmc6343, lsm6dsox, mmc5983ma};
use embedded_hal::delay::DelayNs;
use embedded_hal::i2c::{Error as _, ErrorKind, I2c};

/// What one probe found at one address.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Presence {
    /// The address was not acknowledged: nothing there (or unpowered).
    #[default]
    Absent,
    /// The part answered with its identity value.
    Found,
    /// Something acknowledged, but its identity register held this value instead: another
    /// part (an LSM6DS3 reads 0x69 at 0x0F, for one), which no driver here may be started on.
    OtherDevice(u8),
    /// The transaction failed other than by an address NACK (arbitration loss, bus fault):
    /// nothing can be said; probe again.
    Unreadable,
}

impl Presence {
    /// Whether the part was found.
    pub const fn found(self) -> bool {
        matches!(self, Presence::Found)
    }
}

/// The result of one [`detect`] run: every known part at every address it can have.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Probe {
    /// LSM6DSOX at [`lsm6dsox::ADDRESS_SA0_LOW`] (0x6A) and [`lsm6dsox::ADDRESS_SA0_HIGH`] (0x6B).
    pub lsm6dsox: [Presence; 2],
    /// ADXL345 at [`adxl345::ADDRESS_ALT_LOW`] (0x53) and [`adxl345::ADDRESS_ALT_HIGH`] (0x1D).
    pub adxl345: [Presence; 2],
    /// MMC5983MA at 0x30.
    pub mmc5983ma: Presence,
    /// HMC6343 at 0x19.
    pub hmc6343: Presence,
}

/// The part that measures acceleration (and, on the current board, angular rate).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum InertialPart {
    /// An LSM6DSOX accelerometer + gyroscope at this address.
    Lsm6dsox {
        /// 0x6A or 0x6B.
        address: u8,
    },
    /// An ADXL345 accelerometer at this address (gyros: the analog LPR530AL pair).
    Adxl345 {
        /// 0x53 or 0x1D.
        address: u8,
    },
}

/// The part that measures the magnetic field.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MagneticPart {
    /// MMC5983MA magnetometer (raw field).
    Mmc5983ma,
    /// HMC6343 compass (heading, pitch and roll computed on the part).
    Hmc6343,
}

/// A complete set of parts the firmware can run a board with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ChipSet {
    /// The thesis board: ADXL345, two LPR530AL (analog, assumed), HMC6343.
    Thesis {
        /// Where the ADXL345 answered.
        accel_address: u8,
    },
    /// The current board (`docs/hardware.md`): LSM6DSOX and MMC5983MA.
    Lsm6dsoxMmc5983ma {
        /// Where the LSM6DSOX answered.
        imu_address: u8,
    },
}

impl Probe {
    /// The inertial part to use: an LSM6DSOX if one answered (0x6A first), else an ADXL345.
    pub fn inertial(&self) -> Option<InertialPart> {
        let lsm = [lsm6dsox::ADDRESS_SA0_LOW, lsm6dsox::ADDRESS_SA0_HIGH];
        let adxl = [adxl345::ADDRESS_ALT_LOW, adxl345::ADDRESS_ALT_HIGH];
        let found = |p: &[Presence; 2], a: [u8; 2]| (0..2).find(|&i| p[i].found()).map(|i| a[i]);
        found(&self.lsm6dsox, lsm)
            .map(|address| InertialPart::Lsm6dsox { address })
            .or_else(|| found(&self.adxl345, adxl).map(|address| InertialPart::Adxl345 { address }))
    }

    /// The magnetic part to use: an MMC5983MA if one answered, else an HMC6343.
    pub fn magnetic(&self) -> Option<MagneticPart> {
        if self.mmc5983ma.found() {
            Some(MagneticPart::Mmc5983ma)
        } else if self.hmc6343.found() {
            Some(MagneticPart::Hmc6343)
        } else {
            None
        }
    }

    /// The complete chip set found, if the parts make one: the thesis' ADXL345 + HMC6343 or
    /// the current LSM6DSOX + MMC5983MA. A mixed or partial board (an LSM6DSOX with an
    /// HMC6343, a missing compass) is `None`: its parts are in [`Probe::inertial`] and
    /// [`Probe::magnetic`], but the node has no packet layout for it.
    pub fn chip_set(&self) -> Option<ChipSet> {
        let lsm_and_mmc = match (self.inertial(), self.mmc5983ma.found()) {
            (Some(InertialPart::Lsm6dsox { address }), true) => Some(ChipSet::Lsm6dsoxMmc5983ma {
                imu_address: address,
            }),
            _ => None,
        };
        let adxl = [adxl345::ADDRESS_ALT_LOW, adxl345::ADDRESS_ALT_HIGH];
        let thesis = (0..2)
            .find(|&i| self.adxl345[i].found())
            .filter(|_| self.hmc6343.found())
            .map(|i| ChipSet::Thesis {
                accel_address: adxl[i],
            });
        lsm_and_mmc.or(thesis)
    }
}

/// Probe the local sensor bus for every known part (module docs); never fails: what could not
/// be read is [`Presence::Absent`] or [`Presence::Unreadable`].
pub fn detect<I: I2c, D: DelayNs>(i2c: &mut I, delay: &mut D) -> Probe {
    let mut probe = Probe::default();
    for (slot, address) in probe
        .lsm6dsox
        .iter_mut()
        .zip([lsm6dsox::ADDRESS_SA0_LOW, lsm6dsox::ADDRESS_SA0_HIGH])
    {
        *slot = identify(
            i2c,
            address,
            lsm6dsox::registers::WHO_AM_I,
            lsm6dsox::registers::DEVICE_ID,
        );
    }
    for (slot, address) in probe
        .adxl345
        .iter_mut()
        .zip([adxl345::ADDRESS_ALT_LOW, adxl345::ADDRESS_ALT_HIGH])
    {
        *slot = identify(
            i2c,
            address,
            adxl345::registers::DEVID,
            adxl345::registers::DEVICE_ID,
        );
    }
    probe.mmc5983ma = identify(
        i2c,
        mmc5983ma::ADDRESS,
        mmc5983ma::registers::PRODUCT_ID_REG,
        mmc5983ma::registers::PRODUCT_ID,
    );
    let mut compass = hmc6343::Hmc6343::new(&mut *i2c, hmc6343::Config::default());
    probe.hmc6343 = match compass.read_eeprom(hmc6343::registers::EE_SLAVE_ADDRESS, delay) {
        Ok(hmc6343::registers::FACTORY_SLAVE_ADDRESS) => Presence::Found,
        Ok(other) => Presence::OtherDevice(other),
        Err(hmc6343::Error::Bus(e)) => from_bus_error(e.kind()),
        Err(_) => Presence::Unreadable,
    };
    probe
}

/// Read the one-byte identity register `register` at `address` and compare it with `id`.
fn identify<I: I2c>(i2c: &mut I, address: u8, register: u8, id: u8) -> Presence {
    let mut value = [0u8];
    match i2c.write_read(address, &[register], &mut value) {
        Ok(()) if value[0] == id => Presence::Found,
        Ok(()) => Presence::OtherDevice(value[0]),
        Err(e) => from_bus_error(e.kind()),
    }
}

fn from_bus_error(kind: ErrorKind) -> Presence {
    match kind {
        ErrorKind::NoAcknowledge(embedded_hal::i2c::NoAcknowledgeSource::Data) => {
            Presence::Unreadable
        }
        ErrorKind::NoAcknowledge(_) => Presence::Absent,
        _ => Presence::Unreadable,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use embedded_hal::i2c::NoAcknowledgeSource;
    use embedded_hal_mock::eh1::delay::NoopDelay;
    use embedded_hal_mock::eh1::i2c::{Mock, Transaction as T};

    const NACK: ErrorKind = ErrorKind::NoAcknowledge(NoAcknowledgeSource::Address);

    /// The six probes in order, each answering `answers[i]` (`None`: address NACK).
    fn script(answers: [Option<u8>; 6]) -> Vec<T> {
        let ids = [
            (0x6A, 0x0F),
            (0x6B, 0x0F),
            (0x53, 0x00),
            (0x1D, 0x00),
            (0x30, 0x2F),
        ];
        let mut t: Vec<T> = ids
            .iter()
            .zip(answers)
            .map(|(&(a, r), ans)| match ans {
                Some(v) => T::write_read(a, vec![r], vec![v]),
                None => T::write_read(a, vec![r], vec![0]).with_error(NACK),
            })
            .collect();
        match answers[5] {
            Some(v) => {
                t.push(T::write(0x19, vec![0xE1, 0x00]));
                t.push(T::read(0x19, vec![v]));
            }
            None => t.push(T::write(0x19, vec![0xE1, 0x00]).with_error(NACK)),
        }
        t
    }

    fn run(t: &[T]) -> Probe {
        let mut bus = Mock::new(t);
        let p = detect(&mut bus, &mut NoopDelay::new());
        bus.done();
        p
    }

    #[test]
    fn a_thesis_board_is_its_adxl345_and_hmc6343() {
        let p = run(&script([None, None, Some(0xE5), None, None, Some(0x32)]));
        assert_eq!(p.adxl345, [Presence::Found, Presence::Absent]);
        assert_eq!(p.inertial(), Some(InertialPart::Adxl345 { address: 0x53 }));
        assert_eq!(p.magnetic(), Some(MagneticPart::Hmc6343));
        assert_eq!(
            p.chip_set(),
            Some(ChipSet::Thesis {
                accel_address: 0x53
            })
        );
    }

    #[test]
    fn a_current_board_at_the_alternate_imu_address() {
        let p = run(&script([None, Some(0x6C), None, None, Some(0x30), None]));
        assert_eq!(p.lsm6dsox, [Presence::Absent, Presence::Found]);
        assert_eq!(
            p.chip_set(),
            Some(ChipSet::Lsm6dsoxMmc5983ma { imu_address: 0x6B })
        );
    }

    #[test]
    fn an_empty_bus_finds_nothing() {
        let p = run(&script([None; 6]));
        assert_eq!(p, Probe::default());
        assert_eq!(
            (p.inertial(), p.magnetic(), p.chip_set()),
            (None, None, None)
        );
    }

    #[test]
    fn a_mixed_board_has_parts_but_no_chip_set() {
        // LSM6DSOX with the thesis compass: both found, but no packet layout for the pair.
        let p = run(&script([Some(0x6C), None, None, None, None, Some(0x32)]));
        assert_eq!(p.inertial(), Some(InertialPart::Lsm6dsox { address: 0x6A }));
        assert_eq!(p.magnetic(), Some(MagneticPart::Hmc6343));
        assert_eq!(p.chip_set(), None);
    }

    #[test]
    fn the_current_set_wins_when_both_are_fitted() {
        let p = run(&script([
            Some(0x6C),
            None,
            Some(0xE5),
            None,
            Some(0x30),
            Some(0x32),
        ]));
        assert_eq!(
            p.chip_set(),
            Some(ChipSet::Lsm6dsoxMmc5983ma { imu_address: 0x6A })
        );
    }

    #[test]
    fn other_devices_are_named_not_driven() {
        // 0x69: an LSM6DS3 at 0x6A; 0x3D at 0x1D: an LIS3MDL-style ID where an ADXL345 could be.
        let p = run(&script([
            Some(0x69),
            None,
            None,
            Some(0x3D),
            Some(0x00),
            Some(0x00),
        ]));
        assert_eq!(p.lsm6dsox[0], Presence::OtherDevice(0x69));
        assert_eq!(p.adxl345[1], Presence::OtherDevice(0x3D));
        assert_eq!(p.mmc5983ma, Presence::OtherDevice(0x00));
        assert_eq!(p.hmc6343, Presence::OtherDevice(0x00));
        assert_eq!((p.inertial(), p.magnetic()), (None, None));
    }

    #[test]
    fn a_lost_arbitration_is_unreadable_not_absent() {
        let mut t = script([None, None, Some(0xE5), None, None, Some(0x32)]);
        t[2] = T::write_read(0x53, vec![0x00], vec![0]).with_error(ErrorKind::ArbitrationLoss);
        let p = run(&t);
        assert_eq!(p.adxl345[0], Presence::Unreadable);
        assert_eq!(p.chip_set(), None);
    }
}
