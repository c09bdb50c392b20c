//! The current parts on a simulated board (issue 29): a `ChipSet::Lsm6dsoxMmc5983ma` board
//! answers at 0x6A and 0x30 and not at the thesis parts' addresses, and its readings are the
//! board's true specific force and field in the chips' units.

use embedded_hal::i2c::{ErrorKind, I2c, NoAcknowledgeSource};
use sim_bus::lpr530al::GyroChannel;
use sim_bus::math::Vec3;
use sim_bus::motions::StillPose;
use sim_bus::{ChipSet, Garment, GarmentConfig};

const MS: u64 = 1_000_000;

fn garment(ideal: bool) -> Garment<StillPose, 2> {
    let mut cfg = GarmentConfig::<2>::new(11);
    cfg.boards[1].chips = ChipSet::Lsm6dsoxMmc5983ma;
    if ideal {
        cfg = cfg.ideal();
    }
    Garment::new(StillPose::default(), cfg)
}

fn is_address_nack<E: embedded_hal::i2c::Error>(r: Result<(), E>) -> bool {
    matches!(
        r.map_err(|e| e.kind()),
        Err(ErrorKind::NoAcknowledge(NoAcknowledgeSource::Address))
    )
}

#[test]
fn each_board_answers_only_for_its_chip_set() {
    let g = garment(true);
    let mut thesis = g.node(0).unwrap().sensor_bus;
    let mut current = g.node(1).unwrap();
    let mut b = [0u8];
    assert!(is_address_nack(thesis.write_read(0x6A, &[0x0F], &mut b)));
    assert!(is_address_nack(thesis.write_read(0x30, &[0x2F], &mut b)));
    thesis.write_read(0x53, &[0x00], &mut b).unwrap();
    assert_eq!(b, [0xE5]);

    let bus = &mut current.sensor_bus;
    assert!(is_address_nack(bus.write_read(0x53, &[0x00], &mut b)));
    assert!(is_address_nack(bus.write(0x19, &[0x50])));
    assert!(current.gyro_adc.read(GyroChannel::AX4).is_err());
    bus.write_read(0x6A, &[0x0F], &mut b).unwrap();
    assert_eq!(b, [0x6C]);
    bus.write_read(0x30, &[0x2F], &mut b).unwrap();
    assert_eq!(b, [0x30]);
}

#[test]
fn readings_are_the_boards_true_gravity_and_field() {
    let g = garment(true);
    let h = g.node(1).unwrap();
    let mut bus = h.sensor_bus;
    bus.write(0x6A, &[0x10, 0x44, 0x4C]).unwrap(); // 104 Hz, ±16 g, ±2000 °/s
    bus.write(0x30, &[0x09, 0x20, 0x00, 0x0D]).unwrap(); // auto SET/RESET, 100 Hz
    h.clock.set_ns(50 * MS);
    let mut imu = [0u8; 12];
    bus.write_read(0x6A, &[0x22], &mut imu).unwrap();
    let mut mag = [0u8; 7];
    bus.write_read(0x30, &[0x00], &mut mag).unwrap();

    let w = |i: usize| i16::from_le_bytes([imu[2 * i], imu[2 * i + 1]]) as f64;
    let accel_g = Vec3::new(w(3), w(4), w(5)) * (0.488e-3);
    let gyro_dps = Vec3::new(w(0), w(1), w(2)) * 0.07;
    let m = |i: usize, s: u8| {
        let raw = ((mag[2 * i] as u32) << 10)
            | ((mag[2 * i + 1] as u32) << 2)
            | ((mag[6] >> s) & 3) as u32;
        (raw as f64 - 131_072.0) / 16_384.0 * 100.0 // µT
    };
    let field_ut = Vec3::new(m(0, 6), m(1, 4), m(2, 2));

    let truth = g.truth(1, 50 * MS).unwrap();
    let up = truth.rotation.tmul_vec(Vec3::Z); // gravity reaction, board axes
    let north_field = truth.rotation.tmul_vec(g.scene().env.earth());
    assert!((accel_g - up).norm() < 2e-3, "accel {accel_g:?} vs {up:?}");
    assert!(gyro_dps.norm() < 0.1, "still, yet {gyro_dps:?} °/s");
    assert!(
        (field_ut - north_field).norm() < 0.05,
        "field {field_ut:?} vs {north_field:?}"
    );
}

#[test]
fn drawn_parts_err_by_about_their_datasheet_figures() {
    let g = garment(false);
    let b = g.board(1).unwrap();
    let imu = b.imu.borrow().errors;
    assert!(imu.gyro_zero_rate_dps.iter().all(|z| z.abs() <= 3.0));
    assert!(imu.accel_offset_mg.iter().all(|o| o.abs() <= 60.0));
    assert!(imu.gyro_zero_rate_dps.iter().any(|&z| z != 0.0));
    let mag = b.mag.borrow().errors;
    assert_eq!(mag.noise_mg_rms_bw100, 0.4);
    // The thesis parts' draws are untouched by the new parts: board 0 matches a garment
    // without any current-part board.
    let plain = Garment::new(StillPose::default(), GarmentConfig::<2>::new(11));
    assert_eq!(
        plain.board(0).unwrap().adxl.borrow().errors,
        g.board(0).unwrap().adxl.borrow().errors
    );
    assert_eq!(
        plain.board(1).unwrap().adxl.borrow().errors,
        g.board(1).unwrap().adxl.borrow().errors
    );
}

#[test]
fn hostile_transactions_never_panic_and_a_reset_restores_the_parts() {
    use sim_bus::rng::Rng;
    let g = garment(false);
    let h = g.node(1).unwrap();
    let mut bus = h.sensor_bus;
    let mut r = Rng::new(29);
    for i in 0..20_000u64 {
        let address = if r.next_u64() % 2 == 0 { 0x6A } else { 0x30 };
        let len = (r.next_u64() % 20) as usize;
        let bytes: Vec<u8> = (0..len).map(|_| r.next_u64() as u8).collect();
        let mut buf = vec![0u8; (r.next_u64() % 40) as usize];
        let _ = match r.next_u64() % 3 {
            0 => bus.write(address, &bytes),
            1 => bus.read(address, &mut buf),
            _ => bus.write_read(address, &bytes, &mut buf),
        };
        h.clock.advance_ns(i % 7 * 100_000);
    }
    // Whatever was written, a software reset brings each part back to its power-up state.
    bus.write(0x6A, &[0x12, 0x01]).unwrap(); // CTRL3_C.SW_RESET
    bus.write(0x30, &[0x0A, 0x80]).unwrap(); // Internal Control 1.SW_RST
    let mut b = [0u8; 2];
    bus.write_read(0x6A, &[0x0F], &mut b).unwrap();
    assert_eq!(b[0], 0x6C);
    bus.write_read(0x6A, &[0x12], &mut b[..1]).unwrap();
    assert_eq!(b[0], 0x04);
    bus.write_read(0x30, &[0x2F], &mut b[..1]).unwrap();
    assert_eq!(b[0], 0x30);
    assert_eq!(g.board(1).unwrap().mag.borrow().control(), [0; 4]);
}
