//! LPR530AL pair + ADC: outputs, chip mounting, rails, quantisation, noise, faults, timing.

use sim_bus::fault::FaultKnobs;
use sim_bus::lpr530al::{
    AdcConfig, GyroChannel, Lpr530, Lpr530ErrorSpec, Lpr530Errors, Lpr530Pair, SimAdcError,
    SENSITIVITY_1X_V_PER_DPS, SENSITIVITY_4X_V_PER_DPS,
};
use sim_bus::math::Vec3;
use sim_bus::motions::StillPose;
use sim_bus::truth::BoardInputs;
use sim_bus::{Garment, GarmentConfig};

fn ideal_pair() -> Lpr530Pair {
    let adc = AdcConfig {
        noise_lsb_rms: 0.0,
        ..AdcConfig::default()
    };
    Lpr530Pair::new(
        Lpr530::new(Lpr530Errors::ideal(), FaultKnobs::default(), 1),
        Lpr530::new(Lpr530Errors::ideal(), FaultKnobs::default(), 2),
        adc,
        3,
    )
}

fn rate_dps(x: f64, y: f64, z: f64) -> BoardInputs {
    BoardInputs {
        angular_rate: Vec3::new(x, y, z) * (std::f64::consts::PI / 180.0),
        ..BoardInputs::default()
    }
}

fn count(v: f64) -> u16 {
    ((v / 3.3 * 1024.0).floor()).clamp(0.0, 1023.0) as u16
}

#[test]
fn zero_rate_and_vref_levels() {
    let mut p = ideal_pair();
    let still = rate_dps(0.0, 0.0, 0.0);
    for ch in GyroChannel::ALL {
        assert_eq!(p.convert(0, ch, &still).unwrap(), count(1.23), "{ch:?}");
    }
}

#[test]
fn chips_measure_their_board_axes() {
    let mut p = ideal_pair();
    let w = rate_dps(100.0, -50.0, 20.0);
    use GyroChannel::*;
    let v4 = |r: f64| count(1.23 + SENSITIVITY_4X_V_PER_DPS * r);
    let v1 = |r: f64| count(1.23 + SENSITIVITY_1X_V_PER_DPS * r);
    assert_eq!(p.convert(0, AX4, &w).unwrap(), v4(100.0));
    assert_eq!(p.convert(0, AX1, &w).unwrap(), v1(100.0));
    assert_eq!(p.convert(0, BY4, &w).unwrap(), v4(-50.0));
    assert_eq!(p.convert(0, BY1, &w).unwrap(), v1(-50.0));
    // z twice, once per chip.
    assert_eq!(p.convert(0, AZ4, &w).unwrap(), v4(20.0));
    assert_eq!(p.convert(0, BZ4, &w).unwrap(), v4(20.0));
}

#[test]
fn four_x_saturates_at_the_rail_while_one_x_stays_linear() {
    let mut p = ideal_pair();
    let fast = rate_dps(700.0, -700.0, 0.0);
    use GyroChannel::*;
    assert_eq!(p.convert(0, AX4, &fast).unwrap(), count(3.25));
    assert_eq!(p.convert(0, BY4, &fast).unwrap(), count(0.05));
    assert_eq!(
        p.convert(0, AX1, &fast).unwrap(),
        count(1.23 + 0.83e-3 * 700.0)
    );
    assert_eq!(
        p.convert(0, BY1, &fast).unwrap(),
        count(1.23 - 0.83e-3 * 700.0)
    );
    // ±300 °/s is still inside the 4× output's linear range.
    assert_eq!(
        p.convert(0, AX4, &rate_dps(300.0, 0.0, 0.0)).unwrap(),
        count(1.23 + 0.999)
    );
}

#[test]
fn ten_bit_quantisation_is_about_one_degree_per_second_at_4x() {
    let mut p = ideal_pair();
    let base = p
        .convert(0, GyroChannel::AX4, &rate_dps(0.0, 0.0, 0.0))
        .unwrap();
    // Find the smallest rate that moves the count: under one LSB (3.22 mV ≈ 0.97 °/s).
    let mut r = 0.0;
    while p
        .convert(0, GyroChannel::AX4, &rate_dps(r, 0.0, 0.0))
        .unwrap()
        == base
    {
        r += 0.01;
    }
    assert!(r > 0.0 && r <= 0.97, "first step at {r} °/s");
    let lsb_dps = 3.3 / 1024.0 / SENSITIVITY_4X_V_PER_DPS;
    assert!((lsb_dps - 0.967).abs() < 0.01);
}

#[test]
fn default_noise_bias_and_walk() {
    let spec = Lpr530ErrorSpec::default();
    let mut r = sim_bus::rng::Rng::new(11);
    let e = Lpr530Errors::draw(&spec, &mut r);
    // 0.035 °/s/√Hz over π/2·140 Hz ≈ 0.52 °/s rms.
    assert!(
        (e.noise_dps_rms - 0.519).abs() < 0.01,
        "{}",
        e.noise_dps_rms
    );
    let no_bias = Lpr530Errors {
        bias_dps: [0.0; 2],
        bias_walk_dps_per_sqrt_s: 0.0,
        ..e
    };
    let mut p = Lpr530Pair::new(
        Lpr530::new(no_bias, FaultKnobs::default(), 1),
        Lpr530::new(no_bias, FaultKnobs::default(), 2),
        AdcConfig::default(),
        3,
    );
    let n = 5000;
    let (mut s, mut s2) = (0.0, 0.0);
    for i in 0..n {
        let c = p
            .convert(i * 16_666_667, GyroChannel::AX4, &rate_dps(0.0, 0.0, 0.0))
            .unwrap() as f64;
        s += c;
        s2 += c * c;
    }
    let mean = s / n as f64;
    let sd = (s2 / n as f64 - mean * mean).sqrt();
    // 0.52 °/s ≈ 0.54 LSB, plus 0.3 LSB ADC noise and rounding: 0.6–0.9 LSB.
    assert!((0.55..0.95).contains(&sd), "sd {sd} LSB");
    // Bias random walk: with only a (strong, 0.2 °/s/√s) walk, ten minutes spread the bias over
    // several °/s, so the zero-rate count wanders over several values.
    let walk_only = Lpr530Errors {
        bias_walk_dps_per_sqrt_s: 0.2,
        noise_dps_rms: 0.0,
        bias_dps: [0.0; 2],
        ..Lpr530Errors::ideal()
    };
    let mut chip = Lpr530Pair::new(
        Lpr530::new(walk_only, FaultKnobs::default(), 5),
        Lpr530::new(walk_only, FaultKnobs::default(), 6),
        AdcConfig {
            noise_lsb_rms: 0.0,
            ..AdcConfig::default()
        },
        7,
    );
    let mut counts = std::collections::BTreeSet::new();
    for s in 0..600u64 {
        counts.insert(
            chip.convert(
                s * 1_000_000_000,
                GyroChannel::AX4,
                &rate_dps(0.0, 0.0, 0.0),
            )
            .unwrap(),
        );
    }
    assert!(
        counts.len() >= 3,
        "a 10-minute bias walk should move the count: {counts:?}"
    );
}

#[test]
fn through_the_garment_handle_advances_the_clock_and_reports_faults() {
    let mut cfg = GarmentConfig::<1>::new(8);
    cfg.boards[0].faults.gyro_a.absent = true;
    let g = Garment::new(StillPose::default(), cfg);
    let h = g.node(0).unwrap();
    let mut adc = h.gyro_adc;
    assert_eq!(adc.read(GyroChannel::AX4), Err(SimAdcError::DeviceFault));
    let t = h.clock.now_ns();
    let c = adc.read(GyroChannel::BY4).unwrap();
    assert_eq!(h.clock.now_ns() - t, AdcConfig::default().conversion_ns);
    // Still board: chip B's y output sits near the zero-rate count (bias ≤ a few °/s).
    assert!((c as i32 - count(1.23) as i32).abs() < 15, "{c}");
}

#[test]
fn nack_after_stuck_and_corrupt() {
    let knobs = FaultKnobs {
        nack_after: Some(3),
        ..FaultKnobs::default()
    };
    let mut p = Lpr530Pair::new(
        Lpr530::new(Lpr530Errors::ideal(), knobs, 1),
        Lpr530::new(Lpr530Errors::ideal(), FaultKnobs::default(), 2),
        AdcConfig::default(),
        3,
    );
    let w = rate_dps(10.0, 0.0, 0.0);
    for _ in 0..3 {
        assert!(p.convert(0, GyroChannel::AX4, &w).is_ok());
    }
    assert!(p.convert(0, GyroChannel::AX4, &w).is_err());
    assert!(p.convert(0, GyroChannel::BY4, &w).is_ok());

    let mut p = ideal_pair();
    p.a.faults.knobs.stuck_output = true;
    let first = p
        .convert(0, GyroChannel::AX4, &rate_dps(100.0, 0.0, 0.0))
        .unwrap();
    assert_eq!(
        p.convert(1, GyroChannel::AX4, &rate_dps(-100.0, 0.0, 0.0))
            .unwrap(),
        first
    );
    p.b.faults.knobs.corrupt_byte_rate = 1.0;
    let c = p
        .convert(0, GyroChannel::BVref, &rate_dps(0.0, 0.0, 0.0))
        .unwrap();
    assert_eq!((c ^ count(1.23)).count_ones(), 1);
}

#[test]
fn one_and_four_x_outputs_share_the_rate_noise_within_a_tick() {
    let e = Lpr530Errors {
        noise_dps_rms: 20.0, // exaggerated, so the shared noise dominates quantisation
        ..Lpr530Errors::ideal()
    };
    let adc = AdcConfig {
        noise_lsb_rms: 0.0,
        ..AdcConfig::default()
    };
    let mut p = Lpr530Pair::new(
        Lpr530::new(e, FaultKnobs::default(), 1),
        Lpr530::new(e, FaultKnobs::default(), 2),
        adc,
        3,
    );
    let still = rate_dps(0.0, 0.0, 0.0);
    let dps = |c: u16, s: f64| ((c as f64 + 0.5) / 1024.0 * 3.3 - 1.23) / s;
    let mut same_tick = 0.0;
    let mut apart = 0.0;
    for k in 0..200u64 {
        let t = k * 16_666_667;
        let r4 = dps(
            p.convert(t, GyroChannel::AX4, &still).unwrap(),
            SENSITIVITY_4X_V_PER_DPS,
        );
        let r1 = dps(
            p.convert(t + 24_000, GyroChannel::AX1, &still).unwrap(),
            SENSITIVITY_1X_V_PER_DPS,
        );
        let r1_late = dps(
            p.convert(t + 8_000_000, GyroChannel::AX1, &still).unwrap(),
            SENSITIVITY_1X_V_PER_DPS,
        );
        same_tick += (r4 - r1).powi(2);
        apart += (r4 - r1_late).powi(2);
    }
    let (same, late) = ((same_tick / 200.0f64).sqrt(), (apart / 200.0f64).sqrt());
    // 1× quantisation alone is ±2 °/s; independent noise would add 20·√2 ≈ 28 °/s.
    assert!(same < 3.0, "same tick: {same} °/s rms difference");
    assert!(late > 20.0, "8 ms apart: {late} °/s rms difference");
}
