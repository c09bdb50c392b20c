//! The Kalman filter's lag-versus-noise trade-off (thesis fig. 4.7) and the measured sweep
//! that chose [`KalmanConfig::DEFAULT`]; also eq. 4.6 measured against the exact kinematics.

mod common;

use common::{rms_limb_error_deg, simulate, yardstick, Errors, Gauss};
use fusion::{
    CompassReading, GyroMapping, ImuSample, KalmanConfig, OrientationEstimator, ThesisConfig,
    ThesisFilter,
};
use protocol::{CompassFrame, CompassWords};

const RATIOS: [f32; 8] = [0.01, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0];

fn filter(kalman: Option<KalmanConfig>, mapping: GyroMapping) -> ThesisFilter {
    ThesisFilter::new(ThesisConfig { mapping, kalman }).unwrap()
}

fn words(heading_deg: f64) -> ImuSample {
    let mut s = ImuSample::gyro_only(1.0 / 60.0, [0.0; 3]);
    s.compass = Some(CompassReading {
        words: CompassWords {
            heading: (heading_deg.rem_euclid(360.0) * 10.0).round() as u16 % 3600,
            pitch: 0,
            roll: 0,
        },
        frame: CompassFrame::Level,
    });
    s
}

/// Fig. 4.7: a larger R/Q (the thesis varies P, the same knob seen from the other side) trusts
/// measurements less — more lag, less noise. Lag: samples behind a 1°/sample heading ramp;
/// noise: output rms over input rms on a still heading with 2° rms compass noise.
#[test]
fn kalman_tradeoff() {
    let mut report =
        String::from("\n  R/Q     K∞      lag [samples]  (1−K)/K   noise out/in  √(K/(2−K))\n");
    let mut rows = Vec::new();
    for ratio in RATIOS {
        let cfg = KalmanConfig::with_ratio(ratio);
        // Lag on a ramp, measured after 400 samples.
        let mut f = filter(Some(cfg), GyroMapping::Thesis);
        for k in 0..400 {
            f.update(&words(10.0 + k as f64 * 1.0)).unwrap();
        }
        let raw = f.raw(CompassFrame::Level).heading.to_degrees() as f64;
        let out = f.filtered(CompassFrame::Level).heading.to_degrees() as f64;
        let lag = (raw - out + 540.0).rem_euclid(360.0) - 180.0;
        // Noise on a still heading (same seed for every ratio).
        let mut g = Gauss::new(7);
        let mut f = filter(Some(cfg), GyroMapping::Thesis);
        let (mut sin, mut sout, mut n) = (0.0, 0.0, 0.0);
        for k in 0..4000 {
            let e = 2.0 * g.sample();
            f.update(&words(180.0 + e)).unwrap();
            if k >= 500 {
                let o = f.filtered(CompassFrame::Level).heading.to_degrees() as f64 - 180.0;
                sin += e * e;
                sout += o * o;
                n += 1.0;
            }
        }
        let noise = (sout / n).sqrt() / (sin / n).sqrt();
        let k = cfg.steady_state_gain() as f64;
        let theory = (1.0 - k) / k;
        let noise_theory = (k / (2.0 - k)).sqrt();
        report += &format!(
            "  {ratio:<7} {k:.4}  {lag:>12.3}  {theory:>9.3}  {noise:>12.3}  {noise_theory:>10.3}\n"
        );
        assert!(
            (lag - theory).abs() < 0.05 * theory + 0.02,
            "lag {lag} vs {theory}"
        );
        // The 0.1° word quantum adds a little white noise of its own; 10 % covers it.
        assert!(
            (noise - noise_theory).abs() < 0.1 * noise_theory,
            "{noise} vs {noise_theory}"
        );
        rows.push((lag, noise));
    }
    println!("{report}");
    for w in rows.windows(2) {
        assert!(w[1].0 > w[0].0, "lag must grow with R/Q: {rows:?}");
        assert!(w[1].1 < w[0].1, "noise must fall with R/Q: {rows:?}");
    }
    // The extremes: almost no filtering at R/Q = 0.01, heavy smoothing at 100.
    assert!(rows[0].1 > 0.95 && rows[RATIOS.len() - 1].1 < 0.25);
}

/// The sweep behind `KalmanConfig::DEFAULT`: RMS limb-vector error on the simulated yardstick
/// motion (60 Hz, 10 Hz compass, SENSORS.md-like errors) over R/Q, three seeds each.
#[test]
fn kalman_default_sweep() {
    let seeds = [1u64, 2, 3];
    let runs: Vec<_> = seeds
        .iter()
        .map(|s| simulate(yardstick(0.0), 30.0, 60.0, 10.0, Errors::default(), *s))
        .collect();
    let score = |k: Option<KalmanConfig>| -> f64 {
        runs.iter()
            .map(|r| rms_limb_error_deg(&mut filter(k, GyroMapping::Thesis), r, 60))
            .sum::<f64>()
            / runs.len() as f64
    };
    let none = score(None);
    println!(
        "\n  R/Q      RMS limb error [deg] (mean of {} seeds)",
        seeds.len()
    );
    println!("  no KF    {none:.3}");
    let mut best = (f32::NAN, f64::INFINITY);
    let mut table = Vec::new();
    for ratio in RATIOS {
        let e = score(Some(KalmanConfig::with_ratio(ratio)));
        println!("  {ratio:<8} {e:.3}");
        assert!(e.is_finite());
        if e < best.1 {
            best = (ratio, e);
        }
        table.push(e);
    }
    let default = score(Some(KalmanConfig::DEFAULT));
    let default_ratio = KalmanConfig::DEFAULT.r / KalmanConfig::DEFAULT.q;
    println!(
        "  default  {default:.3}  (R/Q = {default_ratio}); best R/Q {} at {:.3}",
        best.0, best.1
    );
    // The default is the sweep's best to within 2 %.
    assert!(
        default <= best.1 * 1.02,
        "default {default} vs best {best:?}"
    );
    // Heavy smoothing costs accuracy on a moving limb: the shape of fig. 4.7's lag.
    assert!(table[RATIOS.len() - 1] > best.1 * 1.5);
}

/// Eq. 4.6 against the exact ZYX rates, same data: identical at roll 0 (where they agree), and
/// the exact rates are better with the board rolled 45°, where eq. 4.6 splits a rotation by
/// cos²/sin² instead of cos/sin.
#[test]
fn thesis_mapping_against_exact_kinematics() {
    println!("\n  roll   eq. 4.6 [deg]   exact ZYX [deg]   (RMS limb error, no KF)");
    for roll in [0.0f32, 45.0] {
        let run = simulate(yardstick(roll), 30.0, 60.0, 10.0, Errors::default(), 11);
        let t = rms_limb_error_deg(&mut filter(None, GyroMapping::Thesis), &run, 60);
        let e = rms_limb_error_deg(&mut filter(None, GyroMapping::ExactZyx), &run, 60);
        println!("  {roll:<5}  {t:>12.3}   {e:>14.3}");
        assert!(t.is_finite() && e.is_finite());
        if roll == 45.0 {
            assert!(e < t, "exact {e} should beat eq. 4.6 {t} at roll 45°");
        } else {
            // Roll stays near 0 (compass noise only) and heading is still while pitched, so the
            // 1/cos(pitch) and tan(pitch) terms barely act: the two are close.
            assert!((e - t).abs() < 0.25 * t.max(e), "{t} vs {e}");
        }
    }
}
