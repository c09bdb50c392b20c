//! The decoder on long garment streams: random chunkings, corruption, and the link budget.

mod common;
use common::*;
use protocol::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[test]
fn random_chunkings_of_a_long_stream_yield_exactly_what_was_sent() {
    // Nine sensors, 60 Hz with a full packet every 6th tick, for 20 simulated minutes' worth of
    // sequence wrap-arounds (8,000 ticks wrap the 8-bit counter 31 times).
    let packets = garment_stream(1, 8_000, 9, 6);
    let (bytes, _) = concat_frames(&packets);
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for max_chunk in [1usize, 7, 64, 4096, bytes.len()] {
        let mut decoder = Decoder::new();
        let mut got = Vec::with_capacity(packets.len());
        let mut at = 0;
        while at < bytes.len() {
            let n = rng.gen_range(1..=max_chunk).min(bytes.len() - at);
            for item in decoder.feed(&bytes[at..at + n]) {
                got.push(item.expect("clean stream"));
            }
            at += n;
        }
        assert_eq!(got.len(), packets.len(), "chunks up to {max_chunk}");
        assert!(got == packets, "chunks up to {max_chunk}: packets differ");
        let s = decoder.stats();
        assert_eq!(s.frames_accepted, packets.len() as u64);
        assert_eq!(s.bytes_discarded, 0);
        assert_eq!(s.lost_packets(), 0);
        for id in 0..9 {
            assert_eq!(s.sensors[id].packets, 8_000);
            assert_eq!(s.sensors[id].announces, 1);
        }
    }
}

#[test]
fn sequence_gaps_are_counted_per_sensor() {
    let packets = garment_stream(3, 1_000, 3, 6);
    // Drop sensor 1's data packets with seq 10..=14 and sensor 2's with seq 200; 1,000 ticks
    // wrap the 8-bit counter three times, so the gap arithmetic must be modular.
    let kept: Vec<Packet> = packets
        .iter()
        .copied()
        .filter(|p| {
            let h = p.header();
            let data = !matches!(p, Packet::Announce(_));
            let dropped = (h.sensor.get() == 1 && (10..=14).contains(&h.seq))
                || (h.sensor.get() == 2 && h.seq == 200);
            !(data && dropped)
        })
        .collect();
    let (bytes, _) = concat_frames(&kept);
    let mut decoder = Decoder::new();
    assert_eq!(
        decoder.feed(&bytes).filter(|r| r.is_ok()).count(),
        kept.len()
    );
    let s = decoder.stats();
    assert_eq!(s.sensors[0].lost, 0);
    // seq 10..=14 recurs in every one of the ⌈1000/256⌉ = 4 wraps: 4 × 5 lost.
    assert_eq!(s.sensors[1].lost, 20);
    assert_eq!(s.sensors[2].lost, 4); // seq 200 at ticks 200, 456, 712, 968
}

/// One kind of damage at one byte offset of the clean stream.
#[derive(Clone, Copy, Debug)]
enum Damage {
    Flip(usize, u8),
    Insert(usize, u8),
    Delete(usize),
}

#[test]
fn corruption_drops_only_damaged_frames_and_resynchronises() {
    const FRAMES: usize = 100_000;
    let packets = garment_stream(4, FRAMES / 9 + 1, 9, 6)
        .into_iter()
        .take(FRAMES)
        .collect::<Vec<_>>();
    let (clean, spans) = concat_frames(&packets);
    let mut rng = ChaCha8Rng::seed_from_u64(5);

    // 3,000 damage events at distinct offsets, applied back to front so offsets stay valid.
    let mut offsets: Vec<usize> = (0..3_000).map(|_| rng.gen_range(0..clean.len())).collect();
    offsets.sort_unstable();
    offsets.dedup();
    let events: Vec<Damage> = offsets
        .iter()
        .map(|&at| match rng.gen_range(0..3) {
            0 => Damage::Flip(at, 1 << rng.gen_range(0..8)),
            1 => Damage::Insert(at, rng.gen()),
            _ => Damage::Delete(at),
        })
        .collect();
    let mut damaged = clean.clone();
    for e in events.iter().rev() {
        match *e {
            Damage::Flip(at, mask) => damaged[at] ^= mask,
            Damage::Insert(at, b) => damaged.insert(at, b),
            Damage::Delete(at) => {
                damaged.remove(at);
            }
        }
    }
    // A frame is touched when an event hits its bytes; damage to its delimiter can also merge
    // it with the next frame, so that one counts as touched too.
    let mut touched = vec![false; packets.len()];
    let mut ev = 0;
    for (i, span) in spans.iter().enumerate() {
        while ev < offsets.len() && offsets[ev] < span.end {
            if offsets[ev] >= span.start {
                touched[i] = true;
                if offsets[ev] == span.end - 1 && i + 1 < packets.len() {
                    touched[i + 1] = true;
                }
            }
            ev += 1;
        }
    }

    let mut decoder = Decoder::new();
    let mut got = Vec::new();
    for chunk in damaged.chunks(977) {
        got.extend(decoder.feed(chunk).flatten());
    }
    decoder.finish();

    // Only frames that were really sent, in order.
    let mut next = 0;
    let mut yielded_index = Vec::with_capacity(got.len());
    for p in &got {
        let found = packets[next..].iter().position(|q| q == p);
        let k = found.expect("decoder yielded a frame that was never sent") + next;
        yielded_index.push(k);
        next = k + 1;
    }
    // Back in step within one frame: every untouched frame came through.
    let untouched = touched.iter().filter(|t| !**t).count();
    let mut untouched_yielded = 0;
    for &k in &yielded_index {
        if !touched[k] {
            untouched_yielded += 1;
        }
    }
    assert_eq!(untouched_yielded, untouched, "an undamaged frame was lost");
    let s = *decoder.stats();
    assert_eq!(s.frames_accepted, got.len() as u64);
    assert!(s.frames_rejected() > 0);
    // Byte accounting adds up: every byte fed was accepted, discarded or idle fill.
    let accepted_bytes: usize = yielded_index.iter().map(|&k| spans[k].len()).sum();
    assert_eq!(
        s.bytes_received,
        s.bytes_discarded + s.idle_bytes + accepted_bytes as u64
    );
    assert_eq!(s.bytes_received, damaged.len() as u64);
    println!(
        "{} damage events over {FRAMES} frames: {} frames touched, {} accepted, {} rejected \
         ({} CRC, {} COBS, {} length, {} field, {} oversize), {} bytes discarded",
        events.len(),
        touched.iter().filter(|t| **t).count(),
        s.frames_accepted,
        s.frames_rejected(),
        s.crc_errors,
        s.cobs_errors,
        s.length_errors,
        s.field_errors,
        s.oversize_frames,
        s.bytes_discarded
    );
}

#[test]
fn oversize_garbage_is_skipped_to_the_next_delimiter() {
    let mut bytes = vec![0x55u8; 500];
    bytes.push(0);
    bytes.extend_from_slice(&encode_vec(&example_half()));
    for chunking in [1usize, 13, 1000] {
        let mut decoder = Decoder::new();
        let mut items = Vec::new();
        for c in bytes.chunks(chunking) {
            items.extend(decoder.feed(c));
        }
        assert_eq!(items.len(), 2, "chunking {chunking}");
        assert_eq!(
            items[0],
            Err(DecodeError {
                offset: 0,
                error: FrameError::Oversize { len: 500 }
            })
        );
        assert_eq!(items[1], Ok(example_half()));
        assert_eq!(decoder.stats().bytes_discarded, 501);
    }
}

#[test]
fn trailing_partial_frame_is_reported_at_finish() {
    let frame = encode_vec(&example_full());
    let mut decoder = Decoder::new();
    assert_eq!(decoder.feed(&frame[..10]).count(), 0);
    let err = decoder.finish().unwrap();
    assert_eq!(err.offset, 0);
    assert!(matches!(err.error, FrameError::Truncated { len: 10, .. }));
    assert_eq!(decoder.stats().bytes_discarded, 10);
}

/// Link budget for the thesis' garment: nine sensors at 60 Hz, compass 10 Hz, announce every
/// 10 s, on 115200 8N1 (11,520 B/s). Printed and checked; SPEC.md tables the same figures.
#[test]
fn link_budget() {
    const LINK: f64 = 11_520.0;
    let announce = encode_vec(&example_announce()).len();
    let per_sensor = |rate: f64, compass: f64, announce_period_s: f64| {
        (rate - compass) * HALF_FRAME_LEN as f64
            + compass * FULL_FRAME_LEN as f64
            + announce as f64 / announce_period_s
    };
    println!("kind      framed bytes");
    println!("half      {HALF_FRAME_LEN}");
    println!("full      {FULL_FRAME_LEN}");
    println!("announce  {announce} (max {MAX_FRAME_LEN})");
    let garment = 9.0 * per_sensor(60.0, 10.0, 10.0);
    let share = garment / LINK;
    println!(
        "nine sensors at 60 Hz, compass 10 Hz, announce every 10 s: {garment:.1} B/s = {:.2} % of \
         115200 8N1",
        share * 100.0
    );
    assert!(share <= 0.85, "link share {share}");
    assert!((share - 0.8456).abs() < 0.0005);
    let mut fits = Vec::new();
    for rate in [30.0, 60.0, 100.0] {
        let n = (LINK / per_sensor(rate, 10.0, 10.0)).floor() as usize;
        println!(
            "at {rate:>3} Hz: {n} sensors fit the link ({} addressable by the 4-bit id)",
            n.min(MAX_SENSORS)
        );
        fits.push(n);
    }
    assert_eq!(fits, vec![20, 10, 6]);
}
