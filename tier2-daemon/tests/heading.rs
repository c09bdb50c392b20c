//! Limb headings through the joints (issue 17) on the simulated walk, seed 3, perfect chips:
//! the indoor field (`--magnetic indoor`) turns the compass-only limbs apart, the joint-kept
//! ones stay with the torso. `cargo test -p tier2-daemon --release --test heading -- --nocapture`
//! prints the tables. Measured: limbs' heading relative to the torso's, rms, indoors 6.59°
//! (compass) against 1.97° (joints, and no compass); right thigh (the phone's) 12.87° against
//! 3.05°; hip rotation 8.28° against 1.96°; in the clean field the compass gives the right thigh
//! 7.28°.
//! With the datasheet-calibrated or jig-calibrated chips the joints do *not* win (docs).

use tier2_daemon::commands::simulate::body::BodyOptions;
use tier2_daemon::commands::simulate::heading::{heading_report, HeadingChoice, MagneticChoice};
use tier2_daemon::commands::simulate::{GarmentOptions, MotionChoice};
use tier2_daemon::config::SuitConfig;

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
            MotionChoice::Walk,
            seed,
            60.0,
            &BodyOptions::default(),
            &garment,
            &SuitConfig::default(),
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
    let right_thigh =
        |m: &tier2_daemon::commands::simulate::heading::HeadingScore| m.segment_heading_deg[7].1;
    let (compass, joints, free) = (&indoor.modes[0], &indoor.modes[1], &indoor.modes[2]);
    // The phone and the floor turn the compass-only thigh.
    assert!(right_thigh(compass) > 1.4 * right_thigh(&clean.modes[0]));
    assert!(compass.limb_relative_heading_deg > 4.4, "{compass:?}");
    assert!(joints.limb_relative_heading_deg < 3.0, "{joints:?}");
    assert!(right_thigh(joints) < 4.6, "{joints:?}");
    assert!(joints.hip_rotation_deg < 0.5 * compass.hip_rotation_deg);
    // Without a compass the limbs are placed the same (relative), only the figure's heading
    // is the torso gyro's.
    // is the torso gyro's (f32 rounding of the differently turned figure aside).
    assert!((free.limb_relative_heading_deg - joints.limb_relative_heading_deg).abs() < 0.01);
    assert!((free.hip_rotation_deg - joints.hip_rotation_deg).abs() < 0.01);
    assert!((free.segment_heading_deg[0].1 - joints.segment_heading_deg[0].1).abs() > 0.5);
}
