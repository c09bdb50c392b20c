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
fn fits_and_metrics_refuse_garbage_and_stay_finite_on_the_rest() {
    let mut r = ChaCha8Rng::seed_from_u64(7);
    let (mut fitted, mut refused) = (0, 0);
    for _ in 0..300 {
        let n = r.gen_range(0..40);
        let still: Vec<[f64; 3]> = (0..n)
            .map(|_| v3(&mut r, 500.0).map(|v| v as f64))
            .collect();
        let finite = still.iter().flatten().all(|v| v.is_finite());
        for fit in [
            AccelCalibration::fit_6(&still),
            AccelCalibration::fit_9(&still),
        ] {
            match fit {
                Ok(c) => {
                    fitted += 1;
                    assert!(finite && n >= 6, "fitted {n} samples, finite {finite}");
                    let all = c.sensitivity_mg.iter().chain(&c.offset_mg);
                    assert!(all.clone().all(|v| v.is_finite()), "{c:?}");
                }
                Err(_) => refused += 1,
            }
        }
        match AccelCalibration::DATASHEET.magnitude_stats(&still) {
            None => assert_eq!(n, 0),
            Some(m) if finite => {
                assert!(
                    m.min.is_finite() && m.max.is_finite() && m.mean.is_finite(),
                    "{m:?}"
                );
                assert!(m.min <= m.mean && m.mean <= m.max, "{m:?}");
            }
            Some(_) => {}
        }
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
        if let Ok(m) = CompassMisalignment::fit(&pairs) {
            assert!(m.pitch.is_finite() && m.roll.is_finite(), "{m:?}");
            assert!(pairs.iter().all(|(a, _)| a.iter().all(|v| v.is_finite())));
        }
        let (u, v) = (v3(&mut r, 2.0), v3(&mut r, 2.0));
        match error_angle(u, v) {
            Some(e) => assert!((0.0..=core::f32::consts::PI + 1e-6).contains(&e), "{e}"),
            None => assert!(
                !u.iter().chain(&v).all(|x| x.is_finite())
                    || u.iter().all(|x| *x == 0.0)
                    || v.iter().all(|x| *x == 0.0)
                    || u.iter().chain(&v).any(|x| x.abs() > 1e18),
                "{u:?} {v:?} refused"
            ),
        }
        let q = |r: &mut ChaCha8Rng| v3(r, 1.0).map(|v| v as f64);
        let (a, b) = (q(&mut r), q(&mut r));
        assert!(
            orientation_error_wxyz([a[0], a[1], a[2], 0.5], [b[0], b[1], b[2], f64::NAN]).is_none(),
            "a NaN truth has no error"
        );
        let (acc, mag) = (v3(&mut r, 20.0), v3(&mut r, 60.0));
        if let Some(h) = fusion::compass::tilt_compensate(acc, mag, CompassFrame::UprightFront) {
            assert!(acc.iter().chain(&mag).all(|x| x.is_finite()));
            assert!((0.0..core::f32::consts::TAU).contains(&h.heading), "{h:?}");
            assert!(h.pitch.is_finite() && h.roll.is_finite(), "{h:?}");
        }
    }
    // The garbage is mixed: some sets fit, most are refused.
    assert!(
        fitted > 0 && refused > fitted,
        "fitted {fitted}, refused {refused}"
    );
}
