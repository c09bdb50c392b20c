//! Chunks: the header checked against the file and the size caps, the records decompressed
//! into exactly the declared size and checked against the CRC; a chunk cut short read as far
//! as it decompresses; the resynchronisation test after damage.

use super::cursor::{record_at, Cursor};
use super::format::{op, MAX_CHUNK_BYTES, MAX_RATIO, RATIO_FLOOR_BYTES};

/// A chunk's header fields and its compressed records.
pub(super) struct Chunk<'a> {
    uncompressed_size: u64,
    uncompressed_crc: u32,
    compression: &'a str,
    records: &'a [u8],
}

/// Why a chunk was not used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum ChunkFault {
    /// Its header does not parse or is inconsistent.
    Header,
    /// A compression other than none, zstd, lz4.
    Compression,
    /// Declares more than [`MAX_CHUNK_BYTES`] or more than [`MAX_RATIO`] × its compressed size.
    TooLarge,
    /// Does not decompress to its declared size.
    Decompression,
    /// Its CRC does not match.
    Crc,
}

pub(super) fn parse_chunk(content: &[u8]) -> Result<Chunk<'_>, ChunkFault> {
    let mut c = Cursor::new(content);
    let header = (|| {
        let _start = c.u64()?;
        let _end = c.u64()?;
        let uncompressed_size = c.u64()?;
        let uncompressed_crc = c.u32()?;
        let compression = c.string()?;
        let len = usize::try_from(c.u64()?).ok()?;
        let records = c.take(len)?;
        // The records fill the rest of the chunk exactly.
        (c.pos == content.len()).then_some(Chunk {
            uncompressed_size,
            uncompressed_crc,
            compression,
            records,
        })
    })()
    .ok_or(ChunkFault::Header)?;
    if !matches!(header.compression, "" | "zstd" | "lz4") {
        return Err(ChunkFault::Compression);
    }
    let size = header.uncompressed_size;
    let ratio_cap = (header.records.len() as u64).saturating_mul(MAX_RATIO);
    if size > MAX_CHUNK_BYTES || (size > RATIO_FLOOR_BYTES && size > ratio_cap) {
        return Err(ChunkFault::TooLarge);
    }
    if header.compression.is_empty() && size != header.records.len() as u64 {
        return Err(ChunkFault::Header);
    }
    Ok(header)
}

/// The chunk's records, decompressed into exactly the declared size (bounded by
/// [`parse_chunk`]'s caps) and checked against the CRC.
pub(super) fn decompress(chunk: &Chunk<'_>) -> Result<Vec<u8>, ChunkFault> {
    use std::io::Read as _;
    let size = chunk.uncompressed_size as usize;
    let out = match chunk.compression {
        "" => chunk.records.to_vec(),
        "zstd" => zstd::bulk::Decompressor::new()
            .and_then(|mut d| d.decompress(chunk.records, size))
            .map_err(|_| ChunkFault::Decompression)?,
        _ => {
            let mut out = Vec::with_capacity(size);
            let decoder =
                lz4::Decoder::new(chunk.records).map_err(|_| ChunkFault::Decompression)?;
            // One byte more than declared shows a chunk that holds more.
            decoder
                .take(size as u64 + 1)
                .read_to_end(&mut out)
                .map_err(|_| ChunkFault::Decompression)?;
            out
        }
    };
    if out.len() != size {
        return Err(ChunkFault::Decompression);
    }
    if chunk.uncompressed_crc != 0 && crc32fast::hash(&out) != chunk.uncompressed_crc {
        return Err(ChunkFault::Crc);
    }
    Ok(out)
}

/// The records of a chunk at `pos` whose length runs past the end of `bytes` (a file cut
/// short, or a damaged length), decompressed from the bytes present: the whole chunk if its
/// CRC then matches, else the complete records of what decompresses (streams decompress in
/// order), within the size caps. `None` if no chunk header is there.
pub(super) fn chunk_prefix(bytes: &[u8], pos: usize) -> Option<Vec<u8>> {
    use std::io::Read as _;
    let mut c = Cursor::new(bytes.get(pos..)?);
    if c.take(1)?[0] != op::CHUNK {
        return None;
    }
    let _len = c.u64()?;
    let (_start, _end) = (c.u64()?, c.u64()?);
    let (size, crc) = (c.u64()?, c.u32()?);
    let compression = c.string()?;
    let _claimed = c.u64()?;
    let present = c.rest();
    let ratio_cap = (present.len() as u64).saturating_mul(MAX_RATIO);
    if size > MAX_CHUNK_BYTES || (size > RATIO_FLOOR_BYTES && size > ratio_cap) {
        return None;
    }
    let mut out = Vec::new();
    // A read error ends the stream; what was decompressed before it is kept.
    let _ = match compression {
        "" => {
            out.extend_from_slice(&present[..present.len().min(size as usize)]);
            Ok(0)
        }
        "zstd" => zstd::stream::read::Decoder::with_buffer(present)
            .ok()?
            .take(size)
            .read_to_end(&mut out),
        "lz4" => lz4::Decoder::new(present)
            .ok()?
            .take(size)
            .read_to_end(&mut out),
        _ => return None,
    };
    if out.len() as u64 == size && crc != 0 && crc32fast::hash(&out) != crc {
        return None;
    }
    Some(out)
}

/// Whether a chunk could start at `pos`: its header is self-consistent and fits the file
/// (the resynchronisation test; decompression and the CRC then confirm it).
pub(super) fn plausible_chunk(bytes: &[u8], pos: usize) -> bool {
    match record_at(bytes, pos) {
        Some((op::CHUNK, content)) => parse_chunk(content).is_ok(),
        _ => false,
    }
}
