//! The offline tools (issue 7): `tier2 calibrate` recovers the simulated boards' parameters
//! (asserted on the values the library returns; a few runs through the command line), `tier2 export bvh` round-trips through a BVH parser and its
//! forward kinematics reproduce the CSV's joints, `tier2 plot` writes valid SVG figures, and
//! bad input gives errors that name the problem (never a panic).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use fusion::body::BodyDimensions;
use fusion::calibration::procedure::{GyroFit, KeptSensitivity, KindFit, SensitivityOutcome};
use fusion::calibration::{AccelCalibration, CalibrationSet, SensorCalibration};
use protocol::SensorId;
use sim_bus::calibration_poses::CalibrationPoses;
use sim_bus::{Garment, GarmentConfig};
use tier2_tools::calibrate::{CalibrateKind, CalibrateOptions, CalibrationReport};

mod common;
use common::{ok, s, tier2};

fn dir() -> PathBuf {
    common::scratch_dir("tools")
}

const CAL_SEED: u64 = 11;
const NATURAL_SEED: u64 = 4;

/// Fails without a panic (exit code 101 is Rust's panic), with `needle` in the message.
fn fails_with(args: &[&str], needle: &str) {
    let out = tier2(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "tier2 {args:?} succeeded");
    assert_ne!(
        out.status.code(),
        Some(101),
        "tier2 {args:?} panicked: {err}"
    );
    assert!(
        err.contains(needle),
        "tier2 {args:?}: {err:?} lacks {needle:?}"
    );
}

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

/// 72 s of the calibration poses (all nine boards), simulated once.
fn calibration_recording() -> &'static Path {
    static P: OnceLock<PathBuf> = OnceLock::new();
    P.get_or_init(|| {
        let p = dir().join("poses.mcap");
        let seed = CAL_SEED.to_string();
        ok(&[
            "simulate",
            "--motion",
            "calibration-poses",
            "--duration",
            "72",
            "--seed",
            &seed,
            "--out",
            s(&p),
            "--json",
        ]);
        p
    })
}

/// 5 s of natural motion, simulated once. The boards square (the garment still calibrated on
/// its wearer): `export --truth` takes the truth's boards as the configuration sews them.
fn natural_recording() -> &'static Path {
    static P: OnceLock<PathBuf> = OnceLock::new();
    P.get_or_init(|| {
        let p = dir().join("natural.mcap");
        let seed = NATURAL_SEED.to_string();
        ok(&[
            "simulate",
            "--mounting",
            "nominal",
            "--duration",
            "5",
            "--seed",
            &seed,
            "--out",
            s(&p),
            "--json",
        ]);
        p
    })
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
        tier2_daemon::commands::replay::mcap_raw_chunks(rec, &std::fs::read(rec).unwrap()).unwrap();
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

/// A parsed joint: name, parent, offset, channel count, end site offset.
type BvhJoint = (String, Option<usize>, [f64; 3], usize, Option<[f64; 3]>);

/// A small BVH parser: joints, frames.
#[derive(Debug)]
struct Bvh {
    joints: Vec<BvhJoint>,
    frame_time: f64,
    frames: Vec<Vec<f64>>,
}

fn parse_bvh(text: &str) -> Bvh {
    let mut tokens = text.split_whitespace().peekable();
    assert_eq!(tokens.next(), Some("HIERARCHY"));
    let mut joints: Vec<BvhJoint> = Vec::new();
    let mut stack: Vec<Option<usize>> = Vec::new(); // joint index per open brace (None: end site)
    let num = |t: Option<&str>| -> f64 { t.unwrap().parse().unwrap() };
    loop {
        let t = tokens.next().expect("unexpected end of HIERARCHY");
        match t {
            "ROOT" | "JOINT" => {
                let name = tokens.next().unwrap().to_string();
                let parent = stack.iter().rev().find_map(|s| *s);
                assert_eq!(
                    t == "ROOT",
                    parent.is_none(),
                    "{name}: ROOT must be outermost"
                );
                joints.push((name, parent, [0.0; 3], 0, None));
                assert_eq!(tokens.next(), Some("{"));
                stack.push(Some(joints.len() - 1));
            }
            "End" => {
                assert_eq!(tokens.next(), Some("Site"));
                assert_eq!(tokens.next(), Some("{"));
                stack.push(None);
            }
            "OFFSET" => {
                let v = [num(tokens.next()), num(tokens.next()), num(tokens.next())];
                match stack.last().unwrap() {
                    Some(j) => joints[*j].2 = v,
                    None => {
                        let owner = stack.iter().rev().find_map(|s| *s).unwrap();
                        joints[owner].4 = Some(v);
                    }
                }
            }
            "CHANNELS" => {
                let n = num(tokens.next()) as usize;
                let names: Vec<&str> = (0..n).map(|_| tokens.next().unwrap()).collect();
                let rot = &names[n - 3..];
                assert_eq!(rot, ["Zrotation", "Xrotation", "Yrotation"]);
                let j = stack.last().unwrap().unwrap();
                joints[j].3 = n;
            }
            "}" => {
                stack.pop().unwrap();
                if stack.is_empty() {
                    break;
                }
            }
            other => panic!("unexpected token {other:?} in HIERARCHY"),
        }
    }
    assert_eq!(tokens.next(), Some("MOTION"));
    assert_eq!(tokens.next(), Some("Frames:"));
    let n = num(tokens.next()) as usize;
    assert_eq!(tokens.next(), Some("Frame"));
    assert_eq!(tokens.next(), Some("Time:"));
    let frame_time = num(tokens.next());
    let per_frame: usize = joints.iter().map(|j| j.3).sum();
    let values: Vec<f64> = tokens.map(|t| t.parse().unwrap()).collect();
    assert_eq!(
        values.len(),
        n * per_frame,
        "MOTION holds {n} frames of {per_frame} values"
    );
    Bvh {
        joints,
        frame_time,
        frames: values.chunks(per_frame).map(|c| c.to_vec()).collect(),
    }
}

type M3 = [[f64; 3]; 3];

fn mul(a: &M3, b: &M3) -> M3 {
    let mut m = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    m
}

fn apply(a: &M3, v: [f64; 3]) -> [f64; 3] {
    core::array::from_fn(|i| (0..3).map(|k| a[i][k] * v[k]).sum())
}

fn rot(axis: usize, deg: f64) -> M3 {
    let (s, c) = deg.to_radians().sin_cos();
    match axis {
        0 => [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]],
        1 => [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]],
        _ => [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]],
    }
}

/// World positions of every joint and end site (by joint name; end sites as `NAME/end`).
fn forward_kinematics(bvh: &Bvh, frame: &[f64]) -> BTreeMap<String, [f64; 3]> {
    let mut world: Vec<(M3, [f64; 3])> = Vec::new();
    let mut out = BTreeMap::new();
    let mut i = 0;
    for (name, parent, offset, channels, end) in &bvh.joints {
        let (pos, zxy) = if *channels == 6 {
            let p = [frame[i], frame[i + 1], frame[i + 2]];
            (p, &frame[i + 3..i + 6])
        } else {
            let (r, p) = &world[parent.unwrap()];
            let o = apply(r, *offset);
            ([p[0] + o[0], p[1] + o[1], p[2] + o[2]], &frame[i..i + 3])
        };
        i += channels;
        let local = mul(&mul(&rot(2, zxy[0]), &rot(0, zxy[1])), &rot(1, zxy[2]));
        let r = match parent {
            Some(p) => mul(&world[*p].0, &local),
            None => local,
        };
        if let Some(e) = end {
            let o = apply(&r, *e);
            out.insert(
                format!("{name}/end"),
                [pos[0] + o[0], pos[1] + o[1], pos[2] + o[2]],
            );
        }
        out.insert(name.clone(), pos);
        world.push((r, pos));
    }
    out
}

#[test]
fn bvh_round_trip_matches_the_configured_body_and_the_csv() {
    let rec = natural_recording();
    let d = BodyDimensions {
        torso_length: 0.52,
        torso_depth: 0.22,
        shoulder_width: 0.38,
        hip_width: 0.2,
        upper_arm: 0.31,
        forearm: 0.27,
        thigh: 0.45,
        shin: 0.41,
    };
    let suit = dir().join("body.toml");
    std::fs::write(
        &suit,
        format!(
            "[body]\ntorso_length = {}\ntorso_depth = {}\nshoulder_width = {}\nhip_width = {}\n\
             upper_arm = {}\nforearm = {}\nthigh = {}\nshin = {}\n",
            d.torso_length,
            d.torso_depth,
            d.shoulder_width,
            d.hip_width,
            d.upper_arm,
            d.forearm,
            d.thigh,
            d.shin
        ),
    )
    .unwrap();
    let bvh_path = dir().join("natural.bvh");
    let csv_path = dir().join("natural.csv");
    for (fmt, p) in [("bvh", &bvh_path), ("csv", &csv_path)] {
        ok(&["export", fmt, s(rec), "--out", s(p), "--config", s(&suit)]);
    }
    let bvh = parse_bvh(&std::fs::read_to_string(&bvh_path).unwrap());

    // Joints: the root, the neck and two per limb chain; nine carry a segment's rotation.
    let names: Vec<&str> = bvh.joints.iter().map(|j| j.0.as_str()).collect();
    assert_eq!(
        names,
        [
            "Pelvis",
            "Neck",
            "LeftShoulder",
            "LeftElbow",
            "RightShoulder",
            "RightElbow",
            "LeftHip",
            "LeftKnee",
            "RightHip",
            "RightKnee"
        ]
    );
    let by = |n: &str| bvh.joints.iter().find(|j| j.0 == n).unwrap();
    let len = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let close = |a: f64, b: f32| (a - f64::from(b)).abs() < 1e-5;
    assert!(close(len(by("Neck").2), d.torso_length));
    for side in ["Left", "Right"] {
        let sh = by(&format!("{side}Shoulder")).2;
        assert!(close(sh[0].abs(), d.shoulder_width / 2.0) && close(sh[1], d.torso_length));
        let hip = by(&format!("{side}Hip")).2;
        assert!(close(hip[0].abs(), d.hip_width / 2.0) && close(len([hip[1], hip[2], 0.0]), 0.0));
        assert!(close(len(by(&format!("{side}Elbow")).2), d.upper_arm));
        assert!(close(
            len(by(&format!("{side}Elbow")).4.unwrap()),
            d.forearm
        ));
        assert!(close(len(by(&format!("{side}Knee")).2), d.thigh));
        assert!(close(len(by(&format!("{side}Knee")).4.unwrap()), d.shin));
    }
    assert!(
        by("LeftShoulder").2[0] < 0.0,
        "the wearer's left is −X (west)"
    );

    // Frames: the garment's 60 Hz body frames, one CSV row per frame and segment.
    assert!(
        (1.0 / bvh.frame_time - 60.0).abs() < 1e-6,
        "{} fps",
        1.0 / bvh.frame_time
    );
    let csv = std::fs::read_to_string(&csv_path).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[..4], ["t_s", "segment", "sensor", "qw"]);
    assert!(header.iter().filter(|h| h.ends_with("_m")).count() == 6);
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), bvh.frames.len() * 9);
    assert!(bvh.frames.len() > 250, "{} frames in 5 s", bvh.frames.len());

    // Forward kinematics of the BVH reproduce the CSV's joints: BVH (X, Y, Z) = (east, up,
    // −north), relative to the pelvis.
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (sj, sx, ej, ex) = (
        col("start_joint"),
        col("start_x_m"),
        col("end_joint"),
        col("end_x_m"),
    );
    let bvh_name = |csv: &str| -> &str {
        match csv {
            "neck" => "Neck",
            "left_shoulder" => "LeftShoulder",
            "left_elbow" => "LeftElbow",
            "left_wrist" => "LeftElbow/end",
            "right_shoulder" => "RightShoulder",
            "right_elbow" => "RightElbow",
            "right_wrist" => "RightElbow/end",
            "left_hip" => "LeftHip",
            "left_knee" => "LeftKnee",
            "left_ankle" => "LeftKnee/end",
            "right_hip" => "RightHip",
            "right_knee" => "RightKnee",
            "right_ankle" => "RightKnee/end",
            _ => "Pelvis",
        }
    };
    let mut worst = 0.0f64;
    for k in [0usize, bvh.frames.len() / 2, bvh.frames.len() - 1] {
        let fk = forward_kinematics(&bvh, &bvh.frames[k]);
        let frame_rows = &rows[k * 9..k * 9 + 9];
        let pelvis: Vec<f64> = frame_rows[0][sx..sx + 3]
            .iter()
            .map(|v| v.parse().unwrap())
            .collect();
        assert_eq!(frame_rows[0][sj], "pelvis");
        let root = fk["Pelvis"];
        for row in frame_rows {
            for (jcol, xcol) in [(sj, sx), (ej, ex)] {
                let p: Vec<f64> = row[xcol..xcol + 3]
                    .iter()
                    .map(|v| v.parse().unwrap())
                    .collect();
                let rel = [p[0] - pelvis[0], p[1] - pelvis[1], p[2] - pelvis[2]];
                let want = [rel[0], rel[2], -rel[1]];
                let got = fk[bvh_name(row[jcol])];
                let e = len([
                    got[0] - root[0] - want[0],
                    got[1] - root[1] - want[1],
                    got[2] - root[2] - want[2],
                ]);
                worst = worst.max(e);
            }
        }
    }
    println!("BVH forward kinematics vs CSV joints: worst {worst:.2e} m");
    assert!(worst < 2e-3, "BVH joints {worst} m from the CSV's");

    // The truth exports the same way, frame for frame.
    let truth_path = dir().join("natural_truth.bvh");
    ok(&[
        "export",
        "bvh",
        s(rec),
        "--out",
        s(&truth_path),
        "--config",
        s(&suit),
        "--truth",
    ]);
    let truth = parse_bvh(&std::fs::read_to_string(&truth_path).unwrap());
    assert_eq!(truth.joints.len(), bvh.joints.len());
    assert_eq!(truth.frames.len(), bvh.frames.len());
    // Standing still for the first seconds: estimate and truth agree on where the wrists are.
    let (a, b) = (
        forward_kinematics(&bvh, &bvh.frames[60]),
        forward_kinematics(&truth, &truth.frames[60]),
    );
    for j in ["LeftElbow/end", "RightElbow/end"] {
        let e = len([a[j][0] - b[j][0], a[j][1] - b[j][1], a[j][2] - b[j][2]]);
        assert!(e < 0.1, "{j}: estimate {e} m from truth");
    }
}

fn svg_size(path: &Path) -> (u32, u32) {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(
        text.trim_end().ends_with("</svg>"),
        "{} is cut short",
        path.display()
    );
    let start = text.find("<svg").expect("no <svg> root");
    let tag = &text[start..start + text[start..].find('>').unwrap()];
    let attr = |name: &str| -> u32 {
        let k = tag.find(&format!(" {name}=\"")).unwrap() + name.len() + 3;
        tag[k..k + tag[k..].find('"').unwrap()].parse().unwrap()
    };
    assert!(tag.contains("xmlns=\"http://www.w3.org/2000/svg\""));
    (attr("width"), attr("height"))
}

#[test]
fn plots_are_svg_figures_of_the_expected_size() {
    use tier2_tools::plot::{LIMB_FIGURE_SIZE, STICK_FIGURE_SIZE};
    let out = dir().join("figs");
    let listed = ok(&[
        "plot",
        s(natural_recording()),
        "--out",
        s(&out),
        "--at",
        "1.5,4",
    ]);
    let files: Vec<&str> = listed.lines().collect();
    assert_eq!(files.len(), 9 + 2, "{listed}");
    for f in &files {
        let p = Path::new(f);
        let size = svg_size(p);
        let text = std::fs::read_to_string(p).unwrap();
        if f.contains("limb_") {
            assert_eq!(size, LIMB_FIGURE_SIZE);
            // Estimate, truth and the error panel.
            assert!(text.contains("estimated") && text.contains("true"));
            assert!(text.contains("error angle"));
        } else {
            assert!(f.contains("stick_"));
            assert_eq!(size, STICK_FIGURE_SIZE);
            assert!(text.contains("truth") && text.contains("estimate"));
        }
        assert!(text.matches("<polyline").count() > 5, "{f} has no lines");
    }
    assert!(out.join("limb_left_forearm.svg").exists());
    assert!(out.join("stick_1.50s.svg").exists());

    // A recording without truth (a replay) plots the estimate only.
    let replayed = dir().join("replayed.mcap");
    ok(&["replay", s(natural_recording()), "--out", s(&replayed)]);
    let out2 = dir().join("figs_real");
    ok(&["plot", s(&replayed), "--out", s(&out2)]);
    let text = std::fs::read_to_string(out2.join("limb_torso.svg")).unwrap();
    assert!(text.contains("no truth recorded") && !text.contains("error angle"));
    assert_eq!(svg_size(&out2.join("limb_torso.svg")), LIMB_FIGURE_SIZE);
}

#[test]
fn export_and_plot_refuse_bad_recordings_without_panicking() {
    let junk = dir().join("junk.mcap");
    std::fs::write(&junk, b"garbage").unwrap();
    let out = dir().join("x.bvh");
    fails_with(
        &["export", "bvh", s(&junk), "--out", s(&out)],
        "not an MCAP recording",
    );
    fails_with(
        &["plot", s(&junk), "--out", s(&dir().join("f"))],
        "junk.mcap",
    );
    // A recording cut in half: what precedes the damage is used, or a clear error.
    let bytes = std::fs::read(natural_recording()).unwrap();
    let cut = dir().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let r = tier2(&["export", "csv", s(&cut), "--out", s(&dir().join("cut.csv"))]);
    assert_ne!(
        r.status.code(),
        Some(101),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    // The magic alone: no orientation channels.
    let empty = dir().join("empty.mcap");
    std::fs::write(&empty, &bytes[..8]).unwrap();
    fails_with(
        &["export", "bvh", s(&empty), "--out", s(&out)],
        "orientation",
    );
    // Truth only in simulations.
    let replayed = dir().join("replayed_for_truth.mcap");
    ok(&["replay", s(natural_recording()), "--out", s(&replayed)]);
    fails_with(
        &[
            "export",
            "csv",
            s(&replayed),
            "--out",
            s(&dir().join("t.csv")),
            "--truth",
        ],
        "only simulations record truth",
    );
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
