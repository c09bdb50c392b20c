//! Tier-1 sensor-board firmware (thesis sec. 3.1, 4.1, 4.2): drivers and the node loop, generic
//! over `embedded-hal` 1.0 so the same code runs on a real board, in QEMU and against `sim-bus`.
//! `#![no_std]`, no heap: a [`Node`] is a plain value the board keeps in `main`'s frame.
//!
//! - [`adxl345`], [`hmc6343`], [`lpr530al`]: the thesis board's devices, one driver each;
//! - [`lsm6dsox`], [`mmc5983ma`]: the current parts that replace them (issue 29,
//!   `docs/hardware.md`);
//! - [`detect`]: which of those parts a board carries, probed at boot;
//! - [`adc`]: the converter trait the analog gyros are read through;
//! - [`node`]: the tick loop that turns readings into packets on the Tier-2 link;
//! - [`time`]: the clock trait its tick budget reads.
//!
//! A board hands the node its buses, ADC, delay and clock, boots it, then calls
//! [`Node::tick`] from its timer. On the simulated garment that wiring is `sim-garment`'s
//! (its crate docs run a node on a simulated board); the tests here script the exact bus
//! transactions with `embedded-hal-mock`.
//!
//! Boards: `boards/stm32f411` (WeAct Black Pill) and `boards/qemu-an386` (the whole garment
//! on an emulated Cortex-M4F); `cargo xtask size` checks the real board's footprint.
#![cfg_attr(not(any(feature = "std", test)), no_std)]

pub mod adc;
pub mod adxl345;
pub mod detect;
pub mod hmc6343;
pub mod lpr530al;
pub mod lsm6dsox;
pub mod mmc5983ma;
pub mod node;
pub mod time;

pub use node::{Node, NodeConfig, SampleRate};
