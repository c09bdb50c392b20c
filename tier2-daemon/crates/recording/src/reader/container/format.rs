//! The file format's fixed facts (MCAP spec, mcap.dev/spec): the magic, the record opcodes,
//! the fixed field sizes, and the size caps this reader holds every chunk to.

/// The MCAP magic, at the start and at the end of a file.
pub const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// Record opcodes (MCAP spec, "Records").
pub mod op {
    pub const HEADER: u8 = 0x01;
    pub const FOOTER: u8 = 0x02;
    pub const SCHEMA: u8 = 0x03;
    pub const CHANNEL: u8 = 0x04;
    pub const MESSAGE: u8 = 0x05;
    pub const CHUNK: u8 = 0x06;
    pub const MESSAGE_INDEX: u8 = 0x07;
    pub const METADATA: u8 = 0x0C;
    pub const DATA_END: u8 = 0x0F;
    /// 0x80..=0xFF are private records (skipped); 0x10..=0x7F are reserved.
    pub const LAST_DEFINED: u8 = 0x0F;
    pub const FIRST_PRIVATE: u8 = 0x80;
}

/// Opcode + length.
pub const RECORD_PREFIX: usize = 9;
/// A chunk's fixed fields: start and end time, uncompressed size, CRC, the compression
/// string's length, the records' length (the compression string comes between).
pub const CHUNK_FIXED: usize = 8 + 8 + 8 + 4 + 4 + 8;
/// A message's fixed fields: channel, sequence, log and publish time.
pub const MESSAGE_FIXED: usize = 2 + 4 + 8 + 8;

/// Largest decompressed chunk accepted, bytes. tier2 closes chunks at 1 MiB
/// (`writer::series::open_writer`); other writers' defaults are about as large.
pub const MAX_CHUNK_BYTES: u64 = 64 << 20;
/// Largest decompression ratio accepted above [`RATIO_FLOOR_BYTES`]. tier2's JSON compresses
/// about 10:1 with zstd level 1; a chunk claiming more than this is a decompression bomb.
pub const MAX_RATIO: u64 = 256;
/// Below this decompressed size a chunk's ratio is not checked (tiny chunks compress poorly
/// but cannot do harm).
pub const RATIO_FLOOR_BYTES: u64 = 1 << 20;
