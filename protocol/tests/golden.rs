//! Golden bytes: the wire format cannot drift unnoticed. SPEC.md works these through by hand.

mod common;
use common::*;
use protocol::*;

const HALF: [u8; 17] = [
    0x0E, 0x05, 0x08, 0x2A, 0xFF, 0xA0, 0x01, 0x02, 0x01, 0xF4, 0x2F, 0xAB, 0xDA, 0xFC, 0x02, 0x15,
    0x00,
];
const FULL: [u8; 23] = [
    0x06, 0x68, 0x20, 0xFF, 0x7F, 0xFC, 0x01, 0x01, 0x01, 0x0D, 0x7F, 0xF0, 0x02, 0xFB, 0xA0, 0xDF,
    0xF5, 0xC2, 0x2B, 0xE8, 0xA1, 0x7F, 0x00,
];
const ANNOUNCE: [u8; 24] = [
    0x02, 0x80, 0x01, 0x02, 0x01, 0x02, 0x01, 0x05, 0x3C, 0x06, 0x03, 0x01, 0x0B, 0xE4, 0x19, 0xFD,
    0x02, 0xFF, 0x02, 0xD8, 0x04, 0x0A, 0xA1, 0x00,
];

#[test]
fn half_packet_bytes() {
    let mut buf = [0u8; MAX_FRAME_LEN];
    assert_eq!(encode(&example_half(), &mut buf).unwrap(), &HALF);
    assert_eq!(decode_frame(&HALF), Ok(example_half()));
}

#[test]
fn full_packet_bytes() {
    let mut buf = [0u8; MAX_FRAME_LEN];
    assert_eq!(encode(&example_full(), &mut buf).unwrap(), &FULL);
    assert_eq!(decode_frame(&FULL), Ok(example_full()));
}

#[test]
fn announce_packet_bytes() {
    let mut buf = [0u8; MAX_FRAME_LEN];
    assert_eq!(encode(&example_announce(), &mut buf).unwrap(), &ANNOUNCE);
    assert_eq!(decode_frame(&ANNOUNCE), Ok(example_announce()));
}

#[test]
fn frame_lengths_match_the_constants() {
    assert_eq!(HALF.len(), HALF_FRAME_LEN);
    assert_eq!(FULL.len(), FULL_FRAME_LEN);
    assert_eq!(HALF_FRAME_LEN, 17);
    assert_eq!(FULL_FRAME_LEN, 23);
    // The largest announce (every varint at its widest) still fits MAX_FRAME_LEN.
    let Packet::Announce(mut a) = example_announce() else {
        unreachable!()
    };
    a.announce.sample_rate_hz = u16::MAX;
    a.announce.adc_reference_mv = u16::MAX;
    a.announce.vref_a = 1023;
    a.announce.vref_b = 1023;
    a.announce.announce_every = u16::MAX;
    a.announce.firmware = FirmwareVersion {
        major: 255,
        minor: 255,
        patch: 255,
    };
    let mut buf = [0u8; MAX_FRAME_LEN];
    let frame = encode(&Packet::Announce(a), &mut buf).unwrap();
    assert!(frame.len() <= MAX_FRAME_LEN);
    assert_eq!(decode_frame(frame), Ok(Packet::Announce(a)));
}

#[test]
fn encoder_refuses_what_the_wire_cannot_carry() {
    let mut buf = [0u8; MAX_FRAME_LEN];
    let Packet::Half(mut h) = example_half() else {
        unreachable!()
    };
    h.accel.y = 4096;
    assert_eq!(
        encode(&Packet::Half(h), &mut buf),
        Err(EncodeError::FieldOutOfRange {
            field: "accel.y",
            value: 4096
        })
    );
    let Packet::Full(mut f) = example_full() else {
        unreachable!()
    };
    f.compass.pitch = 901;
    assert!(matches!(
        encode(&Packet::Full(f), &mut buf),
        Err(EncodeError::FieldOutOfRange {
            field: "compass.pitch",
            ..
        })
    ));
    let mut small = [0u8; 10];
    assert_eq!(
        encode(&example_half(), &mut small),
        Err(EncodeError::BufferTooSmall {
            needed: 17,
            got: 10
        })
    );
}

#[test]
fn decoder_names_what_was_wrong() {
    // Flip one payload bit: CRC mismatch.
    let mut bad = HALF;
    bad[6] ^= 0x10;
    assert!(matches!(decode_frame(&bad), Err(FrameError::Crc { .. })));
    let msg = format!("{}", decode_frame(&bad).unwrap_err());
    assert!(msg.starts_with("frame CRC mismatch: expected "), "{msg}");

    // A future protocol version (kind 0b11, version byte 2) with a valid CRC.
    let raw = {
        let mut r = vec![0xC0, 0x02, 0x00];
        let crc = crc::crc16(&r);
        r.extend_from_slice(&crc.to_be_bytes());
        r
    };
    assert_eq!(
        parse_raw(&raw),
        Err(FrameError::UnknownVersion { version: 2 })
    );

    // A half packet cut short, CRC recomputed so only the length is wrong.
    let raw = {
        let mut r = vec![0x05, 0x00, 0x01, 0x11, 0x22];
        let crc = crc::crc16(&r);
        r.extend_from_slice(&crc.to_be_bytes());
        r
    };
    assert_eq!(
        parse_raw(&raw),
        Err(FrameError::Truncated {
            kind: Some(PacketKind::Half),
            len: 7,
            expected: 15
        })
    );

    // Compass frame bits 0b11 are not a frame.
    let raw = {
        let mut r = vec![0x35, 0x00, 0x01, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0];
        let crc = crc::crc16(&r);
        r.extend_from_slice(&crc.to_be_bytes());
        r
    };
    assert_eq!(
        parse_raw(&raw),
        Err(FrameError::InvalidField {
            field: "header.compass_frame"
        })
    );
}

/// Why the per-sample payloads are packed by hand: postcard's zigzag varints spend two bytes on
/// every 10- or 13-bit count. Measured on typical garment values (gravity on z, gyros near
/// Vref) and on full-scale values; printed and checked. SPEC.md tables these figures.
#[test]
fn hand_packing_beats_postcard_for_samples() {
    let typical = (
        AccelCounts {
            x: -12,
            y: 40,
            z: 256,
        },
        GyroCounts {
            a_x: 381,
            a_z: 379,
            b_y: 383,
            b_z: 380,
        },
    );
    let extreme = (
        AccelCounts {
            x: -4096,
            y: 4095,
            z: 0,
        },
        GyroCounts {
            a_x: 1023,
            a_z: 0,
            b_y: 1023,
            b_z: 512,
        },
    );
    let compass = (
        CompassWords {
            heading: 3334,
            pitch: -300,
            roll: 1750,
        },
        381u16,
    );
    let mut buf = [0u8; 64];
    let pc_half_typ = postcard::to_slice(&typical, &mut buf).unwrap().len();
    let pc_half_max = postcard::to_slice(&extreme, &mut buf).unwrap().len();
    let pc_full_typ = postcard::to_slice(&(typical, compass), &mut buf)
        .unwrap()
        .len()
        + 1;
    println!("payload       postcard (typical / full-scale)   hand-packed");
    println!(
        "half          {pc_half_typ} / {pc_half_max}                            {HALF_PAYLOAD_LEN}"
    );
    println!("full          {pc_full_typ} (+1 chip byte)                    {FULL_PAYLOAD_LEN}");
    assert_eq!((pc_half_typ, pc_half_max, pc_full_typ), (12, 12, 21));
    assert!(pc_half_typ > HALF_PAYLOAD_LEN);
    assert!(pc_full_typ > FULL_PAYLOAD_LEN);
    // With postcard payloads the garment would need 96 % of the link instead of 84 %.
    let framed = |payload: usize| HEADER_LEN + payload + CRC_LEN + 2;
    let share =
        9.0 * (50.0 * framed(pc_half_typ) as f64 + 10.0 * framed(pc_full_typ) as f64) / 11_520.0;
    println!(
        "garment link share with postcard payloads: {:.1} %",
        share * 100.0
    );
    assert!(share > 0.95);
}

#[test]
fn announce_with_appended_fields_is_accepted() {
    // SPEC.md: the announce may grow at its end within a version.
    let mut buf = [0u8; MAX_FRAME_LEN];
    let frame = encode(&example_announce(), &mut buf).unwrap();
    let mut raw = [0u8; MAX_FRAME_LEN];
    let n = cobs::decode(&frame[..frame.len() - 1], &mut raw).unwrap();
    let mut longer = raw[..n - CRC_LEN].to_vec();
    longer.push(0x07);
    let crc = crc::crc16(&longer);
    longer.extend_from_slice(&crc.to_be_bytes());
    assert_eq!(parse_raw(&longer), Ok(example_announce()));
}
