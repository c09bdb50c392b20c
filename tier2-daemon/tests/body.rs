//! Calibration of the garment on its wearer: with boards mounted crooked by up to 30°, the
//! N-pose, T-pose and functional step recover each board's rotation to its segment.
//! `cargo test -p tier2-daemon --release --test body -- --nocapture` prints the figures.
//!
//! Measured, seeds 1–6 (wearers 1.63–2.03 m), error between estimated and true
//! board-to-segment rotation, rms over the nine boards:
//! - garment calibrated first as the thesis prescribes (`calibrate_garment`: accelerometer
//!   offsets and gains, gyro zero rates and sensitivities): 0.64–0.89°, worst board 1.67°;
//! - datasheet chips: 1.26–2.69°, worst board 5.82° (0.80–1.60° and 2.82° before the
//!   filter's change for sustained acceleration, s21-filter). Split into the segment axes, the error
//!   about each segment's y (its long axis' tilt in the flexion plane, which only the N-pose's
//!   gravity fixes) is up to 2.7° there and 0.04° with perfect chips: the accelerometers'
//!   offsets (ADXL345 ±40 mg, up to 2.3° of tilt). The parts about x and z (the hinge axis'
//!   direction) are up to 2.3° there, 0.8° with perfect chips: the gyros' sensitivity errors
//!   and misalignment bend the rates the hinge fit uses.
//! - the N-pose alone 3.1–11.5°: about each segment's long axis, the torso board's own mount
//!   (its heading is taken from the board's z) shared by every limb.

use fusion::body::PerSegment;
use tier2_pipeline::config::SuitConfig;
use tier2_sim::simulate::body::{calibrate_on_wearer, BodyOptions, MountingChoice};
use tier2_sim::simulate::calibrated::calibrate_garment;
use tier2_sim::simulate::GarmentOptions;

/// (rms over the boards, worst board, N-pose rms) for `seed`, degrees.
fn recovered(seed: u64, calibrated: bool) -> (f64, f64, f64) {
    let body = BodyOptions {
        mounting: MountingChoice::Random,
        wearer_height_m: Some(1.55 + 0.08 * seed as f64),
    };
    let mut config = SuitConfig::default();
    let mut garment = GarmentOptions::default();
    if calibrated {
        let dir = std::env::temp_dir().join(format!("tier2-body-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let c = calibrate_garment(
            seed,
            &config,
            &dir.join(format!("poses-{seed}.mcap")),
            &dir.join(format!("calib-{seed}.toml")),
            false,
        )
        .unwrap();
        config.calibration = c.set;
        garment.compass_eeproms = Some(c.compass_eeproms);
        std::fs::remove_dir_all(&dir).ok();
    }
    let (a, truth) = calibrate_on_wearer(seed, &body, &garment, &config).unwrap();
    let err = |b2s: &PerSegment<nalgebra::UnitQuaternion<f32>>| -> Vec<f64> {
        (0..9)
            .map(|i| f64::from(b2s[i].angle_to(&truth[i]).to_degrees()))
            .collect()
    };
    let rms = |e: &[f64]| (e.iter().map(|v| v * v).sum::<f64>() / e.len() as f64).sqrt();
    let (f, n) = (err(&a.functional), err(&a.npose));
    let worst = f.iter().cloned().fold(0.0, f64::max);
    println!(
        "seed {seed} (calibrated garment: {calibrated}): functional rms {:.2}° max {worst:.2}° ({f:.2?}); N-pose rms {:.2}°",
        rms(&f),
        rms(&n)
    );
    (rms(&f), worst, rms(&n))
}

#[test]
fn mounting_rotations_are_recovered_to_a_degree_over_seeds_on_a_calibrated_garment() {
    let (mut worst_rms, mut worst, mut npose_rms) = (0.0f64, 0.0f64, f64::MAX);
    for seed in 1..=6u64 {
        let (r, w, n) = recovered(seed, true);
        worst_rms = worst_rms.max(r);
        worst = worst.max(w);
        npose_rms = npose_rms.min(n);
    }
    println!("calibrated garment: worst rms {worst_rms:.2}°, worst board {worst:.2}°, best N-pose rms {npose_rms:.2}°");
    // The target; measured 0.64–0.89°.
    assert!(worst_rms < 1.0, "{worst_rms}");
    assert!(worst < 2.5, "{worst}");
    // The functional step is what gets below the N-pose's heading-limited figure.
    assert!(npose_rms > 2.0 * worst_rms, "{npose_rms}");
}

#[test]
fn mounting_rotations_with_datasheet_chips_are_limited_by_the_chips() {
    let (mut worst_rms, mut worst) = (0.0f64, 0.0f64);
    for seed in 1..=6u64 {
        let (r, w, _) = recovered(seed, false);
        worst_rms = worst_rms.max(r);
        worst = worst.max(w);
    }
    println!("datasheet chips: worst rms {worst_rms:.2}°, worst board {worst:.2}°");
    assert!(worst_rms < 4.0, "{worst_rms}");
    assert!(worst < 8.7, "{worst}");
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

/// The joint angles' code against the simulated world's own: on the walk, the ISB knee flexion
/// of the true segments is the skeleton's knee angle, and the hip's Z-X-Y flexion its hip
/// flexion, so a knee or hip error in `simulate --body` is not a disagreement of conventions.
#[test]
fn isb_angles_of_the_true_walk_are_the_skeletons_own() {
    use fusion::body::JointAngles;
    use sim_bus::truth::Motion;
    let walk = sim_bus::walk::Walk::default();
    let q = |m: &sim_bus::math::Mat3| tier2_sim::simulate::to_quaternion(m);
    let (mut knee, mut hip, mut hip_rms, mut n) = (0.0f64, 0.0f64, 0.0f64, 0u32);
    for k in 0..3000 {
        let t = 0.5 + k as f64 * 0.0217;
        let s: PerSegment<nalgebra::UnitQuaternion<f32>> =
            core::array::from_fn(|i| q(&walk.body(i, t).rotation));
        let a = JointAngles::from_segments(&s);
        let pose = walk.pose(t);
        for (i, leg) in [pose.left_leg, pose.right_leg].iter().enumerate() {
            let dk = (f64::from(a.knees[i].flexion) - leg.distal_flexion.v).to_degrees();
            let dh = (f64::from(a.hips[i].flexion) - leg.flexion.v).to_degrees();
            knee = knee.max(dk.abs());
            hip = hip.max(dh.abs());
            hip_rms += dh * dh;
            n += 1;
        }
    }
    println!(
        "walk truth: ISB knee flexion − skeleton knee ≤ {knee:.4}°, hip flexion ≤ {hip:.3}° (rms {:.3}°)",
        (hip_rms / f64::from(n)).sqrt()
    );
    assert!(knee < 0.01, "{knee}");
    assert!(hip < 0.1, "{hip}");
}

/// Squats, arm raises and sitting down with random mounts, after the body calibration: the
/// joint angles against truth and the feet on the floor. Measured (seeds 1, 2): knee flexion
/// 1.18, 1.14°; hip 1.47, 0.99°; elbow 2.31, 3.53°; shoulder elevation 1.33, 3.37°; stance
/// ankles 0.5, 0.7 cm rms off the floor; pelvis 2.7, 5.0 cm off at the end.
#[test]
fn exercises_joint_angles_after_calibration() {
    use tier2_sim::simulate::body::{body_report, BodyRun};
    use tier2_sim::simulate::MotionChoice;
    for seed in [1u64, 2] {
        let body = BodyOptions {
            mounting: MountingChoice::Random,
            wearer_height_m: None,
        };
        let r = body_report(&BodyRun::new(
            MotionChoice::Exercises,
            seed,
            47.0,
            body,
            GarmentOptions::default(),
            SuitConfig::default(),
        ))
        .unwrap();
        print!("seed {seed}\n{}", r.table());
        let f = r.stages.iter().find(|s| s.stage == "+ functional").unwrap();
        let f = &f.joints;
        assert!(f.knee_flexion_deg < 1.8, "{f:?}");
        assert!(f.hip_flexion_deg < 2.3, "{f:?}");
        assert!(f.elbow_flexion_deg < 5.3, "{f:?}");
        assert!(f.shoulder_elevation_deg < 5.1, "{f:?}");
        let root = r.root.unwrap();
        assert!(root.stance_floor_rms_m < 0.011, "{root:?}");
        assert!(root.final_error_m < 0.075, "{root:?}");
    }
}

/// `--mounting random-slipping`: the boards creep after the calibration, so the calibration's
/// share of the joint-angle error grows (the truth stays the segments, not the slipped boards).
#[test]
fn slipping_boards_spoil_the_calibration_and_are_scored_against_the_segments() {
    use tier2_sim::simulate::body::{body_report, BodyRun};
    use tier2_sim::simulate::MotionChoice;
    let report = |mounting| {
        let body = BodyOptions {
            mounting,
            wearer_height_m: None,
        };
        let r = body_report(&BodyRun::new(
            MotionChoice::Exercises,
            1,
            47.0,
            body,
            GarmentOptions::default(),
            SuitConfig::default(),
        ))
        .unwrap();
        r.stages
            .into_iter()
            .find(|s| s.stage == "calibration only")
            .unwrap()
    };
    let (fixed, slipping) = (
        report(MountingChoice::Random),
        report(MountingChoice::RandomSlipping),
    );
    println!("calibration only, fixed: {fixed:?}\nslipping: {slipping:?}");
    let sum = |s: &tier2_sim::simulate::body::StageScore| {
        let j = &s.joints;
        j.knee_flexion_deg + j.hip_flexion_deg + j.elbow_flexion_deg + j.shoulder_elevation_deg
    };
    assert!(
        sum(&slipping) > sum(&fixed) + 0.5,
        "{slipping:?} vs {fixed:?}"
    );
    // A few degrees over 47 s at most: the slip is slow.
    assert!(slipping.joints.knee_flexion_deg < fixed.joints.knee_flexion_deg + 4.0);
}
