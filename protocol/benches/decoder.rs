//! Decoder throughput on a 1M-frame garment stream (nine sensors, 60 Hz, compass every 6th
#![allow(missing_docs)] // criterion_group! generates undocumented items
//! packet), fed in 4 KiB chunks as a serial reader would. Target: ≥ 200 MB/s on one core.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use protocol::*;

fn stream(frames: usize) -> Vec<u8> {
    let mut bytes = Vec::with_capacity(frames * 18);
    let mut buf = [0u8; MAX_FRAME_LEN];
    let mut x: u32 = 0x1234_5678;
    let mut rand = move || {
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        x
    };
    for i in 0..frames {
        let tick = i / 9;
        let header = Header {
            sensor: SensorId::new((i % 9) as u8).unwrap(),
            compass_frame: CompassFrame::Level,
            faults: Faults::default(),
            saturation: Saturation::default(),
            seq: tick as u8,
        };
        let accel = AccelCounts {
            x: (rand() % 600) as i16 - 300,
            y: (rand() % 600) as i16 - 300,
            z: 256 + (rand() % 40) as i16,
        };
        let gyro = GyroCounts {
            a_x: 380 + (rand() % 50) as u16,
            a_z: 380 + (rand() % 50) as u16,
            b_y: 380 + (rand() % 50) as u16,
            b_z: 380 + (rand() % 50) as u16,
        };
        let packet = if tick % 6 == 0 {
            Packet::Full(FullPacket {
                header,
                accel,
                gyro,
                compass: CompassWords {
                    heading: (rand() % 3600) as u16,
                    pitch: (rand() % 1800) as i16 - 900,
                    roll: (rand() % 3600) as i16 - 1800,
                },
                vref: VrefReading {
                    chip: GyroChip::A,
                    counts: 381,
                },
            })
        } else {
            Packet::Half(HalfPacket {
                header,
                accel,
                gyro,
            })
        };
        bytes.extend_from_slice(encode(&packet, &mut buf).unwrap());
    }
    bytes
}

/// Decode the whole stream in 4 KiB chunks, as a serial reader would hand it over.
fn decode_all(d: &mut Decoder, bytes: &[u8]) -> usize {
    let mut n = 0usize;
    for chunk in bytes.chunks(4096) {
        n += d.feed(chunk).filter(|r| r.is_ok()).count();
    }
    n
}

fn decoder(c: &mut Criterion) {
    const FRAMES: usize = 1_000_000;
    let bytes = stream(FRAMES);
    assert_eq!(decode_all(&mut Decoder::new(), &bytes), FRAMES);
    let mut group = c.benchmark_group("decoder");
    group.sample_size(20);
    // The same run reported twice: as MB/s and as frames/s.
    for (name, throughput) in [
        (
            "1M frames, 4 KiB chunks (bytes)",
            Throughput::Bytes(bytes.len() as u64),
        ),
        (
            "1M frames, 4 KiB chunks (frames)",
            Throughput::Elements(FRAMES as u64),
        ),
    ] {
        group.throughput(throughput);
        group.bench_function(name, |b| {
            b.iter_batched_ref(
                Decoder::new,
                |d| decode_all(d, &bytes),
                BatchSize::LargeInput,
            )
        });
    }
    group.finish();
}

criterion_group!(benches, decoder);
criterion_main!(benches);
