//! The quaternion filter against the thesis filter in `tier2 simulate` (issue 9): the same
//! seed and motion through the whole garment (firmware nodes, bus, bridge, pipeline), on boards
//! calibrated as the thesis prescribes (`simulate --calibrated`) and on datasheet values.

use std::path::PathBuf;

use tier2_pipeline::config::{FilterKind, SuitConfig};
use tier2_sim::simulate::calibrated::calibrate_garment;
use tier2_sim::simulate::{
    simulate, CompassEeproms, GarmentOptions, MotionChoice, SimOptions, SimSummary,
};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tier2-q9-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A calibrated garment: the suit configuration with the fitted file, and the compasses'
/// EEPROMs with their hard-iron offsets (`None`: datasheet boards, factory compasses).
type Garment = (SuitConfig, Option<CompassEeproms>);

fn run(motion: MotionChoice, seconds: f64, filter: FilterKind, garment: &Garment) -> SimSummary {
    let options = SimOptions {
        config: Some(garment.0.clone()),
        filter: Some(filter.with_defaults()),
        garment: GarmentOptions {
            compass_eeproms: garment.1,
            ..GarmentOptions::default()
        },
        ..SimOptions::default()
    };
    simulate(motion, 1, seconds, options, tier2_outlets::Fanout::new(0)).unwrap()
}

fn calibrated(name: &str) -> Garment {
    let dir = scratch(name);
    let mut config = SuitConfig::default();
    let calibration = calibrate_garment(
        1,
        &config,
        &dir.join("poses.mcap"),
        &dir.join("calib.toml"),
        false,
    )
    .unwrap();
    config.calibration = calibration.set;
    assert_eq!(config.calibration.sensor.len(), 9, "every board calibrated");
    let _ = std::fs::remove_dir_all(&dir);
    (config, Some(calibration.compass_eeproms))
}

fn table(q: &SimSummary, t: &SimSummary) -> Vec<(&'static str, f64, f64)> {
    assert_eq!(q.segments.len(), t.segments.len());
    let rows: Vec<_> = q
        .segments
        .iter()
        .zip(&t.segments)
        .map(|(a, b)| {
            assert_eq!(a.segment, b.segment);
            assert!(
                a.samples > 3000 && b.samples > 3000,
                "{}: too few estimates",
                a.segment
            );
            (a.segment, a.rms_deg, b.rms_deg)
        })
        .collect();
    println!("segment            quaternion  thesis  ratio");
    for (s, a, b) in &rows {
        println!("{s:<18} {a:>10.2} {b:>7.2} {:>6.1}", b / a);
    }
    rows
}

#[test]
fn calibrated_limbs_are_three_times_better_than_the_thesis_filter() {
    let config = calibrated("natural");
    let q = run(MotionChoice::Natural, 60.0, FilterKind::Quaternion, &config);
    let t = run(MotionChoice::Natural, 60.0, FilterKind::Thesis, &config);
    assert_eq!(q.calibrated_sensors.len(), 9);
    for (segment, ours, thesis) in table(&q, &t) {
        if segment == "torso" {
            // The torso hardly turns, so the thesis filter's compass tilt is already close to what
            // these sensors allow (fusion/README.md: 0.6° with ideal sensors): better, not 3×.
            assert!(ours < thesis, "torso: {ours:.2}° against {thesis:.2}°");
        } else {
            assert!(
                thesis >= 3.0 * ours,
                "{segment}: {ours:.2}° is not a third of the thesis filter's {thesis:.2}°"
            );
        }
    }
}

#[test]
fn datasheet_boards_are_better_than_the_thesis_filter_everywhere() {
    let garment = (SuitConfig::default(), None);
    let q = run(
        MotionChoice::Natural,
        60.0,
        FilterKind::Quaternion,
        &garment,
    );
    let t = run(MotionChoice::Natural, 60.0, FilterKind::Thesis, &garment);
    assert!(q.calibrated_sensors.is_empty());
    for (segment, ours, thesis) in table(&q, &t) {
        assert!(ours < thesis, "{segment}: {ours:.2}° against {thesis:.2}°");
        if segment != "torso" {
            // Measured 2.4× at the least (right upper arm, 2.75° against 6.54°) since the garment
            // filter took its inclination from the accelerometer (091a3a9): that made this arm
            // 0.5° and the left shin 1.1° worse here while the walking legs got 3–5° better
            // (docs/filter.md); 2.5× before.
            assert!(
                thesis >= 2.2 * ours,
                "{segment}: {ours:.2}° against {thesis:.2}°"
            );
        }
    }
}

#[test]
fn no_degradation_pitching_straight_up_and_over() {
    // One board swung through straight up, over and back (sim-bus OverTheTop): the error
    // while the limb is within 15° of vertical against the rest of the swing.
    let garment = calibrated("over");
    let q = run(
        MotionChoice::OverTheTop,
        16.0,
        FilterKind::Quaternion,
        &garment,
    );
    let t = run(MotionChoice::OverTheTop, 16.0, FilterKind::Thesis, &garment);
    let (a, b) = (&q.segments[0], &t.segments[0]);
    println!(
        "calibrated, near vertical ({} estimates): quaternion {:.2}° (elsewhere {:.2}°), thesis \
         {:.2}° (elsewhere {:.2}°)",
        a.vertical_samples,
        a.vertical_rms_deg,
        a.other_rms_deg,
        b.vertical_rms_deg,
        b.other_rms_deg
    );
    assert!(a.vertical_samples >= 50, "the swing reaches vertical");
    assert!(
        a.vertical_rms_deg <= a.other_rms_deg,
        "quaternion degrades near vertical: {:.2}° against {:.2}°",
        a.vertical_rms_deg,
        a.other_rms_deg
    );
    assert!(a.vertical_rms_deg < b.vertical_rms_deg);
    // The split can show a degradation: the thesis filter on datasheet boards (compasses
    // without their hard-iron calibration) has one.
    let d = run(
        MotionChoice::OverTheTop,
        16.0,
        FilterKind::Thesis,
        &(SuitConfig::default(), None),
    );
    let d = &d.segments[0];
    println!(
        "datasheet boards, thesis filter: {:.2}° near vertical, {:.2}° elsewhere",
        d.vertical_rms_deg, d.other_rms_deg
    );
    assert!(
        d.vertical_rms_deg > 1.2 * d.other_rms_deg,
        "thesis filter on datasheet boards: {:.2}° near vertical, {:.2}° elsewhere",
        d.vertical_rms_deg,
        d.other_rms_deg
    );
}
