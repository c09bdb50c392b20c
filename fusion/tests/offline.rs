//! The offline smoother (`fusion::quaternion::smooth`) on the garment's input: compass words at
//! 10 Hz, 60-Hz 10-bit gyros with a residual bias, no raw magnetometer (issue 18: "also for the
//! garment's compass words").

mod common;

use common::{rms_orientation_error_deg, simulate, yardstick, Errors};
use fusion::{ImuSample, OrientationEstimator, QuaternionFilter};
use nalgebra::UnitQuaternion;

#[test]
fn smoothing_compass_words_beats_the_causal_filter() {
    let mut rows = Vec::new();
    for seed in 1..=3 {
        let mut run = simulate(yardstick(20.0), 40.0, 60.0, 10.0, Errors::default(), seed);
        // The garment: compass words only.
        let samples: Vec<ImuSample> = run
            .samples
            .drain(..)
            .map(|s| ImuSample { mag: None, ..s })
            .collect();
        let mut f = QuaternionFilter::default();
        let online: Vec<_> = samples
            .iter()
            .map(|s| {
                f.update(s).unwrap();
                f.orientation()
            })
            .collect();
        let mut f = QuaternionFilter::default();
        let mut offline = vec![UnitQuaternion::identity(); samples.len()];
        fusion::quaternion::smooth(&mut f, &samples, &mut offline);
        // Skip the online filter's first 2 s of convergence for a fair comparison.
        let (on, off) = (
            rms_orientation_error_deg(&online, &run.truth, 120),
            rms_orientation_error_deg(&offline, &run.truth, 120),
        );
        println!("seed {seed}: online {on:.2}°, offline {off:.2}°");
        rows.push((on, off));
    }
    for (on, off) in rows {
        // Measured 0.70–0.72 × online.
        assert!(
            off < 0.85 * on,
            "offline {off:.2}° not clearly below online {on:.2}°"
        );
    }
}

#[test]
fn smoothing_an_empty_or_single_sample_recording() {
    let mut f = QuaternionFilter::default();
    fusion::quaternion::smooth(&mut f, &[], &mut []);
    let s = ImuSample {
        mag: Some([0.0, 20.0, -40.0]),
        ..ImuSample::gyro_only(0.01, [0.0; 3])
    };
    let mut out = [UnitQuaternion::identity(); 1];
    fusion::quaternion::smooth(&mut f, &[s], &mut out);
    assert!((out[0].norm() - 1.0).abs() < 1e-5);
}
