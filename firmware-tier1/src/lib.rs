//! Tier-1 sensor-board firmware (thesis sec. 3.1, 4.1, 4.2): drivers and the node loop, generic
//! over `embedded-hal` 1.0 so the same code runs on a real board, in QEMU and against `sim-bus`.
//! `#![no_std]`, no heap: a [`Node`] is a plain value the board keeps in `main`'s frame.
//!
//! - [`adxl345`], [`hmc6343`], [`lpr530al`]: the board's devices, one driver each;
//! - [`adc`]: the converter trait the analog gyros are read through;
//! - [`node`]: the tick loop that turns readings into packets on the Tier-2 link;
//! - [`time`]: the clock trait its tick budget reads.
//!
//! A board hands the node its buses, ADC, delay and clock, boots it, then calls
//! [`Node::tick`] from its timer. Here on one simulated board (`sim-bus` wires the handles):
//!
//! ```
//! use protocol::PacketKind;
//! use sim_bus::motions::StillPose;
//! use sim_bus::{tier1, Garment, GarmentConfig};
//!
//! let garment = Garment::new(StillPose::default(), tier1::after_boot(GarmentConfig::<1>::new(1)));
//! // NodeConfig::garment: 60 Hz, compass every 6th packet, announce every 600.
//! let mut node = tier1::boot_node(&garment, 0, tier1::garment_node_config(0)).unwrap();
//! let first = node.tick();
//! assert_eq!(first.kind, PacketKind::Full);
//! assert!(first.delivery.sent() && first.faults.none());
//! assert_eq!(node.tick().kind, PacketKind::Half);
//! ```
//!
//! Boards: `boards/stm32f411` (WeAct Black Pill) and `boards/qemu-an386` (the whole garment
//! on an emulated Cortex-M4F); `cargo xtask size` checks the real board's footprint.
#![cfg_attr(not(any(feature = "std", test)), no_std)]

pub mod adc;
pub mod adxl345;
pub mod hmc6343;
pub mod lpr530al;
pub mod node;
pub mod time;

pub use node::{Node, NodeConfig, SampleRate};
