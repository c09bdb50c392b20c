//! Tier-1 sensor-board firmware (thesis sec. 3.1, 4.1, 4.2): drivers and the node loop, generic
//! over `embedded-hal` 1.0 so the same code runs on a real board, in QEMU and against `sim-bus`.
//!
//! - [`adxl345`], [`hmc6343`], [`lpr530al`]: the board's devices, one driver each;
//! - [`adc`]: the converter trait the analog gyros are read through;
//! - [`node`]: the tick loop that turns readings into packets on the Tier-2 link;
//! - [`time`]: the clock trait its tick budget reads.
#![cfg_attr(not(any(feature = "std", test)), no_std)]

pub mod adc;
pub mod adxl345;
pub mod hmc6343;
pub mod lpr530al;
pub mod node;
pub mod time;

pub use node::{Node, NodeConfig, SampleRate};
