//! Nothing a caller sends may panic or poison a filter: NaN/inf/huge/zero inputs are refused
//! or absorbed, and every estimate stays a finite unit quaternion.

use fusion::calibration::{AccelCalibration, CompassMisalignment};
use fusion::metrics::{error_angle, orientation_error_wxyz};
use fusion::{
    CompassEmulatorConfig, CompassReading, GyroMapping, ImuSample, KalmanConfig,
    OrientationEstimator, ThesisConfig, ThesisFilter, WithCompassEmulation,
};
use protocol::{CompassFrame, CompassWords};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const SPECIAL: [f32; 10] = [
    f32::NAN,
    f32::INFINITY,
    f32::NEG_INFINITY,
    0.0,
    -0.0,
    1e-30,
    1e30,
    f32::MAX,
    f32::MIN_POSITIVE,
    -1e6,
];

fn value(r: &mut ChaCha8Rng, scale: f32) -> f32 {
    if r.gen_bool(0.2) {
        SPECIAL[r.gen_range(0..SPECIAL.len())]
    } else {
        r.gen_range(-scale..scale)
    }
}

fn v3(r: &mut ChaCha8Rng, scale: f32) -> [f32; 3] {
    [value(r, scale), value(r, scale), value(r, scale)]
}

fn sample(r: &mut ChaCha8Rng) -> ImuSample {
    let frames = [
        CompassFrame::Level,
        CompassFrame::UprightFront,
        CompassFrame::UprightSideways,
    ];
    ImuSample {
        dt: if r.gen_bool(0.8) {
            r.gen_range(0.001..0.1)
        } else {
            value(r, 20.0)
        },
        gyro: v3(r, 30.0),
        accel: v3(r, 20.0),
        compass: r.gen_bool(0.2).then(|| CompassReading {
            words: CompassWords {
                heading: if r.gen_bool(0.9) {
                    r.gen_range(0..=3600)
                } else {
                    r.gen()
                },
                pitch: if r.gen_bool(0.9) {
                    r.gen_range(-900..=900)
                } else {
                    r.gen()
                },
                roll: if r.gen_bool(0.9) {
                    r.gen_range(-1800..=1800)
                } else {
                    r.gen()
                },
            },
            frame: frames[r.gen_range(0..3)],
        }),
        mag: r.gen_bool(0.7).then(|| v3(r, 60.0)),
    }
}

fn finite_unit(e: &dyn OrientationEstimator) -> bool {
    let q = e.orientation();
    q.coords.iter().all(|c| c.is_finite()) && (q.norm() - 1.0).abs() < 1e-3
}

#[test]
fn filters_survive_hostile_samples() {
    let mut r = ChaCha8Rng::seed_from_u64(99);
    let mut estimators: Vec<Box<dyn OrientationEstimator>> = Vec::new();
    for mapping in [GyroMapping::Thesis, GyroMapping::ExactZyx] {
        for kalman in [
            None,
            Some(KalmanConfig::DEFAULT),
            Some(KalmanConfig::with_ratio(1e6)),
        ] {
            let c = ThesisConfig { mapping, kalman };
            estimators.push(Box::new(ThesisFilter::new(c).unwrap()));
            estimators.push(Box::new(WithCompassEmulation::new(
                ThesisFilter::new(c).unwrap(),
                CompassEmulatorConfig::default(),
            )));
        }
    }
    let (mut ok, mut refused) = (0, 0);
    for _ in 0..20_000 {
        let s = sample(&mut r);
        for e in estimators.iter_mut() {
            match e.update(&s) {
                Ok(()) => ok += 1,
                Err(_) => refused += 1,
            }
            assert!(finite_unit(e.as_ref()), "{} after {s:?}", e.name());
            let a = e.heading_pitch_roll().angles;
            assert!(a.heading.is_finite() && a.pitch.is_finite() && a.roll.is_finite());
            assert!(e.limb_vector().iter().all(|v| v.is_finite()));
        }
    }
    println!("accepted {ok}, refused {refused}");
    assert!(ok > 0 && refused > 0);
}

#[test]
fn fits_and_metrics_survive_garbage() {
    let mut r = ChaCha8Rng::seed_from_u64(7);
    for _ in 0..300 {
        let n = r.gen_range(0..40);
        let still: Vec<[f64; 3]> = (0..n)
            .map(|_| v3(&mut r, 500.0).map(|v| v as f64))
            .collect();
        let _ = AccelCalibration::fit_6(&still);
        let _ = AccelCalibration::fit_9(&still);
        let _ = AccelCalibration::DATASHEET.magnitude_stats(&still);
        let pairs: Vec<([f32; 3], CompassWords)> = (0..n)
            .map(|_| {
                (
                    v3(&mut r, 20.0),
                    CompassWords {
                        heading: r.gen(),
                        pitch: r.gen(),
                        roll: r.gen(),
                    },
                )
            })
            .collect();
        let _ = CompassMisalignment::fit(&pairs);
        let _ = error_angle(v3(&mut r, 2.0), v3(&mut r, 2.0));
        let q = |r: &mut ChaCha8Rng| v3(r, 1.0).map(|v| v as f64);
        let (a, b) = (q(&mut r), q(&mut r));
        let _ = orientation_error_wxyz([a[0], a[1], a[2], 0.5], [b[0], b[1], b[2], f64::NAN]);
        let _ = fusion::compass::tilt_compensate(
            v3(&mut r, 20.0),
            v3(&mut r, 60.0),
            CompassFrame::UprightFront,
        );
    }
}
