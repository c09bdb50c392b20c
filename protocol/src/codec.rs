//! Packet ⇄ frame bytes. The per-sample packets are bit-packed by hand (postcard's varints would
//! spend 2 bytes on every 10- or 13-bit count); the announce packet, sent rarely, is postcard.
//! Byte tables: SPEC.md.

use crate::cobs;
use crate::crc::crc16;
use crate::packet::*;
use crate::PROTOCOL_VERSION;

/// Header bytes: kind/frame/id, faults/saturation, sequence number.
pub const HEADER_LEN: usize = 3;
/// Half-packet payload: 3 × 13-bit accel + 4 × 10-bit gyro + 1 pad bit = 80 bits.
pub const HALF_PAYLOAD_LEN: usize = 10;
/// Full-packet payload: half payload (79 bits) + 12 + 11 + 12 compass bits + 1 + 10 Vref bits +
/// 3 pad bits = 128 bits.
pub const FULL_PAYLOAD_LEN: usize = 16;
/// Largest postcard encoding of [`Announce`]: 9 one-byte fields plus 5 u16 varints of ≤ 3 bytes.
pub const ANNOUNCE_MAX_PAYLOAD_LEN: usize = 9 + 5 * 3 - 1;
/// CRC-16 bytes at the end of every frame.
pub const CRC_LEN: usize = 2;
/// Longest unstuffed frame (header + payload + CRC).
pub const MAX_RAW_LEN: usize = HEADER_LEN + ANNOUNCE_MAX_PAYLOAD_LEN + CRC_LEN;
/// Longest frame on the wire, COBS overhead and the 0x00 delimiter included.
pub const MAX_FRAME_LEN: usize = cobs::max_encoded_len(MAX_RAW_LEN) + 1;

/// Wire length of a half packet (COBS + delimiter included).
pub const HALF_FRAME_LEN: usize =
    cobs::max_encoded_len(HEADER_LEN + HALF_PAYLOAD_LEN + CRC_LEN) + 1;
/// Wire length of a full packet.
pub const FULL_FRAME_LEN: usize =
    cobs::max_encoded_len(HEADER_LEN + FULL_PAYLOAD_LEN + CRC_LEN) + 1;

const KIND_HALF: u8 = 0b00;
const KIND_FULL: u8 = 0b01;
const KIND_ANNOUNCE: u8 = 0b10;
/// Reserved for every future protocol version: the next byte is the version number, so an old
/// decoder reports [`FrameError::UnknownVersion`] instead of misreading.
const KIND_VERSIONED: u8 = 0b11;

/// Why a packet could not be encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EncodeError {
    /// The caller's buffer is shorter than the frame.
    BufferTooSmall {
        /// Bytes the frame needs.
        needed: usize,
        /// Bytes the buffer has.
        got: usize,
    },
    /// A field holds a value its wire slot cannot carry.
    FieldOutOfRange {
        /// The field, e.g. `"accel.x"`.
        field: &'static str,
        /// The value refused.
        value: i32,
    },
}

impl core::fmt::Display for EncodeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            EncodeError::BufferTooSmall { needed, got } => {
                write!(f, "frame needs {needed} bytes but the buffer has {got}")
            }
            EncodeError::FieldOutOfRange { field, value } => {
                write!(f, "{field} = {value} does not fit its wire slot")
            }
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for EncodeError {}

/// Why a delimited frame was rejected (the decoder wraps this with the stream offset).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameError {
    /// COBS stuffing is inconsistent.
    Cobs(cobs::CobsError),
    /// CRC over header and payload does not match the frame's last two bytes.
    Crc {
        /// CRC computed over the received bytes.
        expected: u16,
        /// CRC the frame carried.
        got: u16,
    },
    /// More bytes arrived before a delimiter than any frame has.
    Oversize {
        /// Bytes seen before the delimiter (or before giving up).
        len: usize,
    },
    /// A frame of a protocol version this decoder does not speak.
    UnknownVersion {
        /// The version the frame claims.
        version: u8,
    },
    /// The frame is shorter than its kind requires.
    Truncated {
        /// Packet kind from the header, if the header was complete.
        kind: Option<PacketKind>,
        /// Unstuffed length received (CRC included).
        len: usize,
        /// Length the kind requires.
        expected: usize,
    },
    /// The frame is longer than its kind allows.
    TooLong {
        /// Packet kind from the header.
        kind: PacketKind,
        /// Unstuffed length received (CRC included).
        len: usize,
        /// Length the kind requires.
        expected: usize,
    },
    /// A field holds a value the sender could not have produced.
    InvalidField {
        /// The field, e.g. `"compass.heading"`.
        field: &'static str,
    },
}

impl core::fmt::Display for FrameError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            FrameError::Cobs(cobs::CobsError::ZeroCode { at }) => {
                write!(f, "bad COBS: zero byte at frame offset {at}")
            }
            FrameError::Cobs(cobs::CobsError::Overrun { at }) => {
                write!(
                    f,
                    "bad COBS: code byte at frame offset {at} runs past the frame"
                )
            }
            FrameError::Crc { expected, got } => {
                write!(
                    f,
                    "frame CRC mismatch: expected {expected:04X}, got {got:04X}"
                )
            }
            FrameError::Oversize { len } => {
                write!(
                    f,
                    "oversize frame: {len} bytes without a delimiter (max {MAX_FRAME_LEN})"
                )
            }
            FrameError::UnknownVersion { version } => write!(
                f,
                "unknown protocol version {version} (this decoder speaks {PROTOCOL_VERSION})"
            ),
            FrameError::Truncated {
                kind,
                len,
                expected,
            } => write!(
                f,
                "truncated {} frame: {len} bytes, expected {expected}",
                kind_name(*kind)
            ),
            FrameError::TooLong {
                kind,
                len,
                expected,
            } => write!(
                f,
                "{} frame too long: {len} bytes, expected {expected}",
                kind_name(Some(*kind))
            ),
            FrameError::InvalidField { field } => write!(f, "invalid value in field {field}"),
        }
    }
}

fn kind_name(kind: Option<PacketKind>) -> &'static str {
    match kind {
        Some(PacketKind::Half) => "half",
        Some(PacketKind::Full) => "full",
        Some(PacketKind::Announce) => "announce",
        None => "unknown-kind",
    }
}

/// MSB-first bit writer over a fixed buffer.
struct BitWriter<'a> {
    buf: &'a mut [u8],
    bit: usize,
}

impl BitWriter<'_> {
    fn put(&mut self, value: u32, bits: u32) {
        for i in (0..bits).rev() {
            if value >> i & 1 != 0 {
                self.buf[self.bit / 8] |= 0x80 >> (self.bit % 8);
            }
            self.bit += 1;
        }
    }
}

/// MSB-first bit reader over a 128-bit big-endian word.
struct BitReader {
    word: u128,
    left: u32,
}

impl BitReader {
    fn new(bytes: &[u8]) -> BitReader {
        let mut word = 0u128;
        for &b in bytes {
            word = word << 8 | u128::from(b);
        }
        BitReader {
            word,
            left: bytes.len() as u32 * 8,
        }
    }

    fn take(&mut self, bits: u32) -> u32 {
        self.left -= bits;
        (self.word >> self.left) as u32 & ((1u32 << bits) - 1)
    }

    fn take_signed(&mut self, bits: u32) -> i32 {
        let raw = self.take(bits);
        // Sign-extend from `bits` wide.
        ((raw << (32 - bits)) as i32) >> (32 - bits)
    }
}

fn check_signed(field: &'static str, v: i16, min: i16, max: i16) -> Result<u32, EncodeError> {
    if v < min || v > max {
        return Err(EncodeError::FieldOutOfRange {
            field,
            value: i32::from(v),
        });
    }
    Ok(v as i32 as u32)
}

fn check_unsigned(field: &'static str, v: u16, max: u16) -> Result<u32, EncodeError> {
    if v > max {
        return Err(EncodeError::FieldOutOfRange {
            field,
            value: i32::from(v),
        });
    }
    Ok(u32::from(v))
}

const ACCEL_MIN: i16 = -4096;
const ACCEL_MAX: i16 = 4095;
const GYRO_MAX: u16 = 1023;

fn put_sample(
    w: &mut BitWriter,
    accel: &AccelCounts,
    gyro: &GyroCounts,
) -> Result<(), EncodeError> {
    w.put(check_signed("accel.x", accel.x, ACCEL_MIN, ACCEL_MAX)?, 13);
    w.put(check_signed("accel.y", accel.y, ACCEL_MIN, ACCEL_MAX)?, 13);
    w.put(check_signed("accel.z", accel.z, ACCEL_MIN, ACCEL_MAX)?, 13);
    w.put(check_unsigned("gyro.a_x", gyro.a_x, GYRO_MAX)?, 10);
    w.put(check_unsigned("gyro.a_z", gyro.a_z, GYRO_MAX)?, 10);
    w.put(check_unsigned("gyro.b_y", gyro.b_y, GYRO_MAX)?, 10);
    w.put(check_unsigned("gyro.b_z", gyro.b_z, GYRO_MAX)?, 10);
    Ok(())
}

fn take_sample(r: &mut BitReader) -> (AccelCounts, GyroCounts) {
    let accel = AccelCounts {
        x: r.take_signed(13) as i16,
        y: r.take_signed(13) as i16,
        z: r.take_signed(13) as i16,
    };
    let gyro = GyroCounts {
        a_x: r.take(10) as u16,
        a_z: r.take(10) as u16,
        b_y: r.take(10) as u16,
        b_z: r.take(10) as u16,
    };
    (accel, gyro)
}

fn header_bytes(kind: u8, h: &Header) -> [u8; HEADER_LEN] {
    let frame = match h.compass_frame {
        CompassFrame::Level => 0b00,
        CompassFrame::UprightSideways => 0b01,
        CompassFrame::UprightFront => 0b10,
    };
    let f = &h.faults;
    let s = &h.saturation;
    let flags = u8::from(f.accel) << 7
        | u8::from(f.gyro_a) << 6
        | u8::from(f.gyro_b) << 5
        | u8::from(f.compass) << 4
        | u8::from(s.a_x) << 3
        | u8::from(s.a_z) << 2
        | u8::from(s.b_y) << 1
        | u8::from(s.b_z);
    [kind << 6 | frame << 4 | h.sensor.get(), flags, h.seq]
}

/// Write header, payload and CRC of `packet` (the unstuffed frame) into `raw`; returns its
/// length.
fn write_raw(packet: &Packet, raw: &mut [u8; MAX_RAW_LEN]) -> Result<usize, EncodeError> {
    let (kind, payload_len) = match packet {
        Packet::Half(p) => {
            let mut w = BitWriter {
                buf: &mut raw[HEADER_LEN..HEADER_LEN + HALF_PAYLOAD_LEN],
                bit: 0,
            };
            put_sample(&mut w, &p.accel, &p.gyro)?;
            (KIND_HALF, HALF_PAYLOAD_LEN)
        }
        Packet::Full(p) => {
            let mut w = BitWriter {
                buf: &mut raw[HEADER_LEN..HEADER_LEN + FULL_PAYLOAD_LEN],
                bit: 0,
            };
            put_sample(&mut w, &p.accel, &p.gyro)?;
            w.put(
                check_unsigned("compass.heading", p.compass.heading, 3600)?,
                12,
            );
            w.put(
                check_signed("compass.pitch", p.compass.pitch, -900, 900)?,
                11,
            );
            w.put(
                check_signed("compass.roll", p.compass.roll, -1800, 1800)?,
                12,
            );
            w.put(u32::from(p.vref.chip == GyroChip::B), 1);
            w.put(check_unsigned("vref.counts", p.vref.counts, GYRO_MAX)?, 10);
            (KIND_FULL, FULL_PAYLOAD_LEN)
        }
        Packet::Announce(p) => {
            let end = HEADER_LEN + ANNOUNCE_MAX_PAYLOAD_LEN;
            let used = postcard::to_slice(&p.announce, &mut raw[HEADER_LEN..end])
                .map_err(|_| EncodeError::FieldOutOfRange {
                    field: "announce",
                    value: 0,
                })?
                .len();
            (KIND_ANNOUNCE, used)
        }
    };
    raw[..HEADER_LEN].copy_from_slice(&header_bytes(kind, packet.header()));
    let body = HEADER_LEN + payload_len;
    let crc = crc16(&raw[..body]);
    raw[body..body + CRC_LEN].copy_from_slice(&crc.to_be_bytes());
    Ok(body + CRC_LEN)
}

/// Encode `packet` as one complete frame — COBS(header | payload | CRC-16) followed by 0x00 —
/// into `out`, and return the frame (a prefix of `out`). [`MAX_FRAME_LEN`] bytes always suffice.
pub fn encode<'a>(packet: &Packet, out: &'a mut [u8]) -> Result<&'a [u8], EncodeError> {
    let mut raw = [0u8; MAX_RAW_LEN];
    let len = write_raw(packet, &mut raw)?;
    let needed = cobs::max_encoded_len(len) + 1;
    if out.len() < needed {
        return Err(EncodeError::BufferTooSmall {
            needed,
            got: out.len(),
        });
    }
    let n = cobs::encode(&raw[..len], out).ok_or(EncodeError::BufferTooSmall {
        needed,
        got: out.len(),
    })?;
    out[n] = 0;
    Ok(&out[..=n])
}

/// Parse one unstuffed frame (header | payload | CRC) into a packet.
pub fn parse_raw(raw: &[u8]) -> Result<Packet, FrameError> {
    if raw.len() < HEADER_LEN + CRC_LEN {
        return Err(FrameError::Truncated {
            kind: None,
            len: raw.len(),
            expected: HEADER_LEN + CRC_LEN,
        });
    }
    let (body, crc_bytes) = raw.split_at(raw.len() - CRC_LEN);
    let got = u16::from_be_bytes([crc_bytes[0], crc_bytes[1]]);
    let expected = crc16(body);
    if got != expected {
        return Err(FrameError::Crc { expected, got });
    }
    let b0 = body[0];
    let kind = match b0 >> 6 {
        KIND_HALF => PacketKind::Half,
        KIND_FULL => PacketKind::Full,
        KIND_ANNOUNCE => PacketKind::Announce,
        _ => {
            // KIND_VERSIONED: byte 1 names the version.
            debug_assert_eq!(b0 >> 6, KIND_VERSIONED);
            return Err(FrameError::UnknownVersion { version: body[1] });
        }
    };
    let compass_frame = match (b0 >> 4) & 0b11 {
        0b00 => CompassFrame::Level,
        0b01 => CompassFrame::UprightSideways,
        0b10 => CompassFrame::UprightFront,
        _ => {
            return Err(FrameError::InvalidField {
                field: "header.compass_frame",
            })
        }
    };
    let sensor = SensorId::from_nibble(b0);
    let flags = body[1];
    let bit = |n: u8| flags >> n & 1 != 0;
    let header = Header {
        sensor,
        compass_frame,
        faults: Faults {
            accel: bit(7),
            gyro_a: bit(6),
            gyro_b: bit(5),
            compass: bit(4),
        },
        saturation: Saturation {
            a_x: bit(3),
            a_z: bit(2),
            b_y: bit(1),
            b_z: bit(0),
        },
        seq: body[2],
    };
    let payload = &body[HEADER_LEN..];
    let fixed_len = |expected_payload: usize| -> Result<(), FrameError> {
        let expected = HEADER_LEN + expected_payload + CRC_LEN;
        match payload.len().cmp(&expected_payload) {
            core::cmp::Ordering::Less => Err(FrameError::Truncated {
                kind: Some(kind),
                len: raw.len(),
                expected,
            }),
            core::cmp::Ordering::Greater => Err(FrameError::TooLong {
                kind,
                len: raw.len(),
                expected,
            }),
            core::cmp::Ordering::Equal => Ok(()),
        }
    };
    match kind {
        PacketKind::Half => {
            fixed_len(HALF_PAYLOAD_LEN)?;
            let mut r = BitReader::new(payload);
            let (accel, gyro) = take_sample(&mut r);
            if r.take(1) != 0 {
                return Err(FrameError::InvalidField { field: "half.pad" });
            }
            Ok(Packet::Half(HalfPacket {
                header,
                accel,
                gyro,
            }))
        }
        PacketKind::Full => {
            fixed_len(FULL_PAYLOAD_LEN)?;
            let mut r = BitReader::new(payload);
            let (accel, gyro) = take_sample(&mut r);
            let heading = r.take(12) as u16;
            let pitch = r.take_signed(11) as i16;
            let roll = r.take_signed(12) as i16;
            let chip = if r.take(1) == 1 {
                GyroChip::B
            } else {
                GyroChip::A
            };
            let counts = r.take(10) as u16;
            if heading > 3600 {
                return Err(FrameError::InvalidField {
                    field: "compass.heading",
                });
            }
            if !(-900..=900).contains(&pitch) {
                return Err(FrameError::InvalidField {
                    field: "compass.pitch",
                });
            }
            if !(-1800..=1800).contains(&roll) {
                return Err(FrameError::InvalidField {
                    field: "compass.roll",
                });
            }
            if r.take(3) != 0 {
                return Err(FrameError::InvalidField { field: "full.pad" });
            }
            Ok(Packet::Full(FullPacket {
                header,
                accel,
                gyro,
                compass: CompassWords {
                    heading,
                    pitch,
                    roll,
                },
                vref: VrefReading { chip, counts },
            }))
        }
        PacketKind::Announce => {
            // Trailing bytes are fields a newer firmware of this version appended (SPEC.md,
            // stability promise): the CRC vouches for them, this decoder does not need them.
            let (announce, _appended): (Announce, &[u8]) = postcard::take_from_bytes(payload)
                .map_err(|_| match payload.first() {
                    // The version is the first field: name it even if the rest won't parse.
                    Some(&v) if v != PROTOCOL_VERSION => FrameError::UnknownVersion { version: v },
                    _ => FrameError::InvalidField { field: "announce" },
                })?;
            if announce.protocol_version != PROTOCOL_VERSION {
                return Err(FrameError::UnknownVersion {
                    version: announce.protocol_version,
                });
            }
            if announce.vref_a > GYRO_MAX || announce.vref_b > GYRO_MAX {
                return Err(FrameError::InvalidField {
                    field: "announce.vref",
                });
            }
            Ok(Packet::Announce(AnnouncePacket { header, announce }))
        }
    }
}
