//! The firmware on the simulated garment: the one crate that knows both the world (`sim-bus`:
//! chips, buses, motion, truth) and the firmware (`firmware-tier1`). It boots a real firmware
//! [`Node`](firmware_tier1::Node) on each simulated board ([`node`]), wires the board's gyro
//! ADC to the firmware's converter trait ([`adc`]), and — with `std` — runs the garment as a
//! byte source: the bridge's UART output as the reads a serial port would return
//! ([`stream`]). The QEMU board, the firmware's garment tests, `tier2 simulate` and the
//! end-to-end tests all build their garments here.
//!
//! ```
//! use protocol::PacketKind;
//! use sim_bus::motions::StillPose;
//! use sim_bus::{Garment, GarmentConfig};
//! use sim_garment::node::{after_boot, boot_node, garment_node_config};
//!
//! let garment = Garment::new(StillPose::default(), after_boot(GarmentConfig::<1>::new(1)));
//! // NodeConfig::garment: 60 Hz, compass every 6th packet, announce every 600.
//! let mut node = boot_node(&garment, 0, garment_node_config(0)).unwrap();
//! let first = node.tick();
//! assert_eq!(first.kind, PacketKind::Full);
//! assert!(first.delivery.sent() && first.faults.none());
//! assert_eq!(node.tick().kind, PacketKind::Half);
//! ```
#![cfg_attr(not(feature = "std"), no_std)]
#![warn(missing_docs)]

pub mod adc;
pub mod node;
#[cfg(feature = "std")]
pub mod stream;

pub use node::{after_boot, boot_node, garment_node_config, BootError, FirmwareNode, BOOT_NS};
