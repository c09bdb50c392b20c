//! The simulated garment: the test bench that stands in for the hardware (issue 3). Firmware
//! drivers talk to it through `embedded-hal` 1.0 exactly as they would to real chips, and it
//! knows the true motion, so every accuracy claim in the project can be measured.
//!
//! Conventions (frames, angles, units): `docs/frames.md`. Time: nanoseconds, per-board
//! [`clock::SimClock`]s on a shared timebase.
//!
//! # Module map
//! - [`adxl345`], [`lpr530al`], [`hmc6343`]: register/command-level device models with seeded,
//!   datasheet-typical error models ([`adxl345::Adxl345ErrorSpec`] …) and [`fault::FaultKnobs`].
//! - [`lsm6dsox`], [`mmc5983ma`]: the current parts that replace them (issue 29), fitted on a
//!   board with [`board::ChipSet::Lsm6dsoxMmc5983ma`].
//! - [`i2c`]: the board's sensor bus ([`i2c::SensorBus`], an `embedded_hal::i2c::I2c`),
//!   bus-time accounting, [`i2c::SimI2cError`].
//! - [`link`]: the shared multi-master Tier-2 bus ([`link::LinkBus`] per master), the
//!   I²C-to-serial bridge's FIFO and UART, timestamped output ([`link::UartSink`]).
//! - [`board`]: one [`Board`] (clock, parts, mounting, gyro ADC) and the [`TruthSource`] it reads.
//! - [`garment`]: [`Garment`] of N boards, [`NodeHandles`], the scheduler and [`SimNode`].
//! - [`truth`], [`skeleton`], [`motions`]: exact kinematics, the nine-segment skeleton and the
//!   scripted motions (thesis rigs of ch. 5 with [`motions::RigStep`]s, full-body sequences).
//! - [`wearer`], [`mounting`], [`walk`], [`body_poses`]: wearers of Winter's proportions with
//!   seeded spread, boards mounted crooked, a walk with feet standing on the floor, and the body
//!   calibration script (N-pose, T-pose, functional movements); figures in `docs/body.md`.
//! - [`math`], [`rng`], [`clock`]: f64 rotations, seeded PRNGs, simulated time.
//!
//! # Building a garment and running nodes
//! The world knows neither the estimator nor the firmware: a node is anything that ticks
//! ([`SimNode`], any `FnMut()`), and the real firmware's nodes are booted on these boards by
//! the `sim-garment` crate. Here a node that only reads its accelerometer:
//! ```
//! use embedded_hal::i2c::I2c;
//! use sim_bus::{Garment, GarmentConfig, SimNode};
//! use sim_bus::motions::FullBodySequence;
//! use sim_bus::link::CountingSink;
//!
//! let g = Garment::new(FullBodySequence::default(), GarmentConfig::<9>::new(7));
//! let mut bus = g.node(0).unwrap().sensor_bus;
//! bus.write(0x53, &[0x2D, 0x08]).unwrap(); // ADXL345 POWER_CTL: measure
//! let mut reads = 0;
//! let mut node = || {
//!     let mut xyz = [0u8; 6];
//!     bus.write_read(0x53, &[0x32], &mut xyz).unwrap();
//!     reads += 1;
//! };
//! let mut nodes: [&mut dyn SimNode; 1] = [&mut node];
//! let stats = g.run_until(2_000_000_000, &mut nodes, &mut CountingSink::default());
//! assert_eq!(stats.ticks, 120); // 2 s at 60 Hz
//! ```
//!
//! # The simulated board
//! - Sensor I²C at 400 kHz: ADXL345 at 0x53, its axes = board axes; HMC6343 at 0x19, its level
//!   frame = board axes; both up to a seeded solder tilt. Anything else NACKs its address.
//!   With [`board::ChipSet::Lsm6dsoxMmc5983ma`] instead: LSM6DSOX at 0x6A and MMC5983MA at
//!   0x30, square to the board up to their own tilt, and no ADXL345, HMC6343 or analog gyros.
//! - Gyros: LPR530AL chip A gives board x and z ([`lpr530al::GyroChannel`] `AX*`, `AZ*`),
//!   chip B (turned +90° about z) board y and z (`BY*`, `BZ*`), through a 10-bit ADC on
//!   3.3 V; each conversion takes 12 µs of board time.
//! - Tier-2 link at 400 kHz, bridge at [`link::DEFAULT_BRIDGE_ADDRESS`] (0x42), 512-byte FIFO,
//!   UART 115 200 8N1.
//! - The HMC6343 is powered before t = 0 (ready at once) at its factory 5 Hz; writing OP mode 2
//!   takes effect after a reset (500 ms).
//!
//! # The scheduler contract
//! [`Garment::run_until`] calls node `k`'s `tick` at board `k`'s tick times
//! (`phase + j·period`, period = 1/tick_hz with the board's seeded oscillator error, phase
//! seeded within one period), with board `k`'s clock set to the tick time — or left where it
//! is if the previous tick ran past it (counted as an overrun). Inside `tick` the node uses its
//! [`NodeHandles`]; every transaction, conversion and delay advances its board's clock.
//! Ticks never interleave: they run in order of tick time, ties by board index.
//!
//! # Measured figures
//! Compass words against truth (50 units × 20 still attitudes, `tests/hmc6343.rs`), rms
//! heading / pitch / roll: perfect part 0.03° / 0.03° / 0.03°; default errors, still
//! 2.48° / 0.80° / 1.00°; with 2 m/s² of horizontal linear acceleration 18.9° / 8.1° / 9.6°.
//! On the walking garment the swinging forearm and shin reach 51° and 88° of 3-D error.
//! Speed of the garment with the firmware on it: `sim-garment`'s bench; figures in
//! `docs/results.md`.
#![cfg_attr(not(feature = "std"), no_std)]
#![warn(missing_docs)]

pub mod adxl345;
pub mod board;
pub mod body_poses;
pub mod calibration_poses;
pub mod clock;
pub mod exercises;
pub mod fault;
pub mod garment;
pub mod hard_iron_turns;
pub mod hmc6343;
pub mod i2c;
pub mod indoor_field;
pub mod link;
pub mod lpr530al;
pub mod lsm6dsox;
pub mod math;
pub mod mmc5983ma;
pub mod motions;
pub mod mounting;
pub mod rng;
pub mod skeleton;
pub mod truth;
pub mod walk;
pub mod wearer;

pub use board::{Board, BoardConfig, BoardFaults, ChipSet, GyroPairAdc, Scene, TruthSource};
pub use garment::{Garment, GarmentConfig, NodeHandles, RunStats, SimNode};
