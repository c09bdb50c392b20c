//! HMC6343 model: command protocol, response timing, update rate, modes, EEPROM, calibration,
//! and tilt compensation against truth — still, and under linear acceleration.

use embedded_hal::i2c::I2c;
use sim_bus::fault::FaultKnobs;
use sim_bus::hmc6343::{
    cmd, ee, timing, Hmc6343, Hmc6343ErrorSpec, Hmc6343Errors, Hmc6343Mode, ADDRESS,
};
use sim_bus::math::{Hpr, Mat3, Vec3};
use sim_bus::motions::OverTheTop;
use sim_bus::rng::Rng;
use sim_bus::truth::{BoardInputs, MagneticEnvironment, STANDARD_GRAVITY};
use sim_bus::{Garment, GarmentConfig};

const MS: u64 = 1_000_000;

/// Still board at attitude (h, p, r) degrees, plus an extra kinematic acceleration (ENU).
fn inputs(h: f64, p: f64, r: f64, accel: Vec3) -> BoardInputs {
    let rot = Mat3::from_hpr(h.to_radians(), p.to_radians(), r.to_radians());
    let env = MagneticEnvironment::default();
    BoardInputs {
        specific_force: rot.tmul_vec(accel + Vec3::new(0.0, 0.0, STANDARD_GRAVITY)),
        angular_rate: Vec3::ZERO,
        field: rot.tmul_vec(env.earth()),
    }
}

fn post(dev: &mut Hmc6343, now: u64, c: u8, x: BoardInputs) -> [i16; 3] {
    dev.write(now, &[c], &mut |_| x).unwrap();
    let mut b = [0u8; 6];
    dev.read(now + timing::COMMAND_NS, &mut b).unwrap();
    [
        i16::from_be_bytes([b[0], b[1]]),
        i16::from_be_bytes([b[2], b[3]]),
        i16::from_be_bytes([b[4], b[5]]),
    ]
}

fn ideal() -> Hmc6343 {
    Hmc6343::new(Hmc6343Errors::ideal(), FaultKnobs::default(), 1, 0)
}

fn wrap180(d: f64) -> f64 {
    (d + 540.0).rem_euclid(360.0) - 180.0
}

#[test]
fn eeprom_presence_check_and_timing() {
    let mut d = ideal();
    let x = inputs(0.0, 0.0, 0.0, Vec3::ZERO);
    d.write(0, &[cmd::EEPROM_READ, ee::SLAVE_ADDRESS], &mut |_| x)
        .unwrap();
    let mut b = [0u8; 1];
    // Too early: the part is reading its EEPROM and does not acknowledge.
    assert!(d.read(9 * MS, &mut b).is_err());
    d.read(10 * MS, &mut b).unwrap();
    assert_eq!(b[0], 0x32);
    // Nothing pending any more: NACK.
    assert!(d.read(11 * MS, &mut b).is_err());
    // Write OP mode 2, busy 10 ms; it takes effect at reset only.
    d.write(
        20 * MS,
        &[cmd::EEPROM_WRITE, ee::OP_MODE2, 0x02],
        &mut |_| x,
    )
    .unwrap();
    assert!(d.write(25 * MS, &[cmd::POST_HEADING], &mut |_| x).is_err());
    assert_eq!(d.rate_hz(), 5);
    d.write(30 * MS, &[cmd::RESET], &mut |_| x).unwrap();
    assert!(
        d.write(529 * MS, &[cmd::POST_HEADING], &mut |_| x).is_err(),
        "reset takes 500 ms"
    );
    d.write(530 * MS, &[cmd::POST_HEADING], &mut |_| x).unwrap();
    assert_eq!(d.rate_hz(), 10);
    assert_eq!(d.eeprom()[ee::OP_MODE2 as usize], 0x02);
    // EEPROM addresses past the end read 0; missing argument bytes are ignored.
    d.write(600 * MS, &[cmd::EEPROM_READ, 0xF0], &mut |_| x)
        .unwrap();
    d.read(610 * MS, &mut b).unwrap();
    assert_eq!(b[0], 0);
    d.write(620 * MS, &[cmd::EEPROM_READ], &mut |_| x).unwrap();
    assert!(d.read(630 * MS, &mut b).is_err());
    d.write(630 * MS, &[0x00], &mut |_| x).unwrap(); // unknown command: ACKed, ignored
}

#[test]
fn post_response_needs_one_millisecond() {
    let mut d = ideal();
    let x = inputs(123.4, 10.0, -20.0, Vec3::ZERO);
    d.write(100 * MS, &[cmd::POST_HEADING], &mut |_| x).unwrap();
    let mut b = [0u8; 8];
    assert!(d.read(100 * MS + 999_999, &mut b).is_err());
    d.read(101 * MS, &mut b).unwrap();
    let h = u16::from_be_bytes([b[0], b[1]]);
    let p = i16::from_be_bytes([b[2], b[3]]);
    let r = i16::from_be_bytes([b[4], b[5]]);
    assert_eq!((h, p, r), (1234, 100, -200));
    assert_eq!(&b[6..], &[0, 0], "bytes past the response read 0");
}

#[test]
fn update_rate_limits_new_results() {
    for (code, hz) in [(0u8, 1u64), (1, 5), (2, 10)] {
        let mut d = Hmc6343::new(
            Hmc6343Errors {
                mag_noise_sd_ut: 1.0,
                ..Hmc6343Errors::ideal()
            },
            FaultKnobs::default(),
            2,
            0,
        );
        let x = inputs(200.0, 0.0, 0.0, Vec3::ZERO);
        d.write(0, &[cmd::EEPROM_WRITE, ee::OP_MODE2, code], &mut |_| x)
            .unwrap();
        d.write(10 * MS, &[cmd::RESET], &mut |_| x).unwrap();
        let start = 510 * MS;
        // Post every 20 ms for 4 s: a new heading only at each update.
        let mut changes = 0;
        let mut last = post(&mut d, start, cmd::POST_HEADING, x);
        for i in 1..200u64 {
            let w = post(&mut d, start + i * 20 * MS, cmd::POST_HEADING, x);
            if w != last {
                changes += 1;
            }
            last = w;
        }
        let expected = 4 * hz as i64;
        assert!(
            (changes as i64 - expected).abs() <= 1 + expected / 10,
            "{hz} Hz: {changes} changes"
        );
    }
}

#[test]
fn accel_mag_tilt_and_op_mode_posts() {
    let mut d = ideal();
    let x = inputs(0.0, 0.0, 0.0, Vec3::ZERO);
    let a = post(&mut d, 0, cmd::POST_ACCEL, x);
    assert_eq!(a, [0, 0, 1000]);
    let m = post(&mut d, 10 * MS, cmd::POST_MAG, x);
    let inc = 65f64.to_radians();
    // Facing north and level: the horizontal field is along the board's x (forward).
    assert_eq!(
        m,
        [
            (500.0 * inc.cos()).round() as i16,
            0,
            (-500.0 * inc.sin()).round() as i16
        ]
    );
    let tilt = post(
        &mut d,
        20 * MS,
        cmd::POST_TILT,
        inputs(0.0, 30.0, 0.0, Vec3::ZERO),
    );
    // Same measurement instant (the board was level at the last update): pitch 0, 25.0 °C.
    assert_eq!(tilt, [0, 0, 250]);
    d.write(30 * MS, &[cmd::POST_OP_MODE1], &mut |_| x).unwrap();
    let mut b = [0u8; 1];
    d.read(31 * MS, &mut b).unwrap();
    assert_eq!(b[0], 0x11, "level + run");
}

#[test]
fn orientation_frames_and_gimbal_lock() {
    // Arm hanging straight down, face towards north (frames.md's example).
    let hang = inputs(0.0, -90.0, 0.0, Vec3::ZERO);
    let mut d = ideal();
    let level = post(&mut d, 0, cmd::POST_HEADING, hang);
    assert_eq!(level[1], -900);
    d.write(10 * MS, &[cmd::UPRIGHT_FRONT], &mut |_| hang)
        .unwrap();
    assert_eq!(d.frame(), protocol::CompassFrame::UprightFront);
    let front = post(&mut d, 11 * MS, cmd::POST_HEADING, hang);
    assert!(
        front[1].abs() <= 1 && front[2].abs() <= 1,
        "virtual board level: {front:?}"
    );
    assert!(front[0] <= 1 || front[0] >= 3599, "facing north: {front:?}");
    // Near +90° pitch in the level frame heading and roll are ill-conditioned (thesis Table
    // 5.1's 90° rows): the part's own accelerometer noise scatters them by tens of degrees,
    // where at pitch 0 they scatter by about a degree.
    let scatter = |pitch: f64| {
        let mut noisy = Hmc6343::new(
            Hmc6343Errors {
                accel_noise_sd_g: 0.006,
                mag_noise_sd_ut: 0.3,
                ..Hmc6343Errors::ideal()
            },
            FaultKnobs::default(),
            8,
            0,
        );
        let x = inputs(33.0, pitch, 2.0, Vec3::ZERO);
        let (mut sh, mut sr) = (0.0, 0.0);
        for k in 0..50u64 {
            let w = post(&mut noisy, k * 200 * MS, cmd::POST_HEADING, x);
            sh += wrap180(w[0] as f64 / 10.0 - 33.0).powi(2);
            sr += wrap180(w[2] as f64 / 10.0 - 2.0).powi(2);
        }
        ((sh / 50.0).sqrt(), (sr / 50.0).sqrt())
    };
    let (level_h, level_r) = scatter(0.0);
    let (up_h, up_r) = scatter(89.8);
    assert!(level_h < 2.0 && level_r < 1.0, "{level_h} {level_r}");
    assert!(up_h > 20.0 && up_r > 20.0, "{up_h} {up_r}");
}

#[test]
fn modes_standby_sleep_wake() {
    let mut d = Hmc6343::new(
        Hmc6343Errors {
            mag_noise_sd_ut: 1.0,
            ..Hmc6343Errors::ideal()
        },
        FaultKnobs::default(),
        3,
        0,
    );
    let x = inputs(90.0, 0.0, 0.0, Vec3::ZERO);
    d.write(0, &[cmd::STANDBY], &mut |_| x).unwrap();
    assert_eq!(d.mode(), Hmc6343Mode::Standby);
    let a = post(&mut d, 10 * MS, cmd::POST_HEADING, x);
    let b = post(&mut d, 900 * MS, cmd::POST_HEADING, x);
    assert_eq!(a, b, "standby: no new measurements");
    d.write(1000 * MS, &[cmd::SLEEP], &mut |_| x).unwrap();
    d.write(1010 * MS, &[cmd::POST_HEADING], &mut |_| x)
        .unwrap();
    let mut buf = [0u8; 6];
    assert!(
        d.read(1020 * MS, &mut buf).is_err(),
        "asleep: posts are ignored"
    );
    d.write(1030 * MS, &[cmd::WAKE], &mut |_| x).unwrap();
    assert_eq!(d.mode(), Hmc6343Mode::Run);
    let c = post(&mut d, 1300 * MS, cmd::POST_HEADING, x);
    assert_ne!(c, b);
    d.write(1400 * MS, &[cmd::RUN], &mut |_| x).unwrap();
}

/// Errors (heading, pitch, roll; degrees) of words against truth for the attitudes given.
fn rms_errors(spec: &Hmc6343ErrorSpec, accel: f64, units: u64) -> [f64; 3] {
    let mut sum = [0.0; 3];
    let mut n = 0.0;
    let mut r = Rng::new(99);
    for unit in 0..units {
        let mut rr = Rng::new(unit);
        let mut d = Hmc6343::new(
            Hmc6343Errors::draw(spec, &mut rr),
            FaultKnobs::default(),
            unit,
            0,
        );
        for k in 0..20u64 {
            let (h, p, ro) = (
                r.uniform() * 360.0,
                (r.uniform() - 0.5) * 100.0,
                (r.uniform() - 0.5) * 100.0,
            );
            let dir = r.uniform() * std::f64::consts::TAU;
            let a = Vec3::new(dir.cos(), dir.sin(), 0.0) * accel;
            let w = post(&mut d, k * 300 * MS, cmd::POST_HEADING, inputs(h, p, ro, a));
            let got = Hpr::from_deg(w[0] as f64 / 10.0, w[1] as f64 / 10.0, w[2] as f64 / 10.0);
            let e = [
                wrap180(got.heading.to_degrees() - h),
                got.pitch.to_degrees() - p,
                wrap180(got.roll.to_degrees() - ro),
            ];
            for i in 0..3 {
                sum[i] += e[i] * e[i];
            }
            n += 1.0;
        }
    }
    sum.map(|s| (s / n).sqrt())
}

#[test]
fn tilt_compensation_against_truth_still_and_accelerating() {
    let ideal_spec = Hmc6343ErrorSpec {
        accel_bias_sd_g: 0.0,
        accel_noise_sd_g: 0.0,
        accel_scale_sd: 0.0,
        mag_noise_sd_ut: 0.0,
        hard_iron_sd_ut: 0.0,
        misalignment_sd_deg: 0.0,
    };
    let perfect = rms_errors(&ideal_spec, 0.0, 5);
    let still = rms_errors(&Hmc6343ErrorSpec::default(), 0.0, 50);
    let accel = rms_errors(&Hmc6343ErrorSpec::default(), 2.0, 50);
    println!("compass rms error (heading, pitch, roll) deg: perfect {perfect:.3?}, still {still:.2?}, 2 m/s² horizontal {accel:.2?}");
    // A perfect part is exact to its 0.1° words (|pitch| ≤ 50° here, away from gimbal lock).
    assert!(perfect.iter().all(|e| *e < 0.06), "{perfect:?}");
    // Datasheet-typical accuracy when still: heading about 2° rms, pitch/roll about 1°.
    assert!(still[0] > 0.8 && still[0] < 3.0, "{still:?}");
    assert!(
        still[1] > 0.4 && still[1] < 1.6 && still[2] > 0.4 && still[2] < 2.0,
        "{still:?}"
    );
    // 0.2 g of linear acceleration tilts the gravity estimate by up to 11.5°.
    assert!(
        accel[1] > 3.0 * still[1] && accel[0] > 2.0 * still[0],
        "{accel:?} vs {still:?}"
    );
}

#[test]
fn magnetic_disturbance_corrupts_heading() {
    use sim_bus::truth::Dipole;
    let mut cfg = GarmentConfig::<1>::new(5).ideal();
    cfg.env.dipoles[0] = Some(Dipole {
        // 20 cm east of the board, moment pointing east: about 5 µT along the board's y.
        position: Vec3::new(0.2, 0.35, 1.4),
        moment: Vec3::new(0.1, 0.0, 0.0),
    });
    let g = Garment::new(OverTheTop::default(), cfg);
    let clean = Garment::new(OverTheTop::default(), GarmentConfig::<1>::new(5).ideal());
    let read = |g: &Garment<OverTheTop, 1>| {
        let h = g.node(0).unwrap();
        let mut bus = h.sensor_bus;
        h.clock.set_ns(200 * MS);
        bus.write(ADDRESS, &[cmd::POST_HEADING]).unwrap();
        h.clock.advance_ns(MS);
        let mut b = [0u8; 6];
        bus.read(ADDRESS, &mut b).unwrap();
        u16::from_be_bytes([b[0], b[1]]) as f64 / 10.0
    };
    let (disturbed, truth) = (read(&g), read(&clean));
    assert!(truth.min(360.0 - truth) < 0.2, "clean heading {truth}");
    assert!(
        wrap180(disturbed - truth).abs() > 5.0,
        "{disturbed} vs {truth}"
    );
}

#[test]
fn user_calibration_finds_the_hard_iron_offset() {
    let errors = Hmc6343Errors {
        hard_iron_ut: [6.0, -4.0, 3.0],
        ..Hmc6343Errors::ideal()
    };
    let mut d = Hmc6343::new(errors, FaultKnobs::default(), 4, 0);
    let x = inputs(0.0, 0.0, 0.0, Vec3::ZERO);
    let before = post(
        &mut d,
        0,
        cmd::POST_HEADING,
        inputs(90.0, 0.0, 0.0, Vec3::ZERO),
    )[0];
    assert!(
        (before as f64 / 10.0 - 90.0).abs() > 5.0,
        "offset should bias heading: {before}"
    );
    d.write(MS, &[cmd::ENTER_CAL], &mut |_| x).unwrap();
    // Two steady level turns over 20 s, measured at 5 Hz.
    let turning = |t: u64| {
        let h = (t as f64 * 1e-9 - 0.002) * 36.0;
        inputs(h, 0.0, 0.0, Vec3::ZERO)
    };
    let mut f = turning;
    d.write(20_002 * MS, &[cmd::EXIT_CAL], &mut f).unwrap();
    let e = d.eeprom();
    let off = |i: usize| i16::from_le_bytes([e[0x0E + 2 * i], e[0x0F + 2 * i]]);
    assert!(
        (off(0) - 60).abs() <= 3 && (off(1) + 40).abs() <= 3,
        "x {} y {}",
        off(0),
        off(1)
    );
    assert_eq!(off(2), 0, "z was not swept: offset kept");
    let after = post(
        &mut d,
        20_100 * MS,
        cmd::POST_HEADING,
        inputs(90.0, 0.0, 0.0, Vec3::ZERO),
    )[0];
    assert!(
        (after as f64 / 10.0 - 90.0).abs() < 0.5,
        "after calibration: {after}"
    );
}

#[test]
fn sensor_bus_routing_faults_and_hostile_input() {
    let mut cfg = GarmentConfig::<1>::new(6);
    cfg.boards[0].faults.compass.nack_after = Some(2);
    let g = Garment::new(OverTheTop::default(), cfg);
    let h = g.node(0).unwrap();
    let mut bus = h.sensor_bus;
    bus.write(ADDRESS, &[cmd::POST_HEADING]).unwrap();
    let mut b = [0u8; 6];
    // Too early through the bus: NACK, and the failed address costs bus time.
    let t = h.clock.now_ns();
    assert!(bus.read(ADDRESS, &mut b).is_err());
    assert_eq!(h.clock.now_ns() - t, 11 * 2_500);
    h.clock.advance_ns(MS);
    assert!(
        bus.read(ADDRESS, &mut b).is_err(),
        "nack_after(2): the third transaction fails"
    );

    let mut d = Hmc6343::new(
        Hmc6343Errors::draw(&Hmc6343ErrorSpec::default(), &mut Rng::new(1)),
        FaultKnobs::default(),
        1,
        0,
    );
    let mut r = Rng::new(5);
    let x = inputs(10.0, 20.0, 30.0, Vec3::ZERO);
    for i in 0..5000u64 {
        let len = (r.next_u64() % 10) as usize;
        let mut buf = [0u8; 10];
        for v in buf.iter_mut() {
            *v = r.next_u64() as u8;
        }
        let now = i * 3 * MS;
        if r.next_u64() % 2 == 0 {
            let _ = d.write(now, &buf[..len], &mut |_| x);
        } else {
            let _ = d.read(now, &mut buf[..len]);
        }
    }
}

/// 3-D attitude error (degrees) of the compass words against truth on a garment board, in the
/// upright-front frame (the thesis' choice for limbs pointing down), over `[t0, t1)`.
fn garment_compass_error(seg: sim_bus::skeleton::Segment, t0: f64, t1: f64) -> f64 {
    use sim_bus::motions::FullBodySequence;
    let g = Garment::new(FullBodySequence::default(), GarmentConfig::<9>::new(31));
    let h = g.node(seg.index()).unwrap();
    let mut bus = h.sensor_bus;
    // 10 Hz, upright front.
    bus.write(ADDRESS, &[cmd::EEPROM_WRITE, ee::OP_MODE2, 2])
        .unwrap();
    h.clock.advance_ns(10 * MS);
    bus.write(ADDRESS, &[cmd::RESET]).unwrap();
    h.clock.advance_ns(timing::RESET_NS);
    bus.write(ADDRESS, &[cmd::UPRIGHT_FRONT]).unwrap();
    // Virtual board → board: columns forward +z, left +y, up −x (docs/frames.md).
    let c = Mat3::from_cols(Vec3::Z, Vec3::Y, -Vec3::X);
    let (mut sum, mut n) = (0.0, 0.0);
    let mut t = (t0 * 1e9) as u64;
    while t < (t1 * 1e9) as u64 {
        h.clock.set_ns(t);
        bus.write(ADDRESS, &[cmd::POST_HEADING]).unwrap();
        h.clock.advance_ns(MS);
        let mut b = [0u8; 6];
        bus.read(ADDRESS, &mut b).unwrap();
        let w = |i: usize| i16::from_be_bytes([b[2 * i], b[2 * i + 1]]) as f64 / 10.0;
        let meas = Mat3::from_hpr(w(0).to_radians(), w(1).to_radians(), w(2).to_radians());
        // The part measured at its last 10 Hz update: compare with the truth then.
        let update = g
            .board(seg.index())
            .unwrap()
            .compass
            .borrow()
            .latest_update_ns()
            .unwrap();
        assert!(update <= t && t - update < 100 * MS);
        let truth = g.truth(seg.index(), update).unwrap().rotation.mul_mat(&c);
        let e = meas.to_quat().angle_to(truth.to_quat()).to_degrees();
        sum += e * e;
        n += 1.0;
        t += 100 * MS;
    }
    (sum / n).sqrt()
}

#[test]
fn garment_compass_is_worse_while_walking_than_standing() {
    use sim_bus::skeleton::Segment;
    let mut rows = Vec::new();
    for seg in [Segment::LeftForearm, Segment::RightShin, Segment::LeftThigh] {
        let still = garment_compass_error(seg, 58.0, 64.0);
        let walking = garment_compass_error(seg, 8.0, 30.0);
        rows.push((seg, still, walking));
        assert!(still < 4.0, "{seg:?} still {still}°");
        assert!(
            walking > 2.0 * still,
            "{seg:?}: walking {walking}° vs still {still}°"
        );
    }
    println!("compass 3-D attitude error rms, upright front, 10 Hz (segment, still, walking): {rows:.2?}");
}
