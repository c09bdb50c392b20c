//! Wire format of the e-textile motion-capture garment (thesis sec. 4.2, fig. 4.2): the packets a
//! Tier-1 board sends, their COBS/CRC framing, and a streaming decoder for the Tier-2 side.
//!
//! `#![no_std]` and no allocation: the firmware encodes into a stack buffer, the daemon decodes
//! arbitrary chunks of a serial stream. The byte layout is in `SPEC.md`.
#![no_std]

#[cfg(feature = "std")]
extern crate std;

mod packet;

pub use packet::*;

/// Version of the wire format described in SPEC.md.
pub const PROTOCOL_VERSION: u8 = 1;
