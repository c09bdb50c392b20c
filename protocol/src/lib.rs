//! Wire format of the e-textile motion-capture garment (thesis sec. 4.2, fig. 4.2): the packets a
//! Tier-1 board sends, their COBS/CRC framing, and a streaming decoder for the Tier-2 side.
//!
//! `#![no_std]` and no allocation: the firmware encodes into a stack buffer, the daemon decodes
//! arbitrary chunks of a serial stream. The byte layout and stability promise are in `SPEC.md`.
//!
//! ```
//! use protocol::*;
//!
//! let packet = Packet::Half(HalfPacket {
//!     header: Header {
//!         sensor: SensorId::new(3).unwrap(),
//!         compass_frame: CompassFrame::Level,
//!         faults: Faults::default(),
//!         saturation: Saturation::default(),
//!         seq: 41,
//!     },
//!     accel: AccelCounts { x: -12, y: 4, z: 256 },
//!     gyro: GyroCounts { a_x: 380, a_z: 381, b_y: 379, b_z: 382 },
//! });
//! let mut buf = [0u8; MAX_FRAME_LEN];
//! let frame = encode(&packet, &mut buf).unwrap();
//! assert_eq!(frame.len(), HALF_FRAME_LEN);
//!
//! let mut decoder = Decoder::new();
//! // Bytes may arrive in any chunking; here one byte at a time.
//! let mut got = Vec::new();
//! for byte in frame {
//!     got.extend(decoder.feed(core::slice::from_ref(byte)));
//! }
//! assert_eq!(got, vec![Ok(packet)]);
//! ```
#![no_std]

#[cfg(feature = "std")]
extern crate std;

pub mod cobs;
mod codec;
pub mod crc;
mod decoder;
mod packet;

pub use codec::{
    encode, parse_raw, EncodeError, FrameError, ANNOUNCE_MAX_PAYLOAD_LEN, CRC_LEN, FULL_FRAME_LEN,
    FULL_PAYLOAD_LEN, HALF_FRAME_LEN, HALF_PAYLOAD_LEN, HEADER_LEN, MAX_FRAME_LEN, MAX_RAW_LEN,
};
pub use decoder::{decode_frame, DecodeError, Decoder, DecoderStats, Feed, SensorCounters};
pub use packet::*;

/// Version of the wire format described in SPEC.md.
pub const PROTOCOL_VERSION: u8 = 1;
