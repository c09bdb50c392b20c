//! The body through the real tools (issue 16): a garment with boards mounted crooked by up to
//! 30° records the body-calibration script; `tier2 calibrate body` finds each board's rotation
//! to its segment from that recording alone and writes it into the calibration file; a walk
//! simulated with that file (its `[[segment]]` alignment replacing the simulated mounts) then
//! records joint angles close to the truth's, against far worse ones without it; and a
//! recording without a still N-pose is refused with the reason.
//! `cargo test -p tier2-daemon --release --test body_calibration -- --nocapture` prints the
//! figures.

use fusion::body::PerSegment;
use std::path::{Path, PathBuf};

use nalgebra::UnitQuaternion;
use serde_json::Value;
use sim_bus::{Garment, GarmentConfig};
use tier2_sim::simulate::body::{BodyOptions, MountingChoice};
use tier2_sim::simulate::{to_quaternion, MotionChoice};

mod common;
use common::{ok, s, tier2};

fn dir() -> PathBuf {
    common::scratch_dir("body-cal")
}

const SEED: u64 = 3;

/// The true board-to-segment rotations of the seed's crooked garment, by segment.
fn true_mounts() -> PerSegment<UnitQuaternion<f32>> {
    let body = BodyOptions {
        mounting: MountingChoice::Random,
        wearer_height_m: None,
    };
    let motion = body.motion(MotionChoice::BodyCalibration, SEED).unwrap();
    let g = Garment::new(&*motion, GarmentConfig::<9>::new(SEED));
    core::array::from_fn(|i| to_quaternion(&g.board(i).unwrap().mount.rotation))
}

/// Every message of `topic` in the recording, as JSON.
fn messages(path: &Path, topic: &str) -> Vec<Value> {
    let bytes = std::fs::read(path).unwrap();
    let mut channels = std::collections::BTreeMap::new();
    let mut out = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        channels.insert(m.channel.id, m.channel.topic.clone());
        if m.channel.topic == topic {
            out.push(serde_json::from_slice(&m.data).unwrap());
        }
    }
    out
}

/// RMS differences (°) of knee, hip and elbow flexion and shoulder elevation between the
/// estimated and the true joint angles, matched by timestamp, from 5 s on.
fn joint_errors(path: &Path) -> [f64; 4] {
    let est = messages(path, "/body/joint_angles");
    let truth = messages(path, "/truth/body/joint_angles");
    assert!(est.len() > 1000, "{} joint-angle messages", est.len());
    let key = |v: &Value| {
        (
            v["timestamp"]["sec"].as_u64().unwrap(),
            v["timestamp"]["nsec"].as_u64().unwrap(),
        )
    };
    let truth: std::collections::BTreeMap<_, _> = truth.iter().map(|v| (key(v), v)).collect();
    let t0 = key(&est[0]).0;
    let mut sq = [0.0f64; 4];
    let mut n = 0usize;
    for e in &est {
        let k = key(e);
        if k.0 < t0 + 5 {
            continue;
        }
        let Some(t) = truth.get(&k) else { continue };
        let d = |joint: &str, field: &str| {
            e[joint][field].as_f64().unwrap() - t[joint][field].as_f64().unwrap()
        };
        for side in ["left", "right"] {
            sq[0] += d(&format!("{side}_knee"), "flexion_deg").powi(2) / 2.0;
            sq[1] += d(&format!("{side}_hip"), "flexion_deg").powi(2) / 2.0;
            sq[2] += d(&format!("{side}_elbow"), "flexion_deg").powi(2) / 2.0;
            sq[3] += d(&format!("{side}_shoulder"), "elevation_deg").powi(2) / 2.0;
        }
        n += 1;
    }
    assert!(n > 1000, "{n} matched instants");
    sq.map(|v| (v / n as f64).sqrt())
}

#[test]
fn calibrate_body_from_a_recording_then_walk_with_the_file() {
    let d = dir();
    let (pose, calib, suit) = (
        d.join("pose.mcap"),
        d.join("calib.toml"),
        d.join("suit.toml"),
    );
    let seed = SEED.to_string();
    ok(&[
        "simulate",
        "--motion",
        "body-calibration",
        "--duration",
        "53",
        "--mounting",
        "random",
        "--seed",
        &seed,
        "--out",
        s(&pose),
        "--json",
    ]);
    let report = ok(&["calibrate", "body", "--input", s(&pose), "--out", s(&calib)]);
    println!("{report}");
    assert!(report.contains("N-pose + T-pose + functional"), "{report}");

    // The file is a calibration file the suit configuration reads (unknown keys refused).
    let text = std::fs::read_to_string(&calib).unwrap();
    let set = tier2_pipeline::config::parse_calibration(&text, &calib).unwrap();
    assert_eq!(set.segment.len(), 9);
    let truth = true_mounts();
    let names = fusion::body::Segment::ALL.map(|s| (s.name(), s));
    let mut errs = Vec::new();
    for a in &set.segment {
        let i = names.iter().position(|(n, _)| *n == a.name).unwrap();
        errs.push(f64::from(
            a.rotation().unwrap().angle_to(&truth[i]).to_degrees(),
        ));
    }
    let rms = (errs.iter().map(|e| e * e).sum::<f64>() / 9.0).sqrt();
    let worst = errs.iter().cloned().fold(0.0, f64::max);
    println!("mount error from the recording: rms {rms:.2}°, worst {worst:.2}° ({errs:.2?})");
    // Measured seed 3 (main at d05f0fb): rms 2.07°, worst 3.85°.
    assert!(rms < 3.1 && worst < 5.8, "rms {rms}, worst {worst}");

    // Walk with the file, and without it (the boards assumed square).
    std::fs::write(&suit, "[calibration]\nfile = \"calib.toml\"\n").unwrap();
    let (with, without) = (d.join("walk.mcap"), d.join("walk-square.mcap"));
    let walk = |out: &Path, config: Option<&Path>| {
        let mut args = vec![
            "simulate",
            "--motion",
            "walk",
            "--duration",
            "30",
            "--mounting",
            "random",
            "--seed",
            &seed,
            "--out",
            s(out),
            "--json",
        ];
        if let Some(c) = config {
            args.extend(["--config", s(c)]);
        }
        ok(&args);
    };
    walk(&with, Some(&suit));
    let square = d.join("square.toml");
    std::fs::write(&square, "[calibration]\nfile = \"square.calib.toml\"\n").unwrap();
    let mut identity = set.clone();
    for a in &mut identity.segment {
        a.board_to_segment = [1.0, 0.0, 0.0, 0.0];
    }
    std::fs::write(
        d.join("square.calib.toml"),
        toml::to_string(&identity).unwrap(),
    )
    .unwrap();
    walk(&without, Some(&square));
    let (a, b) = (joint_errors(&with), joint_errors(&without));
    println!(
        "knee/hip/elbow flexion, shoulder elevation rms: calibrated {a:.2?}°, square {b:.2?}°"
    );
    // Measured seed 3 (after the garment filter's accelerometer inclination, 091a3a9):
    // calibrated 3.25 / 2.22 / 1.93 / 1.14°, square 8.44 / 4.42 / 17.89 / 6.77° (the square
    // hip's error fell from 6.15° with that filter change).
    let bound = [5.0, 3.4, 2.9, 2.3];
    for k in 0..4 {
        assert!(a[k] < bound[k], "{a:?}");
    }
    assert!(
        a[0] * 2.0 < b[0] && a[1] * 1.6 < b[1] && a[2] * 4.0 < b[2] && a[3] * 3.0 < b[3],
        "calibrated {a:?}, square {b:?}"
    );
    // The recording says which alignment it used.
    let cal = messages(&with, "/body/calibration");
    assert!(cal.len() >= 10, "{} messages", cal.len());
    assert!(cal.iter().all(
        |m| m["stage"] == "N-pose + T-pose + functional" && m["taken_at"] == cal[0]["taken_at"]
    ));
}

#[test]
fn a_recording_without_a_still_n_pose_is_refused_with_the_reason() {
    let d = dir();
    let walk = d.join("no-pose.mcap");
    ok(&[
        "simulate",
        "--motion",
        "natural",
        "--duration",
        "6",
        "--out",
        s(&walk),
        "--json",
    ]);
    let out = tier2(&[
        "calibrate",
        "body",
        "--input",
        s(&walk),
        "--out",
        s(&d.join("none.toml")),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && out.status.code() != Some(101),
        "{err}"
    );
    assert!(err.contains("no still N-pose found"), "{err}");
    assert!(!d.join("none.toml").exists());
    // A sensor calibration still needs its sensor.
    let out = tier2(&["calibrate", "accel", "--input", s(&walk)]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("needs --sensor"), "{err}");
}
