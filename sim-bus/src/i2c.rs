//! The board-local sensor bus: an [`embedded_hal::i2c::I2c`] that routes by address to one
//! board's ADXL345 and HMC6343 models (or, on a [`crate::board::ChipSet::Lsm6dsoxMmc5983ma`]
//! board, its LSM6DSOX and MMC5983MA), and accounts bus time on the board's clock.
//!
//! Bus time: a START, then per operation the address byte and each data byte at 9 bits (8 +
//! ACK), a repeated START (1 bit) between operations, and a STOP (1 bit); at the configured bus
//! rate (400 kHz by default on the sensor side). An address nobody acknowledges costs START +
//! address + STOP and fails with `NoAcknowledge(Address)`.

use crate::board::{Board, TruthSource};
use embedded_hal::i2c::{ErrorKind, ErrorType, NoAcknowledgeSource, Operation};

/// Error of a simulated I²C transaction: just the [`ErrorKind`], as a bus peripheral reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SimI2cError(pub ErrorKind);

impl SimI2cError {
    /// The address was not acknowledged.
    pub const ADDRESS_NACK: SimI2cError =
        SimI2cError(ErrorKind::NoAcknowledge(NoAcknowledgeSource::Address));
    /// Another master won arbitration.
    pub const ARBITRATION_LOSS: SimI2cError = SimI2cError(ErrorKind::ArbitrationLoss);
}

impl embedded_hal::i2c::Error for SimI2cError {
    fn kind(&self) -> ErrorKind {
        self.0
    }
}

impl core::fmt::Display for SimI2cError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "simulated I2C error: {:?}", self.0)
    }
}

#[cfg(feature = "std")]
impl std::error::Error for SimI2cError {}

/// Bits on the wire for a transaction of operations with these data lengths, all acknowledged:
/// START + Σ(address 9 + 9·len) + repeated STARTs + STOP.
pub fn transaction_bits(data_lengths: impl Iterator<Item = usize>) -> u64 {
    let mut bits = 2; // START and STOP
    for (i, len) in data_lengths.enumerate() {
        if i > 0 {
            bits += 1; // repeated START
        }
        bits += 9 + 9 * len as u64;
    }
    bits
}

/// Bits of a transaction whose address is not acknowledged: START, address + NACK, STOP.
pub const NACK_BITS: u64 = 11;

/// Nanoseconds for `bits` at `hz`.
pub fn bits_ns(bits: u64, hz: u32) -> u64 {
    bits * 1_000_000_000 / hz.max(1) as u64
}

/// One board's sensor bus, as the firmware's drivers see it.
#[derive(Clone, Copy)]
pub struct SensorBus<'a> {
    pub(crate) board: &'a Board,
    pub(crate) truth: &'a dyn TruthSource,
}

impl core::fmt::Debug for SensorBus<'_> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("SensorBus")
            .field("board", &self.board.index())
            .finish()
    }
}

impl ErrorType for SensorBus<'_> {
    type Error = SimI2cError;
}

impl embedded_hal::i2c::I2c for SensorBus<'_> {
    fn transaction(
        &mut self,
        address: u8,
        operations: &mut [Operation<'_>],
    ) -> Result<(), Self::Error> {
        let board = self.board;
        let clock = &board.clock;
        let hz = board.sensor_bus_hz;
        let now = clock.now_ns();
        let mut inputs = |t: u64| board.inputs_at(self.truth, t);
        let lengths = || {
            operations.iter().map(|op| match op {
                Operation::Read(b) => b.len(),
                Operation::Write(b) => b.len(),
            })
        };
        let full_ns = bits_ns(transaction_bits(lengths()), hz);
        let nack = |clock: &crate::clock::SimClock| {
            clock.advance_ns(bits_ns(NACK_BITS, hz));
            Err(SimI2cError::ADDRESS_NACK)
        };
        if address == board.adxl_address {
            let mut dev = board.adxl.borrow_mut();
            if !dev.faults.admit() {
                return nack(clock);
            }
            for op in operations.iter_mut() {
                match op {
                    Operation::Write(b) => dev.write(now, b, &mut inputs),
                    Operation::Read(b) => dev.read(now, b, &mut inputs),
                }
            }
            clock.advance_ns(full_ns);
            Ok(())
        } else if address == crate::hmc6343::ADDRESS {
            let mut dev = board.compass.borrow_mut();
            if !dev.faults.admit() {
                return nack(clock);
            }
            let mut t = now;
            for op in operations.iter_mut() {
                let len = match op {
                    Operation::Read(b) => b.len(),
                    Operation::Write(b) => b.len(),
                };
                let result = match op {
                    Operation::Write(b) => dev.write(t, b, &mut inputs),
                    Operation::Read(b) => dev.read(t, b),
                };
                if result.is_err() {
                    clock.set_ns(t);
                    return nack(clock);
                }
                t += bits_ns(10 + 9 * len as u64, hz); // address, data, next (re)START
            }
            clock.advance_ns(full_ns);
            Ok(())
        } else if address == board.imu_address {
            let mut dev = board.imu.borrow_mut();
            if !dev.faults.admit() {
                return nack(clock);
            }
            for op in operations.iter_mut() {
                match op {
                    Operation::Write(b) => dev.write(now, b, &mut inputs),
                    Operation::Read(b) => dev.read(now, b, &mut inputs),
                }
            }
            clock.advance_ns(full_ns);
            Ok(())
        } else if address == crate::mmc5983ma::ADDRESS {
            let mut dev = board.mag.borrow_mut();
            if !dev.faults.admit() {
                return nack(clock);
            }
            for op in operations.iter_mut() {
                match op {
                    Operation::Write(b) => dev.write(now, b, &mut inputs),
                    Operation::Read(b) => dev.read(now, b, &mut inputs),
                }
            }
            clock.advance_ns(full_ns);
            Ok(())
        } else {
            nack(clock)
        }
    }
}
