//! The container walker against damaged, cut and hostile files.

use super::*;
use chunk::ChunkFault;

/// A recording written by the mcap crate itself (zstd chunks, as `tier2 run` writes).
fn written(messages: usize, compression: Option<mcap::Compression>) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    let mut w = mcap::WriteOptions::new()
        .compression(compression)
        .chunk_size(Some(4096))
        .create(&mut out)
        .unwrap();
    let a = w.add_channel(0, "/a", "json", &Default::default()).unwrap();
    let b = w.add_channel(0, "/b", "json", &Default::default()).unwrap();
    for i in 0..messages {
        let header = mcap::records::MessageHeader {
            channel_id: if i % 3 == 0 { b } else { a },
            sequence: i as u32,
            log_time: i as u64 * 1000,
            publish_time: i as u64 * 1000,
        };
        w.write_to_known_channel(&header, format!("{{\"i\":{i}}}").as_bytes())
            .unwrap();
    }
    w.finish().unwrap();
    drop(w);
    out.into_inner()
}

/// Topic, sequence, log time, payload.
type Stored = (String, u32, u64, Vec<u8>);

fn read_all(bytes: &[u8]) -> (Vec<Stored>, Damage) {
    let mut got = Vec::new();
    let damage = walk(bytes, &mut |m: RawMessage<'_>| {
        got.push((m.topic.to_string(), m.sequence, m.log_time, m.data.to_vec()))
    });
    (got, damage)
}

#[test]
fn reads_what_the_mcap_crate_writes() {
    for compression in [
        None,
        Some(mcap::Compression::Zstd),
        Some(mcap::Compression::Lz4),
    ] {
        let bytes = written(2000, compression);
        let (got, damage) = read_all(&bytes);
        assert_eq!(damage, Damage::default(), "{compression:?}");
        // The mcap crate's own reader agrees message for message.
        let theirs: Vec<Stored> = mcap::MessageStream::new(&bytes)
            .unwrap()
            .map(|m| {
                let m = m.unwrap();
                (
                    m.channel.topic.clone(),
                    m.sequence,
                    m.log_time,
                    m.data.to_vec(),
                )
            })
            .collect();
        assert_eq!(got, theirs, "{compression:?}");
        assert_eq!(got.len(), 2000);
    }
}

/// Where the chunk records of a good file start.
fn chunk_starts(bytes: &[u8]) -> Vec<usize> {
    let mut out = Vec::new();
    let mut pos = MAGIC.len();
    while let Some((opcode, content)) = record_at(bytes, pos) {
        if opcode == op::CHUNK {
            out.push(pos);
        }
        pos += RECORD_PREFIX + content.len();
    }
    out
}

#[test]
fn a_damaged_chunk_is_skipped_and_the_rest_read() {
    let bytes = written(2000, Some(mcap::Compression::Zstd));
    let (good, _) = read_all(&bytes);
    let chunks = chunk_starts(&bytes);
    assert!(chunks.len() > 10, "{}", chunks.len());
    // Flip a bit in the middle of the third chunk's compressed records: that chunk is
    // lost, the others read.
    let (_, content) = record_at(&bytes, chunks[2]).unwrap();
    let mut bad = bytes.clone();
    bad[chunks[2] + RECORD_PREFIX + content.len() / 2] ^= 0x10;
    let (got, damage) = read_all(&bad);
    assert_eq!((damage.chunks, damage.records), (1, 0), "{damage:?}");
    let per_chunk = good.len() / chunks.len();
    assert!(
        got.len() < good.len() && got.len() + 2 * per_chunk > good.len(),
        "{} of {}",
        got.len(),
        good.len()
    );
    assert!(got.iter().all(|m| good.contains(m)));
    assert_eq!(got.last(), good.last());
}

#[test]
fn a_length_past_the_end_resyncs_at_the_next_chunk() {
    let bytes = written(2000, Some(mcap::Compression::Zstd));
    let (good, _) = read_all(&bytes);
    // The first chunk's length field: its top byte set says 2^56 bytes follow.
    let first_chunk = chunk_starts(&bytes)[0];
    let mut bad = bytes.clone();
    bad[first_chunk + 8] = 0x34;
    let (got, damage) = read_all(&bad);
    assert_eq!(
        (damage.records, damage.chunks, damage.truncated),
        (1, 0, false)
    );
    // The chunk itself is decompressed from the bytes present (its CRC matches), then
    // the walk resyncs at the next: nothing is lost.
    assert_eq!(got, good);
    // With the chunk's compressed bytes damaged too, only its messages are gone.
    let (_, content) = record_at(&bytes, first_chunk).unwrap();
    bad[first_chunk + RECORD_PREFIX + content.len() / 2] ^= 0x01;
    let (got, damage) = read_all(&bad);
    assert_eq!(damage.records, 1, "{damage:?}");
    assert!(got.len() > good.len() * 3 / 4 && got.len() < good.len());
    assert_eq!(got.last(), good.last());
}

#[test]
fn a_file_cut_short_keeps_the_complete_chunks() {
    let bytes = written(2000, Some(mcap::Compression::Zstd));
    let (good, _) = read_all(&bytes);
    let chunks = chunk_starts(&bytes);
    let middle = chunks[chunks.len() / 2] + 50;
    for cut in [9, 100, middle, chunks[chunks.len() - 1] + 50] {
        let (got, damage) = read_all(&bytes[..cut]);
        assert_eq!(&good[..got.len()], &got[..], "cut at {cut}");
        assert!(damage.truncated, "cut at {cut}: {damage:?}");
    }
    // Cut in the summary: every message is read.
    let (got, _) = read_all(&bytes[..bytes.len() - 40]);
    assert_eq!(got, good);
    let (got, _) = read_all(&bytes[..middle]);
    assert!(got.len() > 500, "{}", got.len());
}

/// Every top-level record of a good file: (position, opcode, content length).
fn top_level_records(bytes: &[u8]) -> Vec<(usize, u8, usize)> {
    let mut out = Vec::new();
    let mut pos = MAGIC.len();
    while let Some((opcode, content)) = record_at(bytes, pos) {
        out.push((pos, opcode, content.len()));
        pos += RECORD_PREFIX + content.len();
    }
    out
}

/// One flipped bit in any record's length field (the header, a chunk, a message index, the
/// data end, a summary record, the footer) loses at most that record's own messages: a
/// length grown to cover what follows must not hide the next chunk. Every bit of every
/// length field of a file of 40 chunks is tried.
#[test]
fn a_flipped_length_bit_loses_at_most_its_own_record() {
    let bytes = written(2000, Some(mcap::Compression::Zstd));
    let (good, _) = read_all(&bytes);
    let records = top_level_records(&bytes);
    // Messages per chunk, in file order.
    let mut channels = Channels::default();
    let mut most = 0;
    for &(pos, _, len) in records.iter().filter(|r| r.1 == op::CHUNK) {
        let content = &bytes[pos + RECORD_PREFIX..pos + RECORD_PREFIX + len];
        let mut n = 0;
        let records = decompress(&parse_chunk(content).unwrap()).unwrap();
        chunk_records(
            &records,
            &mut channels,
            &mut |_: RawMessage<'_>| n += 1,
            &mut Damage::default(),
        );
        most = most.max(n);
    }
    assert!(most > 0 && most < 200, "{most} messages in a chunk");
    let mut failures = Vec::new();
    for &(pos, opcode, _) in &records {
        for bit in 0..64 {
            let mut bad = bytes.clone();
            bad[pos + 1 + bit / 8] ^= 1 << (bit % 8);
            // `written` numbers its messages 0.., so a message's sequence is its index.
            let (got, _) = read_all(&bad);
            let allowed = if opcode == op::CHUNK { most } else { 0 };
            if got.len() + allowed < good.len()
                || got.iter().any(|m| good.get(m.1 as usize) != Some(m))
            {
                failures.push((pos, opcode, bit, good.len() - got.len()));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} flips lost more (position, opcode, bit, lost): {:?}",
        failures.len(),
        records.len() * 64,
        &failures[..failures.len().min(20)]
    );
}

/// An uncompressed chunk holding one message record.
fn chunk(uncompressed_size: u64, compression: &str, records: &[u8]) -> Vec<u8> {
    let mut content = Vec::new();
    content.extend_from_slice(&0u64.to_le_bytes());
    content.extend_from_slice(&0u64.to_le_bytes());
    content.extend_from_slice(&uncompressed_size.to_le_bytes());
    content.extend_from_slice(&0u32.to_le_bytes());
    content.extend_from_slice(&(compression.len() as u32).to_le_bytes());
    content.extend_from_slice(compression.as_bytes());
    content.extend_from_slice(&(records.len() as u64).to_le_bytes());
    content.extend_from_slice(records);
    let mut out = vec![op::CHUNK];
    out.extend_from_slice(&(content.len() as u64).to_le_bytes());
    out.extend_from_slice(&content);
    out
}

#[test]
fn decompression_bombs_are_refused_before_allocating() {
    // 100 MiB of zeros compress to a few kilobytes: over the per-chunk cap.
    let zeros = vec![0u8; 100 << 20];
    let packed = zstd::bulk::compress(&zeros, 1).unwrap();
    let mut file = MAGIC.to_vec();
    file.extend(chunk(zeros.len() as u64, "zstd", &packed));
    let (got, damage) = read_all(&file);
    assert!(got.is_empty());
    assert_eq!(damage.chunks, 1);
    assert_eq!(parse_chunk(&file[17..]).err(), Some(ChunkFault::TooLarge));
    // 8 MiB (under the cap) but 1000:1: over the ratio.
    let packed = zstd::bulk::compress(&zeros[..8 << 20], 1).unwrap();
    assert!(packed.len() * 256 < 8 << 20);
    assert_eq!(
        parse_chunk(&chunk(8 << 20, "zstd", &packed)[9..]).err(),
        Some(ChunkFault::TooLarge)
    );
    // A chunk that lies about its size (says 10 bytes, holds 100 KiB) is refused.
    let packed = zstd::bulk::compress(&zeros[..100 << 10], 1).unwrap();
    let c = chunk(10, "zstd", &packed);
    let parsed = parse_chunk(&c[9..]).unwrap();
    assert_eq!(decompress(&parsed).err(), Some(ChunkFault::Decompression));
    // An unknown compression.
    assert_eq!(
        parse_chunk(&chunk(3, "gzip", b"abc")[9..]).err(),
        Some(ChunkFault::Compression)
    );
}
