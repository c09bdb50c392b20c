//! Property tests: any packet the types can hold (within the wire's ranges) survives
//! encode → decode unchanged, and the decoder gives the same answer for any chunking.

mod common;
use common::*;
use proptest::prelude::*;
use protocol::*;

fn header() -> impl Strategy<Value = Header> {
    (
        0u8..16,
        prop_oneof![
            Just(CompassFrame::Level),
            Just(CompassFrame::UprightSideways),
            Just(CompassFrame::UprightFront)
        ],
        any::<[bool; 8]>(),
        any::<u8>(),
    )
        .prop_map(|(id, frame, f, seq)| Header {
            sensor: SensorId::new(id).unwrap(),
            compass_frame: frame,
            faults: Faults {
                accel: f[0],
                gyro_a: f[1],
                gyro_b: f[2],
                compass: f[3],
            },
            saturation: Saturation {
                a_x: f[4],
                a_z: f[5],
                b_y: f[6],
                b_z: f[7],
            },
            seq,
        })
}

fn accel() -> impl Strategy<Value = AccelCounts> {
    (-4096i16..=4095, -4096i16..=4095, -4096i16..=4095).prop_map(|(x, y, z)| AccelCounts {
        x,
        y,
        z,
    })
}

fn gyro() -> impl Strategy<Value = GyroCounts> {
    (0u16..=1023, 0u16..=1023, 0u16..=1023, 0u16..=1023)
        .prop_map(|(a_x, a_z, b_y, b_z)| GyroCounts { a_x, a_z, b_y, b_z })
}

fn packet() -> impl Strategy<Value = Packet> {
    let half = (header(), accel(), gyro()).prop_map(|(header, accel, gyro)| {
        Packet::Half(HalfPacket {
            header,
            accel,
            gyro,
        })
    });
    let full = (
        header(),
        accel(),
        gyro(),
        (0u16..=3600, -900i16..=900, -1800i16..=1800),
        (any::<bool>(), 0u16..=1023),
    )
        .prop_map(
            |(header, accel, gyro, (heading, pitch, roll), (b, counts))| {
                Packet::Full(FullPacket {
                    header,
                    accel,
                    gyro,
                    compass: CompassWords {
                        heading,
                        pitch,
                        roll,
                    },
                    vref: VrefReading {
                        chip: if b { GyroChip::B } else { GyroChip::A },
                        counts,
                    },
                })
            },
        );
    let announce = (
        header(),
        any::<(u8, u8, u8)>(),
        any::<u16>(),
        any::<u8>(),
        0usize..4,
        any::<bool>(),
        0usize..3,
        any::<u16>(),
        (0u16..=1023, 0u16..=1023, any::<u16>()),
    )
        .prop_map(
            |(
                header,
                (major, minor, patch),
                rate,
                every,
                range,
                full_res,
                mode,
                mv,
                (va, vb, ann),
            )| {
                Packet::Announce(AnnouncePacket {
                    header,
                    announce: Announce {
                        protocol_version: PROTOCOL_VERSION,
                        firmware: FirmwareVersion {
                            major,
                            minor,
                            patch,
                        },
                        sample_rate_hz: rate,
                        compass_every: every,
                        accel_range: [
                            AccelRange::G2,
                            AccelRange::G4,
                            AccelRange::G8,
                            AccelRange::G16,
                        ][range],
                        accel_full_resolution: full_res,
                        gyro_mode: [
                            GyroMode::Amplified4xWith1xFallback,
                            GyroMode::Amplified4x,
                            GyroMode::Normal1x,
                        ][mode],
                        adc_reference_mv: mv,
                        vref_a: va,
                        vref_b: vb,
                        announce_every: ann,
                    },
                })
            },
        );
    prop_oneof![4 => half, 2 => full, 1 => announce]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn encode_then_decode_is_identity(p in packet()) {
        let mut buf = [0u8; MAX_FRAME_LEN];
        let frame = encode(&p, &mut buf).unwrap();
        prop_assert!(frame.len() <= MAX_FRAME_LEN);
        prop_assert_eq!(*frame.last().unwrap(), 0);
        prop_assert!(frame[..frame.len() - 1].iter().all(|&b| b != 0));
        prop_assert_eq!(decode_frame(frame), Ok(p));
    }

    #[test]
    fn any_chunking_gives_the_same_packets(
        packets in proptest::collection::vec(packet(), 1..60),
        cuts in proptest::collection::vec(1usize..40, 1..200),
    ) {
        let (bytes, _) = concat_frames(&packets);
        let mut decoder = Decoder::new();
        let mut got = Vec::new();
        let mut at = 0;
        let mut i = 0;
        while at < bytes.len() {
            let n = cuts[i % cuts.len()].min(bytes.len() - at);
            got.extend(decoder.feed(&bytes[at..at + n]));
            at += n;
            i += 1;
        }
        prop_assert_eq!(got, packets.into_iter().map(Ok).collect::<Vec<_>>());
        prop_assert_eq!(decoder.stats().frames_rejected(), 0);
        prop_assert_eq!(decoder.finish(), None);
    }

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        let mut decoder = Decoder::new();
        let n = decoder.feed(&bytes).count();
        let s = *decoder.stats();
        prop_assert_eq!(s.bytes_received, bytes.len() as u64);
        prop_assert!(n as u64 == s.frames_accepted + s.frames_rejected());
        let _ = decode_frame(&bytes);
    }
}
