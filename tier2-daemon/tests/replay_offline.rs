//! `tier2 replay --offline` against the simulation's truth: a recording of the garment's
//! compass words (the yardstick, one sensor, perfect sensors so that what is left is the
//! filter's own error) replayed online and smoothed offline, each scored against the truth
//! recorded beside the original estimates.
//!
//! `cargo test --release -p tier2-daemon --test replay_offline -- --nocapture` prints the figures.

use std::path::{Path, PathBuf};

use tier2_daemon::cli::ReplayArgs;
use tier2_daemon::commands::replay::replay;
use tier2_pipeline::config::FilterKind;
use tier2_recording::reader::{self, OrientationTrack, Want};
use tier2_recording::writer::Recorder;
use tier2_sim::simulate::{simulate, GarmentOptions, MotionChoice, SimOptions};

mod common;

fn dir() -> PathBuf {
    common::scratch_dir("replay-offline")
}

fn args(input: &Path, out: &Path, offline: bool, filter: Option<FilterKind>) -> ReplayArgs {
    ReplayArgs {
        input: input.to_path_buf(),
        config: None,
        filter: filter.map(tier2_daemon::cli::FilterArg::of),
        out: out.to_path_buf(),
        offline,
        suit: None,
    }
}

/// RMS board-orientation error (°) of `est` against `truth` at the same sample times, after
/// the first 5 s.
fn rms_against(est: &OrientationTrack, truth: &OrientationTrack) -> (f64, usize) {
    let t0 = truth.samples.first().unwrap().t_ns;
    let (mut sq, mut n) = (0.0f64, 0usize);
    for e in &est.samples {
        if e.t_ns < t0 + 5_000_000_000 {
            continue;
        }
        let k = truth.samples.partition_point(|s| s.t_ns < e.t_ns);
        if let Some(t) = truth.samples.get(k).filter(|t| t.t_ns == e.t_ns) {
            let a = f64::from(e.board.angle_to(&t.board).to_degrees());
            sq += a * a;
            n += 1;
        }
    }
    ((sq / n.max(1) as f64).sqrt(), n)
}

#[test]
fn offline_replay_beats_online_on_the_yardstick() {
    let d = dir();
    let original = d.join("yardstick.mcap");
    let ideal = SimOptions {
        garment: GarmentOptions {
            ideal_sensors: true,
            ..GarmentOptions::default()
        },
        ..SimOptions::default()
    };
    simulate(
        MotionChoice::Yardstick,
        2,
        40.0,
        ideal,
        tier2_outlets::Fanout::recording(Recorder::create(&original).unwrap()),
    )
    .unwrap();
    let truth = reader::read(
        &original,
        Want {
            truth: true,
            ..Want::default()
        },
    )
    .unwrap()
    .truth
    .remove(&0)
    .expect("truth of sensor 0");
    let mut scores = Vec::new();
    for offline in [false, true] {
        let out = d.join(format!("replay-{offline}.mcap"));
        let summary = replay(&args(&original, &out, offline, None)).unwrap();
        assert!(summary.counters.estimates > 1000, "{:?}", summary.counters);
        let est = reader::read(
            &out,
            Want {
                orientation: true,
                ..Want::default()
            },
        )
        .unwrap()
        .orientation
        .remove(&0)
        .expect("estimates of sensor 0");
        let (rms, n) = rms_against(&est, &truth);
        // Every estimate after the first 5 s meets a truth sample at its own time.
        assert!(n > 1500, "only {n} estimates matched the truth's times");
        println!("replay offline={offline}: {rms:.2}° rms over {n} estimates");
        scores.push(rms);
    }
    // Measured when written (seed 2): online 0.27°, offline 0.21°.
    assert!(scores[1] < 0.9 * scores[0], "offline {scores:?}");
    assert!(scores[1] < 0.32, "offline {scores:?}");
}

#[test]
fn offline_replay_refuses_the_thesis_filter() {
    let d = dir();
    let original = d.join("yardstick-short.mcap");
    simulate(
        MotionChoice::Yardstick,
        1,
        3.0,
        SimOptions::default(),
        tier2_outlets::Fanout::recording(Recorder::create(&original).unwrap()),
    )
    .unwrap();
    let out = d.join("replay-thesis.mcap");
    let err = replay(&args(&original, &out, true, Some(FilterKind::Thesis))).unwrap_err();
    assert!(
        format!("{err:#}").contains("--offline needs the quaternion filter"),
        "{err:#}"
    );
}
