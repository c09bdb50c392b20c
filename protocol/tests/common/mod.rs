//! Shared fixtures for the protocol tests: example packets and a seeded random stream.
#![allow(dead_code)]

use protocol::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub fn header(sensor: u8, seq: u8) -> Header {
    Header {
        sensor: SensorId::new(sensor).unwrap(),
        compass_frame: CompassFrame::Level,
        faults: Faults::default(),
        saturation: Saturation::default(),
        seq,
    }
}

pub fn example_half() -> Packet {
    Packet::Half(HalfPacket {
        header: Header {
            saturation: Saturation {
                a_x: true,
                ..Saturation::default()
            },
            ..header(5, 0x2A)
        },
        accel: AccelCounts {
            x: -12,
            y: 4,
            z: 256,
        },
        gyro: GyroCounts {
            a_x: 1000,
            a_z: 381,
            b_y: 379,
            b_z: 382,
        },
    })
}

pub fn example_full() -> Packet {
    Packet::Full(FullPacket {
        header: Header {
            compass_frame: CompassFrame::UprightFront,
            faults: Faults {
                gyro_b: true,
                ..Faults::default()
            },
            ..header(8, 0xFF)
        },
        accel: AccelCounts {
            x: 4095,
            y: -4096,
            z: 0,
        },
        gyro: GyroCounts {
            a_x: 0,
            a_z: 1023,
            b_y: 512,
            b_z: 381,
        },
        compass: CompassWords {
            heading: 3334,
            pitch: -3,
            roll: 1800,
        },
        vref: VrefReading {
            chip: GyroChip::B,
            counts: 381,
        },
    })
}

pub fn example_announce() -> Packet {
    Packet::Announce(AnnouncePacket {
        header: header(0, 0),
        announce: Announce {
            protocol_version: PROTOCOL_VERSION,
            firmware: FirmwareVersion {
                major: 0,
                minor: 1,
                patch: 0,
            },
            sample_rate_hz: 60,
            compass_every: 6,
            accel_range: AccelRange::G16,
            accel_full_resolution: true,
            gyro_mode: GyroMode::Amplified4xWith1xFallback,
            adc_reference_mv: 3300,
            vref_a: 381,
            vref_b: 383,
            announce_every: 600,
        },
    })
}

pub fn encode_vec(p: &Packet) -> Vec<u8> {
    let mut buf = [0u8; MAX_FRAME_LEN];
    encode(p, &mut buf).unwrap().to_vec()
}

/// A garment-like stream: `sensors` boards ticking in turn, every `compass_every`-th packet
/// full, an announce from each at the start, random counts.
pub fn garment_stream(seed: u64, ticks: usize, sensors: u8, compass_every: usize) -> Vec<Packet> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut packets = Vec::with_capacity(ticks * sensors as usize + sensors as usize);
    for s in 0..sensors {
        if let Packet::Announce(mut a) = example_announce() {
            a.header.sensor = SensorId::new(s).unwrap();
            packets.push(Packet::Announce(a));
        }
    }
    for tick in 0..ticks {
        for s in 0..sensors {
            let header = Header {
                sensor: SensorId::new(s).unwrap(),
                compass_frame: [
                    CompassFrame::Level,
                    CompassFrame::UprightFront,
                    CompassFrame::UprightSideways,
                ][rng.gen_range(0..3)],
                faults: Faults {
                    compass: rng.gen_bool(0.05),
                    ..Faults::default()
                },
                saturation: Saturation {
                    b_z: rng.gen_bool(0.05),
                    ..Saturation::default()
                },
                seq: tick as u8,
            };
            let accel = AccelCounts {
                x: rng.gen_range(-4096..=4095),
                y: rng.gen_range(-4096..=4095),
                z: rng.gen_range(-4096..=4095),
            };
            let gyro = GyroCounts {
                a_x: rng.gen_range(0..=1023),
                a_z: rng.gen_range(0..=1023),
                b_y: rng.gen_range(0..=1023),
                b_z: rng.gen_range(0..=1023),
            };
            packets.push(if tick % compass_every == 0 {
                Packet::Full(FullPacket {
                    header,
                    accel,
                    gyro,
                    compass: CompassWords {
                        heading: rng.gen_range(0..=3600),
                        pitch: rng.gen_range(-900..=900),
                        roll: rng.gen_range(-1800..=1800),
                    },
                    vref: VrefReading {
                        chip: if tick / compass_every % 2 == 0 {
                            GyroChip::A
                        } else {
                            GyroChip::B
                        },
                        counts: rng.gen_range(0..=1023),
                    },
                })
            } else {
                Packet::Half(HalfPacket {
                    header,
                    accel,
                    gyro,
                })
            });
        }
    }
    packets
}

pub fn concat_frames(packets: &[Packet]) -> (Vec<u8>, Vec<std::ops::Range<usize>>) {
    let mut bytes = Vec::new();
    let mut spans = Vec::with_capacity(packets.len());
    for p in packets {
        let start = bytes.len();
        bytes.extend_from_slice(&encode_vec(p));
        spans.push(start..bytes.len());
    }
    (bytes, spans)
}
