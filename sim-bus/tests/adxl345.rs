//! ADXL345 model: register semantics, timing, rate limits, faults, hostile transactions.

use embedded_hal::i2c::{Error as _, ErrorKind, I2c, NoAcknowledgeSource};
use sim_bus::adxl345::{reg, Adxl345, Adxl345Errors, ADDRESS, DEVICE_ID};
use sim_bus::fault::FaultKnobs;
use sim_bus::math::Vec3;
use sim_bus::motions::BikeWheelRig;
use sim_bus::truth::{BoardInputs, STANDARD_GRAVITY};
use sim_bus::{Garment, GarmentConfig};

const MS: u64 = 1_000_000;

fn face_up() -> BoardInputs {
    BoardInputs {
        specific_force: Vec3::new(0.0, 0.0, STANDARD_GRAVITY),
        ..BoardInputs::default()
    }
}

fn ideal() -> Adxl345 {
    Adxl345::new(ADDRESS, Adxl345Errors::ideal(), FaultKnobs::default(), 1)
}

fn data(dev: &mut Adxl345, now: u64, inputs: BoardInputs) -> [i16; 3] {
    let mut f = |_t: u64| inputs;
    dev.write(now, &[reg::DATAX0], &mut f);
    let mut b = [0u8; 6];
    dev.read(now, &mut b, &mut f);
    [
        i16::from_le_bytes([b[0], b[1]]),
        i16::from_le_bytes([b[2], b[3]]),
        i16::from_le_bytes([b[4], b[5]]),
    ]
}

fn set(dev: &mut Adxl345, now: u64, r: u8, v: u8) {
    dev.write(now, &[r, v], &mut |_| face_up());
}

#[test]
fn devid_and_reset_values() {
    let mut d = ideal();
    let mut b = [0u8; 1];
    d.write(0, &[reg::DEVID], &mut |_| face_up());
    d.read(0, &mut b, &mut |_| face_up());
    assert_eq!(b[0], DEVICE_ID);
    // DEVID is read only; reserved registers read 0 and ignore writes.
    set(&mut d, 0, reg::DEVID, 0x12);
    set(&mut d, 0, 0x05, 0x77);
    let mut b = [0xAAu8; 2];
    d.write(0, &[0x05], &mut |_| face_up());
    d.read(0, &mut b, &mut |_| face_up());
    assert_eq!(b, [0, 0]);
    assert_eq!(d.registers()[reg::DEVID as usize], DEVICE_ID);
    assert_eq!(d.registers()[reg::BW_RATE as usize], 0x0A);
    assert_eq!(d.output_rate_hz(), 100.0);
}

#[test]
fn no_data_before_measure_then_first_sample_after_one_period() {
    let mut d = ideal();
    assert_eq!(data(&mut d, 50 * MS, face_up()), [0, 0, 0]);
    set(&mut d, 100 * MS, reg::DATA_FORMAT, 0x08); // full resolution, ±2 g
    set(&mut d, 100 * MS, reg::POWER_CTL, 0x08);
    assert!(d.measuring());
    // 100 Hz: the first sample is 10 ms after Measure.
    assert_eq!(data(&mut d, 109 * MS, face_up()), [0, 0, 0]);
    let z = data(&mut d, 110 * MS, face_up())[2];
    assert_eq!(z, (1000.0f64 / 3.9).round() as i16);
    // Standby again: sampling stops, registers keep the last sample.
    set(&mut d, 111 * MS, reg::POWER_CTL, 0x00);
    let tilted = BoardInputs {
        specific_force: Vec3::new(STANDARD_GRAVITY, 0.0, 0.0),
        ..face_up()
    };
    assert_eq!(data(&mut d, 200 * MS, tilted)[2], z);
}

#[test]
fn samples_update_only_at_the_output_rate() {
    for (code, hz) in [(0x0Au8, 100u64), (0x08, 25), (0x0B, 200), (0x06, 6)] {
        let mut d = Adxl345::new(
            ADDRESS,
            Adxl345Errors {
                noise_lsb_rms_100hz: [3.0; 3],
                ..Adxl345Errors::ideal()
            },
            FaultKnobs::default(),
            9,
        );
        set(&mut d, 0, reg::BW_RATE, code);
        set(&mut d, 0, reg::POWER_CTL, 0x08);
        // Read every 0.5 ms for 2 s and count changes of the z word.
        let mut changes = 0;
        let mut last = data(&mut d, 0, face_up());
        for i in 1..=4000u64 {
            let v = data(&mut d, i * MS / 2, face_up());
            if v != last {
                changes += 1;
            }
            last = v;
        }
        let rate = d.output_rate_hz();
        let expected = (2.0 * rate) as i64;
        assert!(
            (changes as i64 - expected).abs() <= expected / 5 + 1,
            "code {code:#x} ({hz} Hz): {changes} changes, expected about {expected}"
        );
    }
}

#[test]
fn ranges_resolution_and_justification() {
    let g2 = BoardInputs {
        specific_force: Vec3::new(0.0, 0.0, 2.0 * STANDARD_GRAVITY),
        ..face_up()
    };
    let cases = [
        // (DATA_FORMAT, expected z at 1 g, at 2 g)
        (0x00u8, 256i16, 511i16), // ±2 g 10-bit: saturates at +511
        (0x01, 128, 256),         // ±4 g 10-bit: 7.8 mg/LSB
        (0x03, 32, 64),           // ±16 g 10-bit: 31.2 mg/LSB
        (0x0B, 256, 513),         // ±16 g full resolution: 3.9 mg/LSB
        (0x08, 256, 511),         // ±2 g full res is 10 bits: saturates
    ];
    for (fmt, one, two) in cases {
        let mut d = ideal();
        set(&mut d, 0, reg::DATA_FORMAT, fmt);
        set(&mut d, 0, reg::POWER_CTL, 0x08);
        assert_eq!(data(&mut d, 10 * MS, face_up())[2], one, "fmt {fmt:#x} 1 g");
        assert_eq!(data(&mut d, 20 * MS, g2)[2], two, "fmt {fmt:#x} 2 g");
    }
    // Left-justified, ±2 g 10-bit: the 10-bit value shifted up by 6.
    let mut d = ideal();
    set(&mut d, 0, reg::DATA_FORMAT, 0x04);
    set(&mut d, 0, reg::POWER_CTL, 0x08);
    assert_eq!(data(&mut d, 10 * MS, face_up())[2], 256 << 6);
    // Negative values are two's complement.
    let down = BoardInputs {
        specific_force: Vec3::new(-STANDARD_GRAVITY, 0.0, 0.0),
        ..face_up()
    };
    let mut d = ideal();
    set(&mut d, 0, reg::DATA_FORMAT, 0x0B);
    set(&mut d, 0, reg::POWER_CTL, 0x08);
    assert_eq!(data(&mut d, 10 * MS, down)[0], -256);
}

#[test]
fn offset_registers_add_15_6_mg_per_lsb() {
    let mut d = ideal();
    // Auto-increment on write: OFSX, OFSY, OFSZ in one transaction.
    d.write(0, &[reg::OFSX, 0x00, 0xFC, 0x04], &mut |_| face_up());
    set(&mut d, 0, reg::DATA_FORMAT, 0x0B);
    set(&mut d, 0, reg::POWER_CTL, 0x08);
    let v = data(&mut d, 10 * MS, face_up());
    assert_eq!(v[1], (-4.0f64 * 15.6 / 3.9).round() as i16);
    assert_eq!(v[2], ((1000.0 + 4.0 * 15.6) / 3.9f64).round() as i16);
    // Auto-increment on read: BW_RATE, POWER_CTL, INT_ENABLE.
    let mut b = [0u8; 3];
    d.write(0, &[reg::BW_RATE], &mut |_| face_up());
    d.read(0, &mut b, &mut |_| face_up());
    assert_eq!(b, [0x0A, 0x08, 0x00]);
}

#[test]
fn data_ready_and_overrun_flags() {
    let mut d = ideal();
    set(&mut d, 0, reg::POWER_CTL, 0x08);
    let src = |d: &mut Adxl345, now| {
        let mut b = [0u8];
        d.write(now, &[reg::INT_SOURCE], &mut |_| face_up());
        d.read(now, &mut b, &mut |_| face_up());
        b[0]
    };
    assert_eq!(src(&mut d, 5 * MS) & 0x80, 0);
    assert_eq!(src(&mut d, 10 * MS) & 0x81, 0x80);
    data(&mut d, 10 * MS, face_up());
    assert_eq!(src(&mut d, 15 * MS) & 0x80, 0);
    // Two samples pass unread: overrun.
    assert_eq!(src(&mut d, 35 * MS) & 0x81, 0x81);
}

#[test]
fn error_model_is_seeded_and_bounded() {
    let spec = sim_bus::adxl345::Adxl345ErrorSpec::default();
    let mut r = sim_bus::rng::Rng::new(5);
    for _ in 0..200 {
        let e = Adxl345Errors::draw(&spec, &mut r);
        for i in 0..3 {
            assert!((3.5..=4.3).contains(&e.sensitivity_mg_per_lsb[i]));
        }
        assert!(e.offset_mg[0].abs() <= 150.0 && e.offset_mg[2].abs() <= 250.0);
    }
    let a = Adxl345Errors::draw(&spec, &mut sim_bus::rng::Rng::new(1));
    let b = Adxl345Errors::draw(&spec, &mut sim_bus::rng::Rng::new(1));
    let c = Adxl345Errors::draw(&spec, &mut sim_bus::rng::Rng::new(2));
    assert_eq!(a, b);
    assert_ne!(a, c);
}

#[test]
fn noise_is_about_one_lsb_rms_at_100_hz() {
    let mut d = Adxl345::new(
        ADDRESS,
        Adxl345Errors {
            noise_lsb_rms_100hz: [1.0; 3],
            ..Adxl345Errors::ideal()
        },
        FaultKnobs::default(),
        3,
    );
    set(&mut d, 0, reg::DATA_FORMAT, 0x0B);
    set(&mut d, 0, reg::POWER_CTL, 0x08);
    let n = 2000;
    let (mut s, mut s2) = (0.0, 0.0);
    for k in 1..=n {
        let z = data(&mut d, k * 10 * MS, face_up())[2] as f64;
        s += z;
        s2 += z * z;
    }
    let mean = s / n as f64;
    let sd = (s2 / n as f64 - mean * mean).sqrt();
    assert!((mean - 256.4).abs() < 0.2, "mean {mean}");
    assert!((0.9..1.2).contains(&sd), "sd {sd}"); // 1 LSB noise + rounding
}

#[test]
fn through_the_sensor_bus_with_timing_and_faults() {
    let mut cfg = GarmentConfig::<1>::new(3).ideal();
    cfg.boards[0].faults.accel.nack_after = Some(4);
    let g = Garment::new(BikeWheelRig::default(), cfg);
    let h = g.node(0).unwrap();
    let mut bus = h.sensor_bus;
    let mut id = [0u8];
    let t0 = h.clock.now_ns();
    bus.write_read(ADDRESS, &[reg::DEVID], &mut id).unwrap();
    assert_eq!(id[0], DEVICE_ID);
    // START + (addr + 1 byte) + rSTART + (addr + 1 byte) + STOP = 2 + 18 + 1 + 18 = 39 bits at 400 kHz.
    assert_eq!(h.clock.now_ns() - t0, 39 * 2_500);
    bus.write(ADDRESS, &[reg::POWER_CTL, 0x08]).unwrap();
    h.clock.advance_ns(20 * MS);
    let mut b = [0u8; 6];
    bus.write_read(ADDRESS, &[reg::DATAX0], &mut b).unwrap();
    assert_ne!(b, [0u8; 6]);
    // Transactions 1–4 answered; the 5th finds the part dead.
    bus.write_read(ADDRESS, &[reg::DATAX0], &mut b).unwrap();
    let e = bus.write_read(ADDRESS, &[reg::DATAX0], &mut b).unwrap_err();
    assert_eq!(
        e.kind(),
        ErrorKind::NoAcknowledge(NoAcknowledgeSource::Address)
    );
    // Nobody at 0x10.
    assert_eq!(
        bus.write(0x10, &[0]).unwrap_err().kind(),
        ErrorKind::NoAcknowledge(NoAcknowledgeSource::Address)
    );
}

#[test]
fn absent_stuck_and_corrupt() {
    let mut cfg = GarmentConfig::<1>::new(3);
    cfg.boards[0].faults.accel.absent = true;
    let g = Garment::new(BikeWheelRig::default(), cfg);
    let mut bus = g.node(0).unwrap().sensor_bus;
    assert!(bus.write(ADDRESS, &[reg::POWER_CTL, 0x08]).is_err());

    let mut d = Adxl345::new(
        ADDRESS,
        Adxl345Errors {
            noise_lsb_rms_100hz: [2.0; 3],
            ..Adxl345Errors::ideal()
        },
        FaultKnobs::default(),
        4,
    );
    set(&mut d, 0, reg::POWER_CTL, 0x08);
    let before = data(&mut d, 10 * MS, face_up());
    d.faults.knobs.stuck_output = true;
    for k in 2..50 {
        assert_eq!(data(&mut d, k * 10 * MS, face_up()), before);
    }
    d.faults.knobs.stuck_output = false;
    d.faults.knobs.corrupt_byte_rate = 1.0;
    let mut b = [0u8; 1];
    d.write(0, &[reg::DEVID], &mut |_| face_up());
    d.read(0, &mut b, &mut |_| face_up());
    assert_ne!(b[0], DEVICE_ID);
    assert_eq!((b[0] ^ DEVICE_ID).count_ones(), 1);
}

#[test]
fn hostile_transactions_never_panic() {
    let mut d = ideal();
    let mut r = sim_bus::rng::Rng::new(77);
    let mut f = |_t: u64| face_up();
    for i in 0..5000u64 {
        let len = (r.next_u64() % 80) as usize;
        let mut buf = [0u8; 80];
        for b in buf.iter_mut().take(len) {
            *b = r.next_u64() as u8;
        }
        if r.next_u64() % 2 == 0 {
            d.write(i * 100_000, &buf[..len], &mut f);
        } else {
            d.read(i * 100_000, &mut buf[..len], &mut f);
        }
    }
}
