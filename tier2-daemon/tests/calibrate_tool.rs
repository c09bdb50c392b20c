//! The calibration tools (issue 7): `tier2 calibrate` recovers the simulated boards'
//! parameters (asserted on the values the library returns; a few runs through the command
//! line), its in-memory procedure matches the command, and bad input gives errors that name the
//! problem (never a panic). Export and plot: `tests/export_plot.rs`.

use std::path::Path;

use fusion::calibration::procedure::{GyroFit, KeptSensitivity, KindFit, SensitivityOutcome};
use fusion::calibration::{AccelCalibration, CalibrationSet, SensorCalibration};
use protocol::SensorId;
use sim_bus::calibration_poses::CalibrationPoses;
use sim_bus::{Garment, GarmentConfig};
use tier2_tools::calibrate::{CalibrateKind, CalibrateOptions, CalibrationReport};

mod common;
use common::{
    calibration_recording, fails_with, natural_recording, ok, s, tools_dir as dir, CAL_SEED,
};

/// `tier2 calibrate KIND --input INPUT --sensor SENSOR --out OUT`, which must succeed: its
/// output.
fn calibrate(kind: &str, input: &str, sensor: &str, out: &str) -> String {
    ok(&[
        "calibrate",
        kind,
        "--input",
        input,
        "--sensor",
        sensor,
        "--out",
        out,
    ])
}

/// The same through the library: the report with everything the fit found.
fn calibrate_lib(kind: CalibrateKind, input: &Path, sensor: u8, out: &Path) -> CalibrationReport {
    tier2_tools::calibrate::calibrate(&CalibrateOptions::new(
        kind,
        input.to_path_buf(),
        sensor,
        out.to_path_buf(),
    ))
    .unwrap_or_else(|e| panic!("calibrate {kind:?} sensor {sensor}: {e:#}"))
}

/// The gyro fit of a report.
fn gyro_fit(r: &CalibrationReport) -> &GyroFit {
    match &r.fit.fit {
        KindFit::Gyro(g) => g,
        other => panic!("not a gyro fit: {other:?}"),
    }
}

/// What the fit should find for board `i` of the calibration run: (sensitivity mg/LSB,
/// offset mg, 4× zero-rate counts, gyro sensitivity ÷ datasheet per board axis x, y, z).
fn truth(i: usize) -> ([f64; 3], [f64; 3], [f64; 4], [f64; 3]) {
    let motion = CalibrationPoses::default();
    // The same garment `tier2 simulate` builds (error models are seeded by seed and board).
    let g = Garment::new(
        &motion,
        sim_garment::after_boot(GarmentConfig::<9>::new(CAL_SEED)),
    );
    let b = g.board(i).unwrap();
    let adxl = b.adxl.borrow().errors;
    let gy = b.gyros.borrow();
    let zero = |e: &sim_bus::lpr530al::Lpr530Errors, axis: usize| {
        let v = e.zero_rate_v
            + sim_bus::lpr530al::SENSITIVITY_4X_V_PER_DPS * e.bias_dps[axis] * e.scale[axis];
        // floor(V/ref·1024 + noise) has mean V/ref·1024 − ½.
        v / gy.adc.reference_v * 1024.0 - 0.5
    };
    // sim-bus: V = V_zr + S·scale·(chip-axis rate + bias), the chip-axis rate being the board
    // rate turned by the mounting and a 0.5° (1σ) solder tilt. So a count is S·scale per unit
    // rate about the chip's own axis; about the board axis cos(tilt) of that (1 − 4·10⁻⁵,
    // negligible), the tilt's cross-axis part being misalignment, which the scale fit does not
    // model. Board x is chip A's x, y chip B's x; z is the mean of the two 4× z outputs, so the
    // fit sees (and can only see) the mean of the two chips' z scales.
    let (a, b) = (gy.a.errors.scale, gy.b.errors.scale);
    (
        adxl.sensitivity_mg_per_lsb,
        adxl.offset_mg,
        [
            zero(&gy.a.errors, 0),
            zero(&gy.a.errors, 1),
            zero(&gy.b.errors, 0),
            zero(&gy.b.errors, 1),
        ],
        [a[0], b[0], 0.5 * (a[1] + b[1])],
    )
}

/// The compass misalignment the fit should find for board `i`: the mean, over the poses the
/// compass reports in its level frame (|pitch| ≤ 60°), of the compass's pitch and roll (its
/// internal accelerometer: breakout tilt, scale and bias) minus the ADXL345 chip's (its own
/// solder tilt; the 6-parameter calibration recovers the chip-frame reading), degrees.
fn compass_truth(i: usize) -> (f64, f64) {
    use sim_bus::truth::Motion;
    let motion = CalibrationPoses::default();
    let g = Garment::new(
        &motion,
        sim_garment::after_boot(GarmentConfig::<9>::new(CAL_SEED)),
    );
    let b = g.board(i).unwrap();
    let amis = b.adxl.borrow().errors.misalignment;
    let c = b.compass.borrow().errors;
    let angles = |a: [f64; 3]| {
        (
            a[0].atan2((a[1] * a[1] + a[2] * a[2]).sqrt()),
            a[1].atan2(a[2]),
        )
    };
    let (mut dp, mut dr, mut n) = (0.0, 0.0, 0.0);
    for k in 0..sim_bus::calibration_poses::CALIBRATION_POSES_DEG.len() {
        let (t0, t1) = motion.hold(k);
        let state = motion.body(i, 0.5 * (t0 + t1));
        let f = state.specific_force_body();
        let chip = c.misalignment.tmul_vec(f);
        let ac: [f64; 3] = core::array::from_fn(|j| {
            chip.get(j) / sim_bus::truth::STANDARD_GRAVITY * c.accel_scale[j] + c.accel_bias_g[j]
        });
        let aa = amis.tmul_vec(f).to_array();
        let ((pc, rc), (pa, ra)) = (angles(ac), angles(aa));
        if pa.abs() > 60f64.to_radians() {
            continue;
        }
        let mut d = rc - ra;
        while d > std::f64::consts::PI {
            d -= std::f64::consts::TAU;
        }
        while d < -std::f64::consts::PI {
            d += std::f64::consts::TAU;
        }
        dp += pc - pa;
        dr += d;
        n += 1.0;
    }
    ((dp / n).to_degrees(), (dr / n).to_degrees())
}

fn load_set(p: &Path) -> CalibrationSet {
    toml::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

#[test]
fn calibration_recovers_the_simulated_boards() {
    let rec = calibration_recording();
    let out = dir().join("calib.toml");
    // Another sensor's entry already in the file must survive.
    let mut keep = SensorCalibration::datasheet(SensorId::new(12).unwrap());
    keep.accel.offset_mg = [1.0, 2.0, 3.0];
    let mut pre = CalibrationSet::default();
    pre.insert(keep);
    std::fs::write(&out, toml::to_string(&pre).unwrap()).unwrap();

    for sensor in [0u8, 5] {
        let r = calibrate_lib(CalibrateKind::Accel, rec, sensor, &out);
        assert_eq!(r.stretches, 18);
        let KindFit::Accel(accel) = &r.fit.fit else {
            panic!("{:?}", r.fit.fit)
        };
        assert_eq!(accel.poses.len(), 18);
        // Table 5.4: |a| over every still sample is closer to 1 g with the fit.
        let ds = AccelCalibration::DATASHEET
            .magnitude_stats(&accel.still)
            .unwrap();
        let fitted = accel.calibration.magnitude_stats(&accel.still).unwrap();
        assert!(
            fitted.rms_error < 0.5 * ds.rms_error,
            "sensor {sensor}: |a| rms {} fitted vs {} datasheet",
            fitted.rms_error,
            ds.rms_error
        );
        let r = calibrate_lib(CalibrateKind::Gyro, rec, sensor, &out);
        // 18 poses, 17 turns; every one clean in this recording.
        let SensitivityOutcome::Fitted {
            turns,
            skipped,
            fit,
            ..
        } = &gyro_fit(&r).sensitivity
        else {
            panic!("sensor {sensor}: {:?}", gyro_fit(&r).sensitivity)
        };
        assert_eq!((turns.len(), skipped.len(), fit.turns), (17, 0, 17));
        // Measured (boards 0, 5): 2.89° → 1.80°, 3.60° → 0.47°; with ideal sensors 0.27° is
        // left, the rest being noise, drift and misalignment, which scales cannot take up.
        assert!(
            fit.rms_fit_rad < 0.8 * fit.rms_start_rad,
            "sensor {sensor}: gravity rms {}° fitted vs {}° datasheet",
            fit.rms_fit_rad.to_degrees(),
            fit.rms_start_rad.to_degrees()
        );
        // The compass fit takes gravity from the accel entry just written.
        let id = SensorId::new(sensor).unwrap();
        let before = load_set(&out).get(id).unwrap().accel;
        assert_ne!(before, AccelCalibration::DATASHEET);
        let r = calibrate_lib(CalibrateKind::Compass, rec, sensor, &out);
        let KindFit::Compass(compass) = &r.fit.fit else {
            panic!("{:?}", r.fit.fit)
        };
        assert!(compass.readings > 100, "{compass:?}");
        assert_eq!(r.entry.accel, before);
    }
    let set = load_set(&out);
    assert_eq!(set.validate(), Ok(()));
    assert_eq!(set.get(SensorId::new(12).unwrap()), Some(&keep));
    for i in [0usize, 5] {
        let cal = set.get(SensorId::new(i as u8).unwrap()).unwrap();
        let (sens, offset, zero, gyro_scale) = truth(i);
        for k in 0..3 {
            let ds = cal.accel.sensitivity_mg[k] / sens[k] - 1.0;
            let dof = cal.accel.offset_mg[k] - offset[k];
            println!(
                "board {i} axis {k}: sensitivity {:.4} vs {:.4} ({:+.3} %), offset {:.2} vs {:.2} mg ({dof:+.2})",
                cal.accel.sensitivity_mg[k],
                sens[k],
                ds * 100.0,
                cal.accel.offset_mg[k],
                offset[k]
            );
            assert!(
                ds.abs() < 0.01,
                "board {i} axis {k}: sensitivity off by {ds}"
            );
            assert!(
                dof.abs() < 5.0,
                "board {i} axis {k}: offset off by {dof} mg"
            );
        }
        for (k, want) in zero.iter().enumerate() {
            let d = f64::from(cal.gyro.zero_4x[k]) - want;
            println!(
                "board {i} gyro output {k}: zero {:.2} vs {:.2} counts ({d:+.3})",
                cal.gyro.zero_4x[k], want
            );
            // Half a count is half a degree per second at 4×; the bias random walk moves it
            // by about 0.2 counts over the recording.
            assert!(
                d.abs() < 0.5,
                "board {i} gyro output {k}: zero off by {d} counts"
            );
        }
        // Fitted sensitivity ÷ datasheet per board axis, against the chips' drawn scale. Measured
        // on 54 boards (seeds 1–5 and 11): |error| at most 0.47 / 0.36 / 0.77 % (x / y / z), rms
        // 0.17 / 0.16 / 0.39 % (boards 0 and 5 here: +0.27 −0.09 +0.06 %, +0.01 −0.11 +0.06 %),
        // the fit's own 1σ consistent with them. z is looser: the poses turn it mostly about
        // gravity, so it is seen through ~120° of rotation against ~480° for x.
        let ds = fusion::calibration::GyroCalibration::DATASHEET;
        for (axis, (out, bound)) in [(0usize, 0.006), (2, 0.006), (1, 0.010)].iter().enumerate() {
            let fitted = f64::from(cal.gyro.sens_4x[*out] / ds.sens_4x[*out]);
            let fitted_1x = f64::from(cal.gyro.sens_1x[*out] / ds.sens_1x[*out]);
            let e = fitted / gyro_scale[axis] - 1.0;
            println!(
                "board {i} gyro axis {axis}: sensitivity × {fitted:.4} vs × {:.4} ({:+.3} %)",
                gyro_scale[axis],
                e * 100.0
            );
            assert!(
                e.abs() < *bound,
                "board {i} gyro axis {axis}: sensitivity off by {:+.3} %",
                e * 100.0
            );
            assert!((fitted_1x - fitted).abs() < 1e-6, "1× scaled as 4×");
        }
        // Both z outputs carry the one z scale.
        assert_eq!(cal.gyro.sens_4x[1], cal.gyro.sens_4x[3]);
        let (pitch, roll) = compass_truth(i);
        let (dp, dr) = (
            f64::from(cal.compass.pitch).to_degrees() - pitch,
            f64::from(cal.compass.roll).to_degrees() - roll,
        );
        println!(
            "board {i} compass: pitch offset {:+.3}° vs {pitch:+.3}° ({dp:+.3}), roll {:+.3}° vs {roll:+.3}° ({dr:+.3})",
            cal.compass.pitch.to_degrees(),
            cal.compass.roll.to_degrees()
        );
        assert!(
            dp.abs() < 0.15 && dr.abs() < 0.15,
            "board {i}: compass offset off by {dp}°, {dr}°"
        );
    }

    // The suit config reads the file.
    let suit = dir().join("suit.toml");
    std::fs::write(&suit, "[calibration]\nfile = \"calib.toml\"\n").unwrap();
    let config = tier2_pipeline::config::SuitConfig::load(&suit).unwrap();
    assert_eq!(config.calibration, set);

    // A raw capture of the same bytes gives the same gyro fit (times from the announced rate).
    let raw = dir().join("poses.bin");
    let chunks =
        tier2_daemon::commands::replay::mcap_raw_chunks(rec, &std::fs::read(rec).unwrap(), None)
            .unwrap();
    let bytes: Vec<u8> = chunks
        .iter()
        .flat_map(|c| c.bytes.iter().copied())
        .collect();
    std::fs::write(&raw, bytes).unwrap();
    let raw_out = dir().join("calib_raw.toml");
    let r = calibrate_lib(CalibrateKind::Gyro, &raw, 0, &raw_out);
    // No accelerometer entry in the fresh file: zero rates only, datasheet sensitivities.
    let g = gyro_fit(&r);
    assert_eq!(
        (&g.sensitivity, g.kept),
        (&SensitivityOutcome::NeedsAccel, KeptSensitivity::Datasheet)
    );
    // Times from the announced rate: 60 Hz exactly.
    assert_eq!(r.series.packet_rate_hz, 60.0);
    let from_raw = load_set(&raw_out);
    let raw_gyro = from_raw.get(SensorId::new(0).unwrap()).unwrap().gyro;
    let ds = fusion::calibration::GyroCalibration::DATASHEET;
    assert_eq!(
        (raw_gyro.sens_4x, raw_gyro.sens_1x),
        (ds.sens_4x, ds.sens_1x)
    );
    let a = raw_gyro.zero_4x;
    let b = set.get(SensorId::new(0).unwrap()).unwrap().gyro.zero_4x;
    for k in 0..4 {
        assert!((a[k] - b[k]).abs() < 0.1, "raw {a:?} vs mcap {b:?}");
    }
    // With the accelerometer entry, the raw capture (times from the announced rate) gives the
    // same sensitivities as the recording.
    // (Through the command line: it writes the file the library reads back.)
    calibrate("accel", s(&raw), "0", s(&raw_out));
    calibrate("gyro", s(&raw), "0", s(&raw_out));
    let raw_gyro = load_set(&raw_out)
        .get(SensorId::new(0).unwrap())
        .unwrap()
        .gyro;
    let mcap_gyro = set.get(SensorId::new(0).unwrap()).unwrap().gyro;
    for k in 0..4 {
        let d = raw_gyro.sens_4x[k] / mcap_gyro.sens_4x[k] - 1.0;
        assert!(d.abs() < 1e-3, "output {k}: raw vs mcap sensitivity {d:+e}");
    }

    // Turns that cannot give the sensitivities (standing, then walking) keep the entry's
    // fitted ones and still write the zero rates.
    let walk_out = dir().join("calib_walk.toml");
    std::fs::copy(&out, &walk_out).unwrap();
    let r = calibrate_lib(CalibrateKind::Gyro, natural_recording(), 0, &walk_out);
    let g = gyro_fit(&r);
    assert_eq!(g.kept, KeptSensitivity::Previous);
    assert!(
        matches!(g.sensitivity, SensitivityOutcome::Refused { .. }),
        "{:?}",
        g.sensitivity
    );
    let walk = load_set(&walk_out)
        .get(SensorId::new(0).unwrap())
        .unwrap()
        .gyro;
    assert_eq!(
        (walk.sens_4x, walk.sens_1x),
        (mcap_gyro.sens_4x, mcap_gyro.sens_1x)
    );
    assert_ne!(walk.zero_4x, mcap_gyro.zero_4x);
}

#[test]
fn calibration_errors_name_the_problem() {
    let rec = calibration_recording();
    let out = dir().join("errors.toml");
    fails_with(
        &[
            "calibrate",
            "accel",
            "--input",
            s(rec),
            "--sensor",
            "12",
            "--out",
            s(&out),
        ],
        "sensor 12 is not in",
    );
    // Standing still for 3 s, then walking: one pose.
    fails_with(
        &[
            "calibrate",
            "accel",
            "--input",
            s(natural_recording()),
            "--sensor",
            "1",
            "--out",
            s(&out),
        ],
        "too few poses",
    );
    // Thresholds nothing meets.
    fails_with(
        &[
            "calibrate",
            "gyro",
            "--input",
            s(rec),
            "--sensor",
            "0",
            "--out",
            s(&out),
            "--gyro-sd",
            "0.01",
        ],
        "no still stretches found",
    );
    let junk = dir().join("junk.bin");
    std::fs::write(&junk, b"not bridge bytes at all").unwrap();
    fails_with(
        &[
            "calibrate",
            "gyro",
            "--input",
            s(&junk),
            "--sensor",
            "0",
            "--out",
            s(&out),
        ],
        "sensors present: none",
    );
    fails_with(
        &[
            "calibrate",
            "gyro",
            "--input",
            "/nonexistent/x.mcap",
            "--sensor",
            "0",
            "--out",
            s(&out),
        ],
        "/nonexistent/x.mcap",
    );
    // A file at --out that is not a calibration set is left alone.
    let bad = dir().join("bad.toml");
    std::fs::write(&bad, "this is = = not toml").unwrap();
    fails_with(
        &[
            "calibrate",
            "gyro",
            "--input",
            s(rec),
            "--sensor",
            "0",
            "--out",
            s(&bad),
        ],
        "not a calibration file",
    );
    assert_eq!(
        std::fs::read_to_string(&bad).unwrap(),
        "this is = = not toml"
    );
    assert!(!out.exists());
}
/// `tier2 simulate --calibrated`'s in-memory procedure gives what the command gives, kind by
/// kind through the calibration file.
#[test]
fn in_memory_calibration_matches_the_command() {
    let rec = calibration_recording();
    let out = dir().join("calib_in_memory.toml");
    let _ = std::fs::remove_file(&out);
    for kind in [
        CalibrateKind::Accel,
        CalibrateKind::Gyro,
        CalibrateKind::Compass,
    ] {
        calibrate_lib(kind, rec, 3, &out);
    }
    let (packets, _) = tier2_tools::calibrate::read_packets(rec).unwrap();
    let set = tier2_tools::calibrate::calibrate_set(&packets, [3]).unwrap();
    let id = SensorId::new(3).unwrap();
    assert_eq!(set.get(id), load_set(&out).get(id));
    assert_ne!(set.get(id), Some(&SensorCalibration::datasheet(id)));
}
