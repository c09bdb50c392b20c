//! The quaternion filter on synthetic data with exact truth: start-up from any pose, tracking,
//! pitch through ±90° and over, magnetic disturbances short and long, gyro bias at rest and in
//! motion, and refused samples.

use fusion::{
    CompassEmulator, CompassEmulatorConfig, ImuSample, OrientationEstimator, QuaternionConfig,
    QuaternionFilter, SampleError,
};
use nalgebra::{UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Specific force of a still board in ENU, m/s².
const GRAVITY: [f32; 3] = [0.0, 0.0, 9.81];
/// Earth's field in ENU, µT: 48 µT, dip 65° (docs/frames.md).
const FIELD: [f32; 3] = [0.0, 20.3, -43.5];

/// A board with exact truth, producing samples with optional gyro bias and noise.
struct Board {
    q: UnitQuaternion<f32>,
    bias: Vector3<f32>,
    noise: f32,
    /// Extra field in ENU, µT (a disturbance).
    disturbance: Vector3<f32>,
    field_scale: f32,
    rng: ChaCha8Rng,
}

impl Board {
    fn new(q: UnitQuaternion<f32>) -> Board {
        Board {
            q,
            bias: Vector3::zeros(),
            noise: 0.0,
            disturbance: Vector3::zeros(),
            field_scale: 1.0,
            rng: ChaCha8Rng::seed_from_u64(9),
        }
    }

    fn n(&mut self) -> f32 {
        if self.noise == 0.0 {
            0.0
        } else {
            self.rng.gen_range(-self.noise..self.noise)
        }
    }

    /// Turn at `w` (board axes, rad/s) for `dt` and return the sample measured.
    fn step(&mut self, w: Vector3<f32>, dt: f32) -> ImuSample {
        self.q *= UnitQuaternion::from_scaled_axis(w * dt);
        let inv = self.q.inverse();
        let a = inv * Vector3::from(GRAVITY);
        let m = inv * (Vector3::from(FIELD) * self.field_scale + self.disturbance);
        let g = w + self.bias;
        ImuSample {
            dt,
            gyro: [
                g.x + 0.01 * self.n(),
                g.y + 0.01 * self.n(),
                g.z + 0.01 * self.n(),
            ],
            accel: [
                a.x + 0.05 * self.n(),
                a.y + 0.05 * self.n(),
                a.z + 0.05 * self.n(),
            ],
            compass: None,
            mag: Some([
                m.x + 0.3 * self.n(),
                m.y + 0.3 * self.n(),
                m.z + 0.3 * self.n(),
            ]),
        }
    }
}

fn error_deg(f: &QuaternionFilter, truth: &UnitQuaternion<f32>) -> f32 {
    (f.orientation() * truth.inverse()).angle().to_degrees()
}

/// Deterministic "arbitrary" poses, including upside down and pitch ±90°.
fn poses() -> Vec<UnitQuaternion<f32>> {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut v: Vec<UnitQuaternion<f32>> = (0..20)
        .map(|_| {
            let axis = Vector3::new(
                rng.gen_range(-1.0f32..1.0),
                rng.gen_range(-1.0f32..1.0),
                rng.gen_range(-1.0f32..1.0),
            );
            UnitQuaternion::from_scaled_axis(axis.normalize() * rng.gen_range(0.0..3.1))
        })
        .collect();
    v.push(UnitQuaternion::from_euler_angles(
        std::f32::consts::PI,
        0.0,
        0.0,
    ));
    v.push(UnitQuaternion::from_euler_angles(
        0.0,
        std::f32::consts::FRAC_PI_2,
        1.0,
    ));
    v.push(UnitQuaternion::from_euler_angles(
        0.0,
        -std::f32::consts::FRAC_PI_2,
        -2.0,
    ));
    v
}

#[test]
fn converges_from_any_pose_within_two_seconds() {
    for (i, pose) in poses().into_iter().enumerate() {
        let mut board = Board::new(pose);
        board.noise = 1.0;
        let mut f = QuaternionFilter::default();
        let dt = 0.01;
        for _ in 0..200 {
            f.update(&board.step(Vector3::zeros(), dt)).unwrap();
        }
        let e = error_deg(&f, &board.q);
        assert!(e < 1.0, "pose {i}: error {e:.3}° after 2 s");
    }
}

#[test]
fn converges_from_any_pose_while_turning() {
    // Start-up during motion (2 rad/s about a tilted axis): within 3 s.
    for (i, pose) in poses().into_iter().enumerate() {
        let mut board = Board::new(pose);
        let mut f = QuaternionFilter::default();
        let w = Vector3::new(0.5, -1.0, 1.5);
        for _ in 0..300 {
            f.update(&board.step(w, 0.01)).unwrap();
        }
        let e = error_deg(&f, &board.q);
        assert!(e < 1.5, "pose {i}: error {e:.3}° after 3 s of turning");
    }
}

#[test]
fn tracks_a_synthetic_rotation() {
    let mut board = Board::new(UnitQuaternion::from_euler_angles(0.3, -0.2, 1.0));
    board.noise = 1.0;
    let mut f = QuaternionFilter::default();
    let dt = 1.0 / 285.7;
    let mut worst = 0.0f32;
    for i in 0..(60.0 / dt) as usize {
        let t = i as f32 * dt;
        let w = Vector3::new(
            3.0 * (0.7 * t).sin(),
            2.0 * (1.3 * t).cos(),
            1.5 * (0.4 * t).sin(),
        );
        f.update(&board.step(w, dt)).unwrap();
        if t > 2.0 {
            worst = worst.max(error_deg(&f, &board.q));
        }
    }
    assert!(
        worst < 1.0,
        "worst error {worst:.3}° while turning at up to 3 rad/s"
    );
}

#[test]
fn pitch_straight_up_and_over_without_degradation() {
    // Nose up (FLU ω_y < 0) through +90°, over the top, down through −90°, around four times,
    // about a heading of 40°.
    let start = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 50f32.to_radians());
    let mut board = Board::new(start);
    board.noise = 1.0;
    let mut f = QuaternionFilter::default();
    let dt = 0.005;
    for _ in 0..400 {
        f.update(&board.step(Vector3::zeros(), dt)).unwrap();
    }
    let (mut near_vertical, mut elsewhere) = (0.0f32, 0.0f32);
    let mut seen_vertical = 0;
    let w = Vector3::new(0.0, -0.6, 0.0);
    for _ in 0..(4.0 * std::f32::consts::TAU / 0.6 / dt) as usize {
        f.update(&board.step(w, dt)).unwrap();
        let e = error_deg(&f, &board.q);
        let x_up = (board.q * Vector3::x()).z;
        if x_up.abs() > 10f32.to_radians().cos() {
            near_vertical = near_vertical.max(e);
            seen_vertical += 1;
        } else {
            elsewhere = elsewhere.max(e);
        }
    }
    assert!(seen_vertical > 100);
    assert!(
        near_vertical < 1.0 && elsewhere < 1.0,
        "max error {near_vertical:.3}° within 10° of vertical, {elsewhere:.3}° elsewhere"
    );
    assert!(
        near_vertical <= elsewhere + 0.25,
        "degrades at vertical: {near_vertical:.3}° vs {elsewhere:.3}°"
    );
}

/// Turn slowly about the vertical with a disturbance in ENU from 20 s to 40 s; returns the
/// largest heading error during and after it and whether it was flagged.
fn disturbance_run(config: QuaternionConfig) -> (f32, bool) {
    let mut board = Board::new(UnitQuaternion::from_euler_angles(0.2, 0.1, 0.0));
    board.noise = 1.0;
    let mut f = QuaternionFilter::new(config).unwrap();
    let dt = 0.01;
    let mut worst = 0.0f32;
    let mut flagged = false;
    for i in 0..6000 {
        let t = i as f32 * dt;
        board.disturbance = if (20.0..40.0).contains(&t) {
            Vector3::new(25.0, 0.0, 0.0)
        } else {
            Vector3::zeros()
        };
        let w = board.q.inverse() * Vector3::new(0.0, 0.0, 0.3 * (0.2 * t).sin());
        f.update(&board.step(w, dt)).unwrap();
        if t > 20.0 {
            worst = worst.max(error_deg(&f, &board.q));
            flagged |= f.mag_disturbed();
        }
    }
    (worst, flagged)
}

#[test]
fn rejects_a_magnetic_disturbance() {
    let (with, flagged) = disturbance_run(QuaternionConfig::default());
    assert!(flagged, "a 25 µT disturbance was not detected");
    assert!(with < 1.0, "error {with:.3}° with rejection");
    // The same run with the checks disabled shows the disturbance is a real one.
    let (without, _) = disturbance_run(QuaternionConfig {
        mag_th_norm: 10.0,
        mag_th_dip_deg: 180.0,
        ..QuaternionConfig::default()
    });
    assert!(without > 10.0, "error {without:.3}° without rejection");
}

#[test]
fn accepts_a_new_homogeneous_field_after_a_while() {
    // A permanent 12 % stronger field (another room): rejected at first, then, after the board
    // has turned in it for mag_new_time, it becomes the reference and is used again.
    let config = QuaternionConfig::default();
    let mut board = Board::new(UnitQuaternion::identity());
    let mut f = QuaternionFilter::new(config).unwrap();
    let dt = 0.01;
    let mut first_disturbed = None;
    let mut last_disturbed = 0.0;
    for i in 0..6000 {
        let t = i as f32 * dt;
        if t >= 10.0 {
            board.field_scale = 1.12;
        }
        let w = Vector3::new(0.4 * (0.5 * t).sin(), 0.3, 0.5 * (0.3 * t).cos());
        f.update(&board.step(w, dt)).unwrap();
        if f.mag_disturbed() {
            first_disturbed.get_or_insert(t);
            last_disturbed = t;
        }
        assert!(
            error_deg(&f, &board.q) < 1.0,
            "t = {t:.2} s: error {:.3}°",
            error_deg(&f, &board.q)
        );
    }
    let first = first_disturbed.expect("field change not detected");
    assert!((10.0..10.5).contains(&first), "detected at {first:.2} s");
    assert!(
        last_disturbed < 10.0 + config.mag_new_time + 2.0,
        "still rejected at {last_disturbed:.2} s"
    );
}

#[test]
fn estimates_a_constant_gyro_bias_at_rest() {
    // Gyro noise 0.33 °/s rms per sample at 100 Hz; with the default random-walk model (the
    // bias may change by 0.5 °/s in 100 s) the estimate averages over about a second, so its
    // own noise is ≈ 0.03 °/s rms.
    let bias = Vector3::new(0.5, -0.3, 0.8).map(|d: f32| d.to_radians());
    let mut board = Board::new(UnitQuaternion::from_euler_angles(0.4, -0.7, 2.0));
    board.bias = bias;
    board.noise = 1.0;
    let mut f = QuaternionFilter::default();
    for _ in 0..2000 {
        f.update(&board.step(Vector3::zeros(), 0.01)).unwrap();
    }
    assert!(f.at_rest());
    let b = f.bias();
    for j in 0..3 {
        assert!(
            (b[j] - bias[j]).abs().to_degrees() < 0.05,
            "axis {j}: estimate {:.4} °/s, true {:.4} °/s",
            b[j].to_degrees(),
            bias[j].to_degrees()
        );
    }
    assert!(error_deg(&f, &board.q) < 0.5);
}

#[test]
fn estimates_the_observable_gyro_bias_in_motion_without_magnetometer() {
    // 6-axis, never at rest: the inclination corrections reveal the bias.
    let bias = Vector3::new(0.6, -0.4, 0.5).map(|d: f32| d.to_radians());
    let mut board = Board::new(UnitQuaternion::identity());
    board.bias = bias;
    let mut f = QuaternionFilter::default();
    let dt = 0.01;
    for i in 0..30_000 {
        let t = i as f32 * dt;
        let w = Vector3::new(0.5 * (0.21 * t).sin(), 0.4 * (0.13 * t).cos(), 0.3);
        let mut s = board.step(w, dt);
        s.mag = None;
        f.update(&s).unwrap();
        assert!(!f.at_rest());
    }
    let b = Vector3::from(f.bias());
    let err = (b - bias).norm().to_degrees();
    assert!(err < 0.15, "bias error {err:.3} °/s after 300 s of motion");
    // Inclination stays accurate (heading is free in 6-axis mode).
    let up_est = f.orientation().inverse() * Vector3::z();
    let up = board.q.inverse() * Vector3::z();
    assert!(up_est.angle(&up).to_degrees() < 0.5);
}

#[test]
fn six_axis_mode_keeps_inclination() {
    let mut board = Board::new(UnitQuaternion::from_euler_angles(-0.5, 0.8, 0.0));
    board.noise = 1.0;
    let mut f = QuaternionFilter::default();
    for i in 0..6000 {
        let t = i as f32 * 0.005;
        let w = Vector3::new(2.0 * (0.9 * t).sin(), 1.0 * (1.7 * t).cos(), 0.5);
        let mut s = board.step(w, 0.005);
        s.mag = None;
        f.update(&s).unwrap();
    }
    let up_est = f.orientation().inverse() * Vector3::z();
    let up = board.q.inverse() * Vector3::z();
    assert!(up_est.angle(&up).to_degrees() < 0.5);
    assert!(!f.mag_disturbed());
}

#[test]
fn refuses_bad_samples_without_changing_state() {
    let mut board = Board::new(UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3));
    board.noise = 1.0;
    let mut f = QuaternionFilter::default();
    for _ in 0..300 {
        f.update(&board.step(Vector3::new(0.1, 0.0, 0.2), 0.01))
            .unwrap();
    }
    let good = board.step(Vector3::new(0.1, 0.0, 0.2), 0.01);
    let bad: Vec<(ImuSample, SampleError)> = vec![
        (ImuSample { dt: 0.0, ..good }, SampleError::BadDt),
        (ImuSample { dt: -0.01, ..good }, SampleError::BadDt),
        (
            ImuSample {
                dt: f32::NAN,
                ..good
            },
            SampleError::BadDt,
        ),
        (
            ImuSample {
                dt: f32::INFINITY,
                ..good
            },
            SampleError::BadDt,
        ),
        (ImuSample { dt: 11.0, ..good }, SampleError::BadDt),
        (
            ImuSample {
                gyro: [f32::NAN, 0.0, 0.0],
                ..good
            },
            SampleError::BadGyro,
        ),
        (
            ImuSample {
                gyro: [0.0, f32::NEG_INFINITY, 0.0],
                ..good
            },
            SampleError::BadGyro,
        ),
        (
            ImuSample {
                gyro: [0.0, 0.0, 2000.0],
                ..good
            },
            SampleError::BadGyro,
        ),
        (
            ImuSample {
                accel: [0.0, f32::NAN, 9.8],
                ..good
            },
            SampleError::NonFiniteAccel,
        ),
        (
            ImuSample {
                accel: [f32::INFINITY, 0.0, 9.8],
                ..good
            },
            SampleError::NonFiniteAccel,
        ),
        (
            ImuSample {
                mag: Some([f32::NAN, 1.0, 1.0]),
                ..good
            },
            SampleError::NonFiniteMag,
        ),
        (
            ImuSample {
                mag: Some([1.0, 1.0, f32::INFINITY]),
                ..good
            },
            SampleError::NonFiniteMag,
        ),
    ];
    let before = f.clone();
    for (s, e) in &bad {
        assert_eq!(f.update(s), Err(*e), "{s:?}");
        assert_eq!(f.orientation(), before.orientation());
        assert_eq!(f.bias(), before.bias());
    }
    // The refused samples left no trace: the next good sample gives what it gives a filter that
    // never saw them.
    let mut reference = before.clone();
    reference.update(&good).unwrap();
    f.update(&good).unwrap();
    assert_eq!(f.orientation(), reference.orientation());
    assert_eq!(f.bias(), reference.bias());
}

#[test]
fn hostile_but_finite_samples_never_panic_and_stay_finite() {
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    let mut f = QuaternionFilter::default();
    let pick = |rng: &mut ChaCha8Rng| -> f32 {
        match rng.gen_range(0..6) {
            0 => 0.0,
            1 => f32::MAX,
            2 => -f32::MAX,
            3 => f32::MIN_POSITIVE,
            4 => rng.gen_range(-1e6..1e6),
            _ => rng.gen_range(-10.0..10.0),
        }
    };
    for _ in 0..20_000 {
        let s = ImuSample {
            dt: [1e-6, 0.01, 10.0, rng.gen_range(1e-4..1.0)][rng.gen_range(0..4)],
            gyro: [
                rng.gen_range(-1000.0..1000.0),
                rng.gen_range(-1000.0..1000.0),
                rng.gen_range(-1000.0..1000.0),
            ],
            accel: [pick(&mut rng), pick(&mut rng), pick(&mut rng)],
            compass: None,
            mag: if rng.gen_bool(0.8) {
                Some([pick(&mut rng), pick(&mut rng), pick(&mut rng)])
            } else {
                None
            },
        };
        let _ = f.update(&s);
        let q = f.orientation();
        assert!(q.coords.iter().all(|c| c.is_finite()), "{s:?} → {q:?}");
        assert!((q.norm() - 1.0).abs() < 1e-3);
    }
    // And it recovers: still data from a pose converge again.
    let mut board = Board::new(UnitQuaternion::from_euler_angles(0.5, 0.5, 0.5));
    f.reset();
    for _ in 0..300 {
        f.update(&board.step(Vector3::zeros(), 0.01)).unwrap();
    }
    assert!(error_deg(&f, &board.q) < 1.0);
}

#[test]
fn name_reset_and_config() {
    let mut f = QuaternionFilter::default();
    assert_eq!(f.name(), "quaternion");
    let mut board = Board::new(UnitQuaternion::from_euler_angles(0.5, 0.0, 0.0));
    f.update(&board.step(Vector3::zeros(), 0.01)).unwrap();
    f.reset();
    assert_eq!(f.orientation(), UnitQuaternion::identity());
    assert!(QuaternionFilter::new(QuaternionConfig {
        tau_acc: 0.0,
        ..QuaternionConfig::default()
    })
    .is_err());
    assert!(QuaternionFilter::new(QuaternionConfig {
        mag_rejection_factor: 0.5,
        ..QuaternionConfig::default()
    })
    .is_err());
    assert_eq!(f.config(), QuaternionConfig::default());
}

/// The garment's case: no raw field, HMC6343 words at 10 Hz in the frame the node chose
/// (level, or upright front when the limb points up or down).
fn with_compass(emulator: &mut CompassEmulator, s: ImuSample) -> ImuSample {
    let reading = emulator.step(s.dt, s.accel, s.mag.unwrap());
    ImuSample {
        compass: reading,
        mag: None,
        ..s
    }
}

#[test]
fn compass_words_give_heading_from_any_pose() {
    for (i, pose) in poses().into_iter().enumerate() {
        let mut board = Board::new(pose);
        let mut emulator = CompassEmulator::new(CompassEmulatorConfig::default());
        let mut f = QuaternionFilter::default();
        for _ in 0..300 {
            let s = with_compass(&mut emulator, board.step(Vector3::zeros(), 1.0 / 30.0));
            f.update(&s).unwrap();
        }
        let e = error_deg(&f, &board.q);
        // Words are 0.1° steps; ill-conditioned only within a few degrees of the frames' poles.
        assert!(e < 1.0, "pose {i}: error {e:.3}° after 10 s at 30 Hz");
    }
}

#[test]
fn compass_words_through_vertical_with_frame_switches() {
    // A limb swinging from hanging down to pointing up and back (pitch −80° … +80° and over),
    // at 30 Hz with 10 Hz words; the node switches frames at ±60°.
    let mut board = Board::new(UnitQuaternion::from_axis_angle(
        &Vector3::z_axis(),
        30f32.to_radians(),
    ));
    let mut emulator = CompassEmulator::new(CompassEmulatorConfig::default());
    let mut f = QuaternionFilter::default();
    let dt = 1.0 / 30.0;
    for _ in 0..150 {
        f.update(&with_compass(
            &mut emulator,
            board.step(Vector3::zeros(), dt),
        ))
        .unwrap();
    }
    let mut worst = 0.0f32;
    let mut frames = std::collections::HashSet::new();
    for i in 0..(120.0 / dt) as usize {
        let t = i as f32 * dt;
        let w = Vector3::new(0.0, -1.2 * (0.4 * t).cos(), 0.0);
        let s = with_compass(&mut emulator, board.step(w, dt));
        if let Some(c) = s.compass {
            frames.insert(format!("{:?}", c.frame));
        }
        f.update(&s).unwrap();
        worst = worst.max(error_deg(&f, &board.q));
    }
    assert!(frames.len() == 2, "frames used: {frames:?}");
    assert!(worst < 1.5, "worst error {worst:.3}° through the vertical");
}

/// Heading error of the estimate, degrees: the turn about the vertical between estimated and
/// true board x (or y when x is near vertical) projected on the horizontal.
fn heading_error_deg(f: &QuaternionFilter, truth: &UnitQuaternion<f32>) -> f32 {
    let axis = if (truth * Vector3::x()).z.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let (e, t) = (f.orientation() * axis, truth * axis);
    let d = e.y.atan2(e.x) - t.y.atan2(t.x);
    d.sin().atan2(d.cos()).to_degrees()
}

/// A compass whose tilt is wrong by `tilt_deg` (its accelerometer reads gravity turned about
/// the board's x axis, as under its internal bias or a sideways acceleration), feeding a filter
/// whose own inclination is exact (a calibrated ADXL345): the heading error after 30 s.
fn tilted_compass_heading_error(dip_correction: bool, tilt_deg: f32) -> f32 {
    let pose = UnitQuaternion::from_euler_angles(0.1, 0.2, 0.7);
    let mut board = Board::new(pose);
    let mut emulator = CompassEmulator::new(CompassEmulatorConfig::default());
    let mut f = QuaternionFilter::new(QuaternionConfig {
        compass_inclination: false,
        compass_dip_correction: dip_correction,
        ..QuaternionConfig::default()
    })
    .unwrap();
    let tilt = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), tilt_deg.to_radians());
    let dt = 1.0 / 60.0;
    for _ in 0..(30.0 / dt) as usize {
        let s = board.step(Vector3::zeros(), dt);
        let compass_accel = tilt * Vector3::from(s.accel);
        let reading = emulator.step(dt, compass_accel.into(), s.mag.unwrap());
        f.update(&ImuSample {
            compass: reading,
            mag: None,
            ..s
        })
        .unwrap();
    }
    heading_error_deg(&f, &board.q)
}

#[test]
fn compass_tilt_errors_cancel_with_the_site_dip() {
    // A 3° tilt error turns a compass' heading by about 3° · tan 65° ≈ 6.4° at dip 65°; the
    // north recovered from its east axis with our exact tilt and the site dip has none of it.
    let plain = tilted_compass_heading_error(false, 3.0);
    let recovered = tilted_compass_heading_error(true, 3.0);
    println!(
        "heading error with a 3° compass tilt error: {plain:.2}° plain, {recovered:.2}° recovered"
    );
    assert!(
        (4.0..9.0).contains(&plain.abs()),
        "the compass' own north is off by {plain:.2}°"
    );
    assert!(
        recovered.abs() < 0.3,
        "recovered north off by {recovered:.2}°"
    );
}

#[test]
fn vertical_gyro_bias_is_estimated_from_compass_headings_in_motion() {
    // A level board turning back and forth about the vertical, never at rest: the inclination
    // corrections see nothing of a bias about board z, only the heading corrections do.
    let bias = Vector3::new(0.3, -0.2, 1.5).map(|d: f32| d.to_radians());
    let run = |heading_bias: bool| {
        let mut board = Board::new(UnitQuaternion::from_euler_angles(0.0, 0.0, 0.3));
        board.bias = bias;
        let mut emulator = CompassEmulator::new(CompassEmulatorConfig::default());
        let mut f = QuaternionFilter::new(QuaternionConfig {
            compass_inclination: false,
            heading_bias,
            ..QuaternionConfig::default()
        })
        .unwrap();
        let dt = 1.0 / 60.0;
        let mut late = (0.0f32, 0u32);
        for i in 0..(240.0 / dt) as usize {
            let t = i as f32 * dt;
            let w = Vector3::new(0.0, 0.0, 0.6 * (0.3 * t).sin());
            let s = with_compass(&mut emulator, board.step(w, dt));
            f.update(&s).unwrap();
            assert!(!f.at_rest());
            if t > 180.0 {
                late.0 += heading_error_deg(&f, &board.q).powi(2);
                late.1 += 1;
            }
        }
        let b = Vector3::from(f.bias());
        (
            (b.z - bias.z).abs().to_degrees(),
            (late.0 / late.1 as f32).sqrt(),
        )
    };
    let (with_err, with_rms) = run(true);
    let (without_err, without_rms) = run(false);
    println!(
        "vertical bias error {with_err:.3} °/s, heading rms {with_rms:.2}° (without: \
         {without_err:.3} °/s, {without_rms:.2}°)"
    );
    assert!(
        with_err < 0.2,
        "vertical bias error {with_err:.3} °/s with heading measurements"
    );
    assert!(
        without_err > 0.5,
        "without them it should stay unobserved: {without_err:.3} °/s"
    );
    assert!(
        with_rms < 0.5 * without_rms,
        "heading rms {with_rms:.2}° with, {without_rms:.2}° without"
    );
}
