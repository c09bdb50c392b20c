//! The streaming decoder: feed it whatever the serial port returned — one byte, half a frame or
//! a thousand frames — and iterate the packets and errors it completes. It resynchronises at
//! every 0x00, so damage costs at most the frames it touches; it never allocates and never
//! panics.

use crate::cobs;
use crate::codec::{parse_raw, FrameError, MAX_FRAME_LEN};
use crate::packet::{Packet, MAX_SENSORS};

/// A rejected frame and where it started in the stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DecodeError {
    /// Byte offset in the stream (counted from the decoder's first byte) of the frame's first
    /// byte.
    pub offset: u64,
    /// What was wrong.
    pub error: FrameError,
}

impl core::fmt::Display for DecodeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "frame at stream byte {}: {}", self.offset, self.error)
    }
}

#[cfg(feature = "std")]
impl std::error::Error for DecodeError {}

/// Per-sensor counters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SensorCounters {
    /// Data packets (half + full) accepted.
    pub packets: u64,
    /// Data packets missing according to sequence-number gaps.
    pub lost: u64,
    /// Data packets that repeated the previous sequence number.
    pub duplicates: u64,
    /// Announce packets accepted.
    pub announces: u64,
}

/// What the decoder has seen so far.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DecoderStats {
    /// Bytes fed in.
    pub bytes_received: u64,
    /// Frames that decoded into packets.
    pub frames_accepted: u64,
    /// Bytes of rejected frames, delimiters included.
    pub bytes_discarded: u64,
    /// 0x00 bytes with no frame before them (idle fill or a flush before the first frame).
    pub idle_bytes: u64,
    /// Frames rejected for a CRC mismatch.
    pub crc_errors: u64,
    /// Frames rejected for bad COBS stuffing.
    pub cobs_errors: u64,
    /// Frames longer than [`MAX_FRAME_LEN`].
    pub oversize_frames: u64,
    /// Frames of an unknown protocol version.
    pub version_errors: u64,
    /// Frames whose length does not fit their kind.
    pub length_errors: u64,
    /// Frames with a field value no sender produces.
    pub field_errors: u64,
    /// Counters per sensor id.
    pub sensors: [SensorCounters; MAX_SENSORS],
}

impl DecoderStats {
    /// Frames rejected for any reason.
    pub fn frames_rejected(&self) -> u64 {
        self.crc_errors
            + self.cobs_errors
            + self.oversize_frames
            + self.version_errors
            + self.length_errors
            + self.field_errors
    }

    /// Data packets lost over all sensors.
    pub fn lost_packets(&self) -> u64 {
        self.sensors.iter().map(|s| s.lost).sum()
    }
}

/// Sentinel for "no data packet seen yet" in the per-sensor sequence table.
const NO_SEQ: u16 = u16::MAX;

/// Streaming frame decoder. See the module docs.
#[derive(Debug, Clone)]
pub struct Decoder {
    /// COBS bytes of a frame split across `feed` calls.
    partial: [u8; MAX_FRAME_LEN],
    partial_len: usize,
    /// Set when the current frame outgrew `partial`: skip to the next delimiter.
    overflowing: bool,
    overflow_len: usize,
    /// Stream offset of the next byte to be fed.
    offset: u64,
    /// Stream offset of the first byte of the frame being assembled.
    frame_start: u64,
    /// Last data-packet sequence number per sensor, or [`NO_SEQ`].
    last_seq: [u16; MAX_SENSORS],
    stats: DecoderStats,
}

impl Default for Decoder {
    fn default() -> Self {
        Decoder::new()
    }
}

impl Decoder {
    /// A decoder at the start of a stream.
    pub const fn new() -> Decoder {
        Decoder {
            partial: [0; MAX_FRAME_LEN],
            partial_len: 0,
            overflowing: false,
            overflow_len: 0,
            offset: 0,
            frame_start: 0,
            last_seq: [NO_SEQ; MAX_SENSORS],
            stats: DecoderStats {
                bytes_received: 0,
                frames_accepted: 0,
                bytes_discarded: 0,
                idle_bytes: 0,
                crc_errors: 0,
                cobs_errors: 0,
                oversize_frames: 0,
                version_errors: 0,
                length_errors: 0,
                field_errors: 0,
                sensors: [SensorCounters {
                    packets: 0,
                    lost: 0,
                    duplicates: 0,
                    announces: 0,
                }; MAX_SENSORS],
            },
        }
    }

    /// Counters so far.
    pub fn stats(&self) -> &DecoderStats {
        &self.stats
    }

    /// Feed a chunk of the stream; iterate the result for the packets and errors it completes.
    /// Bytes of an unfinished frame are kept for the next call. Dropping the iterator early
    /// drops the rest of the chunk unread (it is not counted as received).
    pub fn feed<'d, 'c>(&'d mut self, chunk: &'c [u8]) -> Feed<'d, 'c> {
        Feed {
            decoder: self,
            input: chunk,
        }
    }

    /// End of stream: a frame still waiting for its delimiter is reported as truncated and
    /// counted as discarded.
    pub fn finish(&mut self) -> Option<DecodeError> {
        let pending = if self.overflowing {
            self.overflow_len
        } else {
            self.partial_len
        };
        self.partial_len = 0;
        self.overflowing = false;
        self.overflow_len = 0;
        if pending == 0 {
            return None;
        }
        self.stats.bytes_discarded += pending as u64;
        self.stats.length_errors += 1;
        Some(DecodeError {
            offset: self.frame_start,
            error: FrameError::Truncated {
                kind: None,
                len: pending,
                expected: 0,
            },
        })
    }

    /// Decode one delimited frame's COBS bytes (delimiter excluded) and account for it.
    fn complete(&mut self, frame: FrameSource) -> Result<Packet, DecodeError> {
        let start = self.frame_start;
        let (len, result) = match frame {
            FrameSource::Partial => {
                let len = self.partial_len;
                self.partial_len = 0;
                (len, decode_cobs_frame(&self.partial[..len]))
            }
            FrameSource::Oversize(len) => (len, Err(FrameError::Oversize { len })),
            FrameSource::Slice(bytes) => (bytes.len(), decode_cobs_frame(bytes)),
        };
        match result {
            Ok(packet) => {
                self.stats.frames_accepted += 1;
                self.track_sequence(&packet);
                Ok(packet)
            }
            Err(error) => {
                self.stats.bytes_discarded += len as u64 + 1;
                match error {
                    FrameError::Cobs(_) => self.stats.cobs_errors += 1,
                    FrameError::Crc { .. } => self.stats.crc_errors += 1,
                    FrameError::Oversize { .. } => self.stats.oversize_frames += 1,
                    FrameError::UnknownVersion { .. } => self.stats.version_errors += 1,
                    FrameError::Truncated { .. } | FrameError::TooLong { .. } => {
                        self.stats.length_errors += 1
                    }
                    FrameError::InvalidField { .. } => self.stats.field_errors += 1,
                }
                Err(DecodeError {
                    offset: start,
                    error,
                })
            }
        }
    }

    fn track_sequence(&mut self, packet: &Packet) {
        let header = packet.header();
        let i = header.sensor.index();
        let counters = &mut self.stats.sensors[i];
        match packet {
            Packet::Announce(_) => {
                // The announce names the next data packet's number: a rebooted node restarts
                // its count without that looking like loss.
                counters.announces += 1;
                self.last_seq[i] = u16::from(header.seq.wrapping_sub(1));
            }
            Packet::Half(_) | Packet::Full(_) => {
                counters.packets += 1;
                if self.last_seq[i] != NO_SEQ {
                    let last = self.last_seq[i] as u8;
                    if header.seq == last {
                        counters.duplicates += 1;
                    } else {
                        counters.lost += u64::from(header.seq.wrapping_sub(last).wrapping_sub(1));
                    }
                }
                self.last_seq[i] = u16::from(header.seq);
            }
        }
    }
}

enum FrameSource<'c> {
    Partial,
    Oversize(usize),
    Slice(&'c [u8]),
}

/// Unstuff and parse one frame's COBS bytes (delimiter excluded).
fn decode_cobs_frame(stuffed: &[u8]) -> Result<Packet, FrameError> {
    if stuffed.len() >= MAX_FRAME_LEN {
        return Err(FrameError::Oversize { len: stuffed.len() });
    }
    let mut raw = [0u8; MAX_FRAME_LEN];
    let n = cobs::decode(stuffed, &mut raw).map_err(FrameError::Cobs)?;
    parse_raw(&raw[..n])
}

/// Decode exactly one frame (with or without its trailing 0x00), outside any stream.
pub fn decode_frame(frame: &[u8]) -> Result<Packet, FrameError> {
    let stuffed = match frame.split_last() {
        Some((0, rest)) => rest,
        _ => frame,
    };
    decode_cobs_frame(stuffed)
}

/// Iterator over what one chunk completes; see [`Decoder::feed`].
pub struct Feed<'d, 'c> {
    decoder: &'d mut Decoder,
    input: &'c [u8],
}

impl Iterator for Feed<'_, '_> {
    type Item = Result<Packet, DecodeError>;

    fn next(&mut self) -> Option<Self::Item> {
        let d = &mut *self.decoder;
        loop {
            if self.input.is_empty() {
                return None;
            }
            let delimiter = self.input.iter().position(|&b| b == 0);
            let take = delimiter.map_or(self.input.len(), |p| p + 1);
            let (bytes, rest) = self.input.split_at(take);
            self.input = rest;
            d.stats.bytes_received += take as u64;
            let body = &bytes[..delimiter.unwrap_or(take)];
            let fresh = d.partial_len == 0 && !d.overflowing;
            if fresh {
                d.frame_start = d.offset;
            }
            d.offset += take as u64;
            match delimiter {
                // The common case: a whole frame inside this chunk, decoded where it lies.
                Some(_) if fresh => {
                    if body.is_empty() {
                        d.stats.idle_bytes += 1;
                        continue;
                    }
                    return Some(d.complete(FrameSource::Slice(body)));
                }
                Some(_) if d.overflowing => {
                    let len = d.overflow_len + body.len();
                    d.overflowing = false;
                    d.overflow_len = 0;
                    return Some(d.complete(FrameSource::Oversize(len)));
                }
                Some(_) => {
                    if !d.append(body) {
                        let len = d.partial_len + body.len();
                        d.partial_len = 0;
                        return Some(d.complete(FrameSource::Oversize(len)));
                    }
                    return Some(d.complete(FrameSource::Partial));
                }
                None if d.overflowing => d.overflow_len += body.len(),
                None => {
                    if !d.append(body) {
                        d.overflowing = true;
                        d.overflow_len = d.partial_len + body.len();
                        d.partial_len = 0;
                    }
                }
            }
        }
    }
}

impl Decoder {
    /// Append to the partial frame; false if it would not fit.
    fn append(&mut self, bytes: &[u8]) -> bool {
        let end = self.partial_len + bytes.len();
        if end >= MAX_FRAME_LEN {
            return false;
        }
        self.partial[self.partial_len..end].copy_from_slice(bytes);
        self.partial_len = end;
        true
    }
}
