//! Limb headings through the joints (issue 17) on the simulated walk, seed 3: the indoor field
//! (`--magnetic indoor`) turns the compass-only limbs apart, the joint-kept ones stay with the
//! torso, with perfect chips and with the garment's datasheet-calibrated ones.
//! `cargo test -p tier2-daemon --release --test heading -- --nocapture` prints the tables.
//! Measured, perfect chips: limbs' heading relative to the torso's, rms, indoors 6.59°
//! (compass) against 1.93° (joints) and 2.00° (no compass); right thigh (the phone's) 12.87°
//! against 3.03°; hip rotation 8.28° against 0.97°; in the clean field the compass gives the
//! right thigh 7.28°. Datasheet chips, indoors: limbs 7.85° against 3.90°, hip rotation 10.11°
//! against 3.05°.

use tier2_pipeline::config::SuitConfig;
use tier2_sim::simulate::body::{body_report, BodyOptions, BodyRun};
use tier2_sim::simulate::heading::{heading_report, HeadingChoice, MagneticChoice};
use tier2_sim::simulate::{GarmentOptions, MotionChoice};

#[test]
fn joints_keep_the_limbs_together_indoors() {
    let seed = 3;
    let run = |magnetic: MagneticChoice, modes: &[HeadingChoice]| {
        let garment = GarmentOptions {
            ideal_sensors: true,
            indoor: magnetic.indoor(seed),
            ..GarmentOptions::default()
        };
        let r = heading_report(
            &BodyRun::new(
                MotionChoice::Walk,
                seed,
                60.0,
                BodyOptions::default(),
                garment,
                SuitConfig::default(),
            ),
            modes,
        )
        .unwrap();
        println!("{}", r.table());
        r
    };
    let all = [
        HeadingChoice::Compass,
        HeadingChoice::Joints,
        HeadingChoice::NoCompass,
    ];
    let indoor = run(MagneticChoice::Indoor, &all);
    let clean = run(MagneticChoice::Clean, &[HeadingChoice::Compass]);
    let right_thigh = |m: &tier2_sim::simulate::heading::HeadingScore| m.segment_heading_deg[7].1;
    let (compass, joints, free) = (&indoor.modes[0], &indoor.modes[1], &indoor.modes[2]);
    // The phone and the floor turn the compass-only thigh.
    assert!(right_thigh(compass) > 1.4 * right_thigh(&clean.modes[0]));
    assert!(compass.limb_relative_heading_deg > 4.4, "{compass:?}");
    assert!(joints.limb_relative_heading_deg < 3.0, "{joints:?}");
    assert!(right_thigh(joints) < 4.6, "{joints:?}");
    assert!(joints.hip_rotation_deg < 0.5 * compass.hip_rotation_deg);
    // Without any compass the limbs stay together too; the figure's heading is the torso
    // gyro's (5.36° against 3.03°).
    assert!(free.limb_relative_heading_deg < 3.0, "{free:?}");
    assert!(free.segment_heading_deg[0].1 > joints.segment_heading_deg[0].1 + 0.5);
}

#[test]
fn joints_keep_datasheet_chips_together_indoors() {
    let seed = 3;
    let garment = GarmentOptions {
        indoor: MagneticChoice::Indoor.indoor(seed),
        ..GarmentOptions::default()
    };
    let r = heading_report(
        &BodyRun::new(
            MotionChoice::Walk,
            seed,
            60.0,
            BodyOptions::default(),
            garment,
            SuitConfig::default(),
        ),
        &[HeadingChoice::Compass, HeadingChoice::Joints],
    )
    .unwrap();
    println!("{}", r.table());
    let (compass, joints) = (&r.modes[0], &r.modes[1]);
    // The accelerometers' offsets are estimated by the joint estimators (without that: 46–49°).
    assert!(
        joints.limb_relative_heading_deg < 0.75 * compass.limb_relative_heading_deg,
        "{joints:?} vs {compass:?}"
    );
    assert!(joints.hip_rotation_deg < 0.45 * compass.hip_rotation_deg);
    assert!(joints.knee_flexion_deg < 1.5 * compass.knee_flexion_deg);
}

/// Each mode's figure places the pelvis from its legs; in compass mode it is `--body`'s
/// functional figure, ticked per garment tick instead of per estimate, so the two drifts
/// agree. Measured, seed 3, datasheet chips, indoors, 40 s: compass 10.07 % (`--body`: 9.81 %),
/// joints 9.55 %; the natural motion (its truth slides its feet) has no root score.
#[test]
fn each_heading_mode_places_the_pelvis() {
    let seed = 3;
    let garment = GarmentOptions {
        indoor: MagneticChoice::Indoor.indoor(seed),
        ..GarmentOptions::default()
    };
    let run = BodyRun::new(
        MotionChoice::Walk,
        seed,
        40.0,
        BodyOptions::default(),
        garment,
        SuitConfig::default(),
    );
    let body = body_report(&run).unwrap().root.unwrap();
    let r = heading_report(&run, &[HeadingChoice::Compass, HeadingChoice::Joints]).unwrap();
    println!("{}", r.table());
    let drift = |k: usize| r.modes[k].root.as_ref().unwrap().drift_percent;
    println!(
        "--body {:.2} %, compass {:.2} %, joints {:.2} %",
        body.drift_percent,
        drift(0),
        drift(1)
    );
    assert!((drift(0) - body.drift_percent).abs() < 0.25 * body.drift_percent);
    assert!(r.modes[1].root.as_ref().unwrap().distance_m > 15.0);
    assert!(r.table().contains("drift %"));
    let natural = BodyRun::new(
        MotionChoice::Natural,
        seed,
        8.0,
        BodyOptions::default(),
        garment,
        SuitConfig::default(),
    );
    let r = heading_report(&natural, &[HeadingChoice::Compass]).unwrap();
    assert!(r.modes[0].root.is_none());
    assert!(!r.table().contains("drift %"));
}
