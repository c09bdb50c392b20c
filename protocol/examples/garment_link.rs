//! Protocol demo: one minute of a nine-sensor garment (60 Hz, compass every 6th packet) encoded
//! into the bridge's byte stream, a burst of line noise injected, and the stream decoded in
//! serial-port-sized chunks. Prints what the Tier-2 side would see.
//!
//! `cargo run --release -p protocol --example garment_link [-- SECONDS]`

use protocol::*;

fn main() -> Result<(), String> {
    let seconds: usize = match std::env::args().nth(1) {
        None => 60,
        Some(s) => s
            .parse()
            .map_err(|e| format!("SECONDS must be a whole number, got {s:?}: {e}"))?,
    };
    let (rate, compass_every, sensors) = (60usize, 6usize, 9u8);
    let mut bytes = Vec::new();
    let mut buf = [0u8; MAX_FRAME_LEN];
    let mut sent = 0usize;
    let mut noise: u32 = 0x9E37_79B9;
    for s in 0..sensors {
        let announce = Packet::Announce(AnnouncePacket {
            header: header(s, 0),
            announce: Announce {
                protocol_version: PROTOCOL_VERSION,
                firmware: FirmwareVersion {
                    major: 0,
                    minor: 1,
                    patch: 0,
                },
                sample_rate_hz: rate as u16,
                compass_every: compass_every as u8,
                accel_range: AccelRange::G16,
                accel_full_resolution: true,
                gyro_mode: GyroMode::Amplified4xWith1xFallback,
                adc_reference_mv: 3300,
                vref_a: 381,
                vref_b: 382,
                announce_every: 600,
            },
        });
        bytes.extend_from_slice(encode(&announce, &mut buf).map_err(|e| e.to_string())?);
        sent += 1;
    }
    for tick in 0..seconds * rate {
        for s in 0..sensors {
            let t = tick as f32 / rate as f32;
            // A slow arm swing: gravity moves between x and z, gyro y swings about Vref.
            let swing = (t * 2.0 + f32::from(s)).sin();
            let accel = AccelCounts {
                x: (swing * 120.0) as i16,
                y: 3,
                z: (256.0 * (1.0 - 0.1 * swing * swing)) as i16,
            };
            let gyro = GyroCounts {
                a_x: 381,
                a_z: 380,
                b_y: (381.0 + 60.0 * (t * 2.0 + f32::from(s)).cos()) as u16,
                b_z: 382,
            };
            let header = header(s, tick as u8);
            let packet = if tick % compass_every == 0 {
                Packet::Full(FullPacket {
                    header,
                    accel,
                    gyro,
                    compass: CompassWords {
                        heading: 900,
                        pitch: (swing * 300.0) as i16,
                        roll: 0,
                    },
                    vref: VrefReading {
                        chip: if (tick / compass_every) % 2 == 0 {
                            GyroChip::A
                        } else {
                            GyroChip::B
                        },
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
            bytes.extend_from_slice(encode(&packet, &mut buf).map_err(|e| e.to_string())?);
            sent += 1;
        }
    }
    // Line noise: 20 bytes hit at pseudo-random places.
    for _ in 0..20 {
        noise ^= noise << 13;
        noise ^= noise >> 17;
        noise ^= noise << 5;
        let at = noise as usize % bytes.len();
        bytes[at] ^= 0x5A;
    }
    let mut decoder = Decoder::new();
    let mut first_error = None;
    let mut decoded = 0usize;
    for chunk in bytes.chunks(256) {
        for item in decoder.feed(chunk) {
            match item {
                Ok(_) => decoded += 1,
                Err(e) => {
                    first_error.get_or_insert(e);
                }
            }
        }
    }
    let s = decoder.stats();
    let link_share = bytes.len() as f64 / (seconds as f64 * 11_520.0);
    println!("{seconds} s of a {sensors}-sensor garment at {rate} Hz, compass every {compass_every}th packet");
    println!("  frames sent      {sent}");
    println!(
        "  bytes on wire    {} ({:.1} % of 115200 8N1)",
        bytes.len(),
        link_share * 100.0
    );
    println!("  frames decoded   {decoded}");
    println!(
        "  frames rejected  {} (CRC {}, COBS {}, other {}), {} bytes discarded",
        s.frames_rejected(),
        s.crc_errors,
        s.cobs_errors,
        s.frames_rejected() - s.crc_errors - s.cobs_errors,
        s.bytes_discarded
    );
    println!(
        "  packets lost     {} (from sequence gaps)",
        s.lost_packets()
    );
    if let Some(e) = first_error {
        println!("  first error      {e}");
    }
    Ok(())
}

fn header(sensor: u8, seq: u8) -> Header {
    Header {
        sensor: SensorId::from_nibble(sensor),
        compass_frame: CompassFrame::Level,
        faults: Faults::default(),
        saturation: Saturation::default(),
        seq,
    }
}
