//! The HMC6343 hard-iron user calibration on [`HardIronTurns`] (thesis sec. 3.4.3): the script's
//! truth, what the part's min/max calibration stores from it, and the EEPROM carrying the result
//! into a later session.
//!
//! Figures for `sim-bus/README.md`:
//! `cargo test -p sim-bus --release --test hard_iron -- --nocapture`.

use embedded_hal::i2c::I2c;
use sim_bus::fault::FaultKnobs;
use sim_bus::hard_iron_turns::HardIronTurns;
use sim_bus::hmc6343::{
    cmd, ee, timing, Hmc6343, Hmc6343ErrorSpec, Hmc6343Errors, ADDRESS, CAL_MIN_SPAN_UT,
    FACTORY_EEPROM,
};
use sim_bus::math::{Mat3, Vec3};
use sim_bus::rng::Rng;
use sim_bus::truth::{BoardInputs, MagneticEnvironment, Motion, STANDARD_GRAVITY};
use sim_bus::{Garment, GarmentConfig};

const MS: u64 = 1_000_000;

fn ns(t_s: f64) -> u64 {
    (t_s * 1e9).round() as u64
}

fn wrap180(d: f64) -> f64 {
    (d + 540.0).rem_euclid(360.0) - 180.0
}

mod support;
use support::{board, integrate};

/// Min and max of each board-axis field component over the turns, µT (20 ms grid).
fn sweep(m: &HardIronTurns, b: usize) -> ([f64; 3], [f64; 3]) {
    let env = MagneticEnvironment::default();
    let (t0, t1) = m.turns_window();
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    let steps = ((t1 - t0) / 0.02).round() as usize;
    for k in 0..=steps {
        let f = BoardInputs::from_state(&board(m, b, t0 + k as f64 * 0.02), &env).field;
        for i in 0..3 {
            lo[i] = lo[i].min(f.get(i));
            hi[i] = hi[i].max(f.get(i));
        }
    }
    (lo, hi)
}

#[test]
fn truth_is_consistent_and_every_axis_sweeps_symmetrically() {
    let m = HardIronTurns::default();
    let (mut min_span, mut worst): (f64, f64) = (f64::INFINITY, 0.0);
    for b in 0..m.body_count() {
        let err = integrate(&m, b, 0.0, m.duration(), 1e-3)
            .angle_to(board(&m, b, m.duration()).quat())
            .to_degrees();
        assert!(err < 0.01, "body {b}: {err}° after the script");
        worst = worst.max(err);
        // A board turns about its own origin: gravity only, at modest rates.
        for k in 0..=340 {
            let s = board(&m, b, k as f64 * 0.1);
            assert!(s.acceleration.norm() < 1e-12);
            assert!((s.specific_force_body().norm() - STANDARD_GRAVITY).abs() < 1e-9);
            assert!(s.omega.norm().to_degrees() <= 30.0 + 1e-9, "body {b} {k}");
        }
        // Each axis swings symmetrically about zero (so the part's midpoint is the hard-iron
        // offset alone) and far wider than the part needs.
        let (lo, hi) = sweep(&m, b);
        for i in 0..3 {
            let span = hi[i] - lo[i];
            min_span = min_span.min(span);
            assert!(span > 2.0 * CAL_MIN_SPAN_UT, "body {b} axis {i}: {span} µT");
            assert!(
                (hi[i] + lo[i]).abs() < 0.05,
                "body {b} axis {i}: {lo:?} {hi:?}"
            );
        }
    }
    // x is swept by the level turn alone, ±B_h = ±50·cos 65° µT.
    assert!((min_span - 100.0 * 65f64.to_radians().cos()).abs() < 0.05);
    println!(
        "integrated truth ω vs orientation: ≤ {worst:.1e}°; smallest sweep {min_span:.1} µT = {:.1} × CAL_MIN_SPAN_UT",
        min_span / CAL_MIN_SPAN_UT
    );
}

/// Body `b`'s truth inputs at `t` ns.
fn turns_inputs(m: &HardIronTurns, b: usize) -> impl FnMut(u64) -> BoardInputs + '_ {
    let env = MagneticEnvironment::default();
    move |t| BoardInputs::from_state(&board(m, b, t as f64 * 1e-9), &env)
}

/// Enter the user calibration in the hold before the turns, exit in the hold after them.
fn calibrate(d: &mut Hmc6343, m: &HardIronTurns, b: usize) {
    let (t0, t1) = m.turns_window();
    let mut f = turns_inputs(m, b);
    d.write(ns(t0 - 0.5), &[cmd::ENTER_CAL], &mut f).unwrap();
    d.write(ns(t1 + 0.5), &[cmd::EXIT_CAL], &mut f).unwrap();
}

fn stored_offsets_ut(e: &[u8; 0x20]) -> [f64; 3] {
    let at = ee::X_OFFSET_LSB as usize;
    core::array::from_fn(|i| i16::from_le_bytes([e[at + 2 * i], e[at + 2 * i + 1]]) as f64 * 0.1)
}

/// Heading errors (degrees) of a still, level board at 36 headings, one measurement each from
/// `t0_ns` on (5 Hz).
fn level_heading_errors(d: &mut Hmc6343, t0_ns: u64) -> [f64; 36] {
    let env = MagneticEnvironment::default();
    core::array::from_fn(|k| {
        let h = 5.0 + 10.0 * k as f64;
        let rot = Mat3::from_hpr(h.to_radians(), 0.0, 0.0);
        let x = BoardInputs {
            specific_force: rot.tmul_vec(Vec3::new(0.0, 0.0, STANDARD_GRAVITY)),
            angular_rate: Vec3::ZERO,
            field: rot.tmul_vec(env.earth()),
        };
        let t = t0_ns + k as u64 * 200 * MS;
        d.write(t, &[cmd::POST_HEADING], &mut |_| x).unwrap();
        let mut b = [0u8; 6];
        d.read(t + timing::COMMAND_NS, &mut b).unwrap();
        wrap180(u16::from_be_bytes([b[0], b[1]]) as f64 / 10.0 - h)
    })
}

fn rms(v: impl IntoIterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0);
    for x in v {
        s += x * x;
        n += 1;
    }
    (s / n as f64).sqrt()
}

#[test]
fn the_part_stores_each_units_hard_iron_from_the_turns() {
    let m = HardIronTurns::default();
    let spec = Hmc6343ErrorSpec::default();
    let after_ns = ns(m.duration() + 1.0);
    // Only the hard iron drawn (other errors ideal): what the turns themselves leave.
    let mut rng = Rng::new(343);
    let mut worst: f64 = 0.0;
    let (mut before, mut after) = (Vec::new(), Vec::new());
    for b in 0..m.body_count() {
        let errors = Hmc6343Errors {
            hard_iron_ut: Hmc6343Errors::draw(&spec, &mut rng).hard_iron_ut,
            ..Hmc6343Errors::ideal()
        };
        let mut d = Hmc6343::new(errors, FaultKnobs::default(), 40 + b as u64, 0);
        let mut factory = d.clone();
        calibrate(&mut d, &m, b);
        let off = stored_offsets_ut(d.eeprom());
        for i in 0..3 {
            let e = off[i] - errors.hard_iron_ut[i];
            worst = worst.max(e.abs());
            assert!(
                e.abs() < 0.2,
                "body {b} axis {i}: stored {off:?}, {errors:?}"
            );
        }
        before.extend(level_heading_errors(&mut factory, after_ns));
        after.extend(level_heading_errors(&mut d, after_ns));
    }
    let (hb, ha) = (rms(before.iter().copied()), rms(after.iter().copied()));
    println!("hard iron only, 9 boards: worst offset error {worst:.2} µT, level heading rms {hb:.2}° before, {ha:.2}° after");
    assert!(ha < 0.2 && ha < 0.2 * hb, "heading rms {hb}° → {ha}°");

    // Units drawn whole from the default spec (noise 0.3 µT, breakout tilt 0.5°, …), five per
    // jig place: noise and tilt limit the midpoints.
    let mut off_err = [Vec::new(), Vec::new(), Vec::new()];
    let (mut before, mut after) = (Vec::new(), Vec::new());
    let mut rng = Rng::new(2010);
    for u in 0..45u64 {
        let b = u as usize % 9;
        let errors = Hmc6343Errors::draw(&spec, &mut rng);
        let mut d = Hmc6343::new(errors, FaultKnobs::default(), 100 + u, 0);
        let mut factory = d.clone();
        calibrate(&mut d, &m, b);
        let off = stored_offsets_ut(d.eeprom());
        for i in 0..3 {
            off_err[i].push(off[i] - errors.hard_iron_ut[i]);
        }
        before.extend(level_heading_errors(&mut factory, after_ns));
        after.extend(level_heading_errors(&mut d, after_ns));
    }
    let oe = off_err.each_ref().map(|v| rms(v.iter().copied()));
    let om = off_err
        .each_ref()
        .map(|v| v.iter().fold(0.0f64, |a, x| a.max(x.abs())));
    let (hb, ha) = (rms(before.iter().copied()), rms(after.iter().copied()));
    println!(
        "default errors, 45 units: offset error rms x/y/z {:.2}/{:.2}/{:.2} µT (max {:.2}/{:.2}/{:.2}); level heading rms {hb:.2}° before, {ha:.2}° after",
        oe[0], oe[1], oe[2], om[0], om[1], om[2]
    );
    // x, swept by the level turn only, also takes the tilted breakout's share of the vertical
    // field (0.5° × 45 µT ≈ 0.4 µT); y and z are limited by the 0.3 µT noise.
    assert!(oe[0] < 0.6 && oe[1] < 0.35 && oe[2] < 0.35, "{oe:?}");
    assert!(ha < 0.75 * hb, "heading rms {hb}° → {ha}°");
}

#[test]
fn an_upright_turn_about_the_vertical_would_miss_the_vertical_axes() {
    // The alternative script: a level turn, then the board tipped x-down (a hanging limb) and
    // turned about the vertical again. x and z each see the vertical field one way only.
    let env = MagneticEnvironment::default();
    let ease = |t: f64, t0: f64, t1: f64| {
        let s = ((t - t0) / (t1 - t0)).clamp(0.0, 1.0);
        s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
    };
    let mut f = |t_ns: u64| {
        let t = t_ns as f64 * 1e-9;
        let turn = (ease(t, 2.0, 16.0) + ease(t, 18.0, 32.0)) * core::f64::consts::TAU;
        let tip = ease(t, 16.0, 18.0) * core::f64::consts::FRAC_PI_2;
        let rot = Mat3::rot_z(-turn).mul_mat(&Mat3::rot_y(tip));
        BoardInputs {
            specific_force: rot.tmul_vec(Vec3::new(0.0, 0.0, STANDARD_GRAVITY)),
            angular_rate: Vec3::ZERO,
            field: rot.tmul_vec(env.earth()),
        }
    };
    let hard_iron_ut = [0.6, -0.4, 0.8];
    let errors = Hmc6343Errors {
        hard_iron_ut,
        ..Hmc6343Errors::ideal()
    };
    let mut d = Hmc6343::new(errors, FaultKnobs::default(), 5, 0);
    d.write(ns(1.5), &[cmd::ENTER_CAL], &mut f).unwrap();
    d.write(ns(32.5), &[cmd::EXIT_CAL], &mut f).unwrap();
    let off = stored_offsets_ut(d.eeprom());
    let err: [f64; 3] = core::array::from_fn(|i| off[i] - hard_iron_ut[i]);
    let half_gap = 25.0 * (65f64.to_radians().sin() - 65f64.to_radians().cos());
    println!("upright turn instead of the roll: offset errors {err:.2?} µT");
    assert!((err[0] - half_gap).abs() < 0.3, "{err:?}");
    assert!((err[2] + half_gap).abs() < 0.3, "{err:?}");
    assert!(err[1].abs() < 0.2, "{err:?}");
}

type Turns = Garment<HardIronTurns, 9>;

/// Board `i`'s heading word (degrees) from a post at `t_ns`, through the sensor bus.
fn bus_heading(g: &Turns, i: usize, t_ns: u64) -> f64 {
    let h = g.node(i).unwrap();
    let mut bus = h.sensor_bus;
    h.clock.advance_to(t_ns);
    bus.write(ADDRESS, &[cmd::POST_HEADING]).unwrap();
    h.clock.advance_ns(timing::COMMAND_NS);
    let mut b = [0u8; 6];
    bus.read(ADDRESS, &mut b).unwrap();
    u16::from_be_bytes([b[0], b[1]]) as f64 / 10.0
}

/// Board `i`'s stored hard-iron offsets (0.1 µT) read with `0xE1` at `t_ns`.
fn bus_offsets(g: &Turns, i: usize, t_ns: u64) -> [u8; 6] {
    let h = g.node(i).unwrap();
    let mut bus = h.sensor_bus;
    h.clock.advance_to(t_ns);
    core::array::from_fn(|k| {
        bus.write(ADDRESS, &[cmd::EEPROM_READ, ee::X_OFFSET_LSB + k as u8])
            .unwrap();
        h.clock.advance_ns(timing::EEPROM_NS);
        let mut v = [0u8];
        bus.read(ADDRESS, &mut v).unwrap();
        v[0]
    })
}

#[test]
fn a_saved_eeprom_carries_the_calibration_into_the_next_session() {
    const SEED: u64 = 2010;
    let m = HardIronTurns::default();
    let (t0, t1) = m.turns_window();
    // Session 1: calibrate every board through its sensor bus, keep the EEPROMs.
    let g1 = Turns::new(m, GarmentConfig::new(SEED));
    for i in 0..9 {
        let h = g1.node(i).unwrap();
        let mut bus = h.sensor_bus;
        h.clock.advance_to(ns(t0 - 0.5));
        bus.write(ADDRESS, &[cmd::ENTER_CAL]).unwrap();
        h.clock.advance_to(ns(t1 + 0.5));
        bus.write(ADDRESS, &[cmd::EXIT_CAL]).unwrap();
    }
    let saved: [[u8; 0x20]; 9] =
        core::array::from_fn(|i| *g1.board(i).unwrap().compass.borrow().eeprom());
    // Session 2 powers up with them; session 3 with the factory EEPROM.
    let mut cfg = GarmentConfig::new(SEED);
    for (b, e) in cfg.boards.iter_mut().zip(saved) {
        b.compass_eeprom = Some(e);
    }
    let g2 = Turns::new(m, cfg);
    let g3 = Turns::new(m, GarmentConfig::new(SEED));
    let hold_end: Vec<u64> = (0..8).map(|k| ns(t1 + 0.6 + 0.2 * k as f64)).collect();
    let hold_start: Vec<u64> = (0..8).map(|k| ns(0.2 + 0.2 * k as f64)).collect();
    let (mut calibrated, mut carried, mut factory) = (Vec::new(), Vec::new(), Vec::new());
    let mut gap: f64 = 0.0;
    for (i, e) in saved.iter().enumerate() {
        let at = ee::X_OFFSET_LSB as usize;
        assert_eq!(
            bus_offsets(&g2, i, 0),
            e[at..at + 6],
            "board {i} at power-up"
        );
        assert_eq!(bus_offsets(&g3, i, 0), [0; 6], "board {i} factory");
        assert_eq!(
            *g3.board(i).unwrap().compass.borrow().eeprom(),
            FACTORY_EEPROM
        );
        let truth = m.start_heading(i).to_degrees();
        // Still and level at the same heading before and after the turns. The offsets' effect
        // on the words (against the factory unit at the same instants, so the same noise)
        // is the same at power-up in session 2 as after calibrating in session 1.
        let (mut shift_carried, mut shift_calibrated) = (0.0, 0.0);
        for &t in &hold_start {
            let (k, f) = (bus_heading(&g2, i, t), bus_heading(&g3, i, t));
            carried.push(wrap180(k - truth));
            factory.push(wrap180(f - truth));
            shift_carried += wrap180(k - f) / 8.0;
        }
        for &t in &hold_end {
            let h1 = bus_heading(&g1, i, t);
            calibrated.push(wrap180(h1 - truth));
            shift_calibrated += wrap180(h1 - bus_heading(&g3, i, t)) / 8.0;
            // Same seed, same measurement instants: identical words, never calibrated.
            assert_eq!(bus_heading(&g2, i, t), h1, "board {i} at {t} ns");
        }
        gap = gap.max((shift_carried - shift_calibrated).abs());
    }
    let (rc, rk, rf) = (
        rms(calibrated.iter().copied()),
        rms(carried.iter().copied()),
        rms(factory.iter().copied()),
    );
    println!("garment seed {SEED}, still and level: heading rms after calibrating {rc:.2}°, carried over from power-up {rk:.2}°, factory {rf:.2}°; offsets' heading shift, power-up vs after calibrating: ≤ {gap:.2}°");
    // Up to the 0.1° word resolution.
    assert!(
        gap < 0.25,
        "carried-over offsets shift the heading {gap}° differently"
    );
    assert!(rk < 0.8 * rf, "carried {rk}° vs factory {rf}°");
}

#[test]
fn a_preloaded_eeprom_is_taken_as_is() {
    let m = HardIronTurns::default();
    let heading_at = |eeprom: Option<[u8; 0x20]>, t_ns: u64| {
        let mut cfg = GarmentConfig::<9>::new(8);
        cfg.boards[4].compass_eeprom = eeprom;
        bus_heading(&Turns::new(m, cfg), 4, t_ns)
    };
    // `Some(FACTORY_EEPROM)` is `None`, word for word.
    for k in 0..20 {
        let t = ns(1.0 + 1.7 * k as f64);
        assert_eq!(heading_at(Some(FACTORY_EEPROM), t), heading_at(None, t));
    }
    // Deviation +12.5°: added to the heading from power-up.
    let mut e = FACTORY_EEPROM;
    e[ee::DEVIATION_LSB as usize..ee::DEVIATION_LSB as usize + 2]
        .copy_from_slice(&125i16.to_le_bytes());
    let d = wrap180(heading_at(Some(e), ns(1.0)) - heading_at(None, ns(1.0)));
    assert!((d - 12.5).abs() < 0.15, "{d}");
    // OP mode 2 at 10 Hz: the rate from power-up.
    let mut e = FACTORY_EEPROM;
    e[ee::OP_MODE2 as usize] = 0x02;
    let d = Hmc6343::with_eeprom(Hmc6343Errors::ideal(), FaultKnobs::default(), 1, 0, e);
    assert_eq!(d.rate_hz(), 10);
    // Another slave address is stored and read back but, as after an `0xF1 0x00` write, the
    // model keeps answering at 0x19.
    let mut e = FACTORY_EEPROM;
    e[ee::SLAVE_ADDRESS as usize] = 0x40;
    let mut cfg = GarmentConfig::<1>::new(8);
    cfg.boards[0].compass_eeprom = Some(e);
    let g = Garment::new(m, cfg);
    let h = g.node(0).unwrap();
    let mut bus = h.sensor_bus;
    bus.write(ADDRESS, &[cmd::EEPROM_READ, ee::SLAVE_ADDRESS])
        .unwrap();
    h.clock.advance_ns(timing::EEPROM_NS);
    let mut v = [0u8];
    bus.read(ADDRESS, &mut v).unwrap();
    assert_eq!(v[0], 0x40);
    assert!(bus.write(0x20, &[cmd::POST_HEADING]).is_err());
}
