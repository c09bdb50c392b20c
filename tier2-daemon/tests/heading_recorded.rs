//! `[body] heading` in the recorded body (issue 17): `tier2 simulate` of the walk indoors (seed 4,
//! perfect chips, 30 s) with the same suit file but for `heading`, the recorded
//! `/body/joint_angles` scored against `/truth/body/joint_angles`: the compasses turn the hips'
//! rotation (the phone in the right pocket, the floor's steel), the joint-kept headings do not.
//! `cargo test -p tier2-daemon --release --test heading_recorded -- --nocapture` prints them.

use std::path::Path;

use serde_json::Value;

mod common;
use common::{ok, s};

/// Every message of `topic` in the recording, as JSON.
fn messages(path: &Path, topic: &str) -> Vec<Value> {
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == topic)
        .map(|m| serde_json::from_slice(&m.data).unwrap())
        .collect()
}

/// RMS error (°) of both hips' rotation from 5 s on, estimate against truth by timestamp.
fn hip_rotation_error(path: &Path) -> f64 {
    let key = |v: &Value| {
        (
            v["timestamp"]["sec"].as_u64().unwrap(),
            v["timestamp"]["nsec"].as_u64().unwrap(),
        )
    };
    let truth: std::collections::BTreeMap<_, _> = messages(path, "/truth/body/joint_angles")
        .into_iter()
        .map(|v| (key(&v), v))
        .collect();
    let (mut sq, mut n) = (0.0, 0usize);
    for e in messages(path, "/body/joint_angles") {
        let k = key(&e);
        let Some(t) = truth.get(&k).filter(|_| k.0 >= 5) else {
            continue;
        };
        for hip in ["left_hip", "right_hip"] {
            let d =
                e[hip]["rotation_deg"].as_f64().unwrap() - t[hip]["rotation_deg"].as_f64().unwrap();
            sq += ((d + 180.0).rem_euclid(360.0) - 180.0).powi(2) / 2.0;
        }
        n += 1;
    }
    assert!(n > 1000, "{n} matched joint-angle messages");
    (sq / n as f64).sqrt()
}

#[test]
fn the_suit_files_heading_mode_changes_the_recorded_body() {
    let dir = common::scratch_dir("heading-recorded");
    let run = |mode: &str| {
        let suit = dir.join(format!("{mode}.toml"));
        std::fs::write(&suit, format!("[body]\nheading = \"{mode}\"\n")).unwrap();
        let out = dir.join(format!("{mode}.mcap"));
        ok(&[
            "simulate",
            "--motion",
            "walk",
            "--seed",
            "4",
            "--duration",
            "30",
            "--ideal-sensors",
            "--magnetic",
            "indoor",
            "--config",
            s(&suit),
            "--out",
            s(&out),
        ]);
        let e = hip_rotation_error(&out);
        println!("heading = {mode}: hip rotation {e:.2}° rms");
        e
    };
    let compass = run("compass");
    let joints = run("joints");
    let free = run("no-compass");
    // Measured: 13.0° compass, 2.9° joints, 2.9° no-compass.
    assert!(compass > 6.0, "{compass}");
    assert!(
        joints < 0.5 * compass,
        "joints {joints} vs compass {compass}"
    );
    assert!(
        free < 0.5 * compass,
        "no-compass {free} vs compass {compass}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
