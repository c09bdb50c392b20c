//! Calibration of the garment on its wearer: with boards mounted crooked by up to 30°, the
//! N-pose, T-pose and functional step recover each board's rotation to its segment.
//! `cargo test -p tier2-daemon --release --test body -- --nocapture` prints the figures.
//! Measured (datasheet calibration, seeds 1–6): rms over the nine boards 0.80–1.60°, worst
//! board 2.82°; the N-pose alone 2.8–10.4° (its headings). With perfect chips the rms is 0.26°
//! (seed 1): what remains is the uncalibrated accelerometers' tilt in the N-pose's gravity.

use tier2_daemon::commands::simulate::body::{calibrate_on_wearer, BodyOptions, MountingChoice};
use tier2_daemon::commands::simulate::GarmentOptions;
use tier2_daemon::config::SuitConfig;

#[test]
fn mounting_rotations_are_recovered_over_seeds() {
    let mut worst_rms: f64 = 0.0;
    let mut worst: f64 = 0.0;
    let mut npose_rms: f64 = 0.0;
    for seed in 1..=6u64 {
        let body = BodyOptions {
            mounting: MountingChoice::Random,
            wearer_height_m: Some(1.55 + 0.08 * seed as f64),
        };
        let (a, truth) = calibrate_on_wearer(
            seed,
            &body,
            &GarmentOptions::default(),
            &SuitConfig::default(),
        )
        .unwrap();
        let err = |b2s: &[nalgebra::UnitQuaternion<f32>; 9]| -> Vec<f64> {
            (0..9)
                .map(|i| f64::from(b2s[i].angle_to(&truth[i]).to_degrees()))
                .collect()
        };
        let rms = |e: &[f64]| (e.iter().map(|v| v * v).sum::<f64>() / e.len() as f64).sqrt();
        let (f, n) = (err(&a.functional), err(&a.npose));
        println!(
            "seed {seed}: functional rms {:.2}° max {:.2}° ({f:.2?}); N-pose rms {:.2}°",
            rms(&f),
            f.iter().cloned().fold(0.0, f64::max),
            rms(&n)
        );
        worst_rms = worst_rms.max(rms(&f));
        worst = f.iter().cloned().fold(worst, f64::max);
        npose_rms = npose_rms.max(rms(&n));
    }
    println!("worst functional rms {worst_rms:.2}°, worst board {worst:.2}°, worst N-pose rms {npose_rms:.2}°");
    assert!(worst_rms < 2.4, "{worst_rms}");
    assert!(worst < 4.2, "{worst}");
    // The functional step is what gets below the N-pose's heading-limited figure.
    assert!(npose_rms > 2.0 * worst_rms);
}

#[test]
fn body_height_sets_the_proportions_and_measured_lengths_win() {
    let p = std::path::Path::new("suit.toml");
    let c = SuitConfig::parse("[body]\nheight = 1.60\nthigh = 0.41\n", p).unwrap();
    let from_height = fusion::body::BodyDimensions::from_height(1.60);
    assert_eq!(c.body.shin, from_height.shin);
    assert!((c.body.shin - 0.246 * 1.60).abs() < 1e-6);
    assert_eq!(c.body.thigh, 0.41);
    // Without a height, the 1.75 m defaults.
    let d = SuitConfig::parse("[body]\nshin = 0.40\n", p).unwrap();
    assert_eq!(
        d.body.upper_arm,
        fusion::body::BodyDimensions::default().upper_arm
    );
    for bad in ["height = 0.0", "height = 9.0", "height = nan"] {
        let e = SuitConfig::parse(&format!("[body]\n{bad}\n"), p).unwrap_err();
        assert!(e.to_string().contains("body.height"), "{e}");
    }
}
