//! VMC out read by a real peer: python-osc parses the bundles a simulated suit sends.
//!
//! Without python3 or python-osc the test says why and passes as skipped — unless
//! `REQUIRE_PEERS=1` (as `.ci/run` sets it), when that is a failure.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

mod common;
use common::{python_peer, scratch_dir};

const BONES: [&str; 11] = [
    "Hips",
    "Spine",
    "Chest",
    "LeftUpperArm",
    "LeftLowerArm",
    "RightUpperArm",
    "RightLowerArm",
    "LeftUpperLeg",
    "LeftLowerLeg",
    "RightUpperLeg",
    "RightLowerLeg",
];

#[test]
fn python_osc_receives_one_well_formed_bundle_per_body_frame_in_real_time() {
    if !python_peer("pythonosc", "python-osc") {
        return;
    }
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/peers/vmc_receiver.py");
    let mut peer = Command::new("python3")
        .args([script, "--quiet", "2", "--limit", "60"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(peer.stdout.take().unwrap()).lines();
    let port: u16 = lines.next().unwrap().unwrap().trim().parse().unwrap();

    let dir = scratch_dir("vmc-peer");
    let seconds = 4.0;
    let sim = Command::new(env!("CARGO_BIN_EXE_tier2"))
        .args(["simulate", "--json", "--duration", &seconds.to_string()])
        .args(["--real-time", "--vmc", &format!("127.0.0.1:{port}")])
        .arg("--out")
        .arg(dir.join("vmc.mcap"))
        .output()
        .unwrap();
    assert!(
        sim.status.success(),
        "{}",
        String::from_utf8_lossy(&sim.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&sim.stdout).unwrap();
    let body_frames = summary["packets"]["pipeline"]["body_frames"]
        .as_u64()
        .unwrap();

    let report: serde_json::Value = serde_json::from_str(&lines.next().unwrap().unwrap()).unwrap();
    assert!(peer.wait().unwrap().success());
    eprintln!("python-osc peer: {report}");

    let bundles = report["bundles"].as_u64().unwrap();
    // Loopback at 60 bundles/s loses nothing; every body frame is one bundle.
    assert_eq!(bundles, body_frames, "{report}");
    assert!(
        body_frames as f64 > 0.8 * 60.0 * seconds,
        "{body_frames} frames"
    );
    assert_eq!(report["not_bundles"], 0);
    assert_eq!(report["bad"].as_array().unwrap().len(), 0, "{report}");
    for bone in BONES {
        assert_eq!(
            report["bones"][bone].as_u64(),
            Some(bundles),
            "{bone}: {report}"
        );
    }
    assert_eq!(report["bones"].as_object().unwrap().len(), BONES.len());
    assert_eq!(report["bones_per_bundle"], serde_json::json!([BONES.len()]));
    assert_eq!(report["root_names"], serde_json::json!(["root"]));
    // Loaded, calibrated, normal mode; tracking once every segment has reported.
    let ok = report["ok_args"].as_array().unwrap();
    assert!(ok.contains(&serde_json::json!([1, 3, 0, 1])), "{report}");
    assert!(
        ok.iter().all(|a| a[0] == 1 && a[1] == 3 && a[2] == 0),
        "{report}"
    );
    assert_eq!(report["times"].as_u64(), Some(bundles));
    assert_eq!(report["times_monotone"], true, "{report}");
    // No frame held back: at most one 60 Hz step (and the re-anchoring slack) between bundles.
    assert!(
        report["time_step_max"].as_f64().unwrap() < 1.5 / 60.0,
        "{report}"
    );
    // f32 quaternions normalised by nalgebra: |q| − 1 within a few ulps.
    assert!(
        report["worst_norm_error"].as_f64().unwrap() < 1e-5,
        "{report}"
    );
    // The garment's torso sensor runs at 60 Hz and the simulation is paced in real time.
    let rate = report["rate_hz"].as_f64().unwrap();
    assert!((rate - 60.0).abs() < 6.0, "{rate} bundles/s");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The recording's start on the Unix clock (its `tier2.recording` metadata) and its
/// `/body/joint_angles` pelvises by time from that start, ns.
fn recorded_pelvises(bytes: &[u8]) -> Vec<(u64, [f64; 3])> {
    let mut zero = None;
    for record in mcap::read::LinearReader::new(bytes).unwrap() {
        if let mcap::records::Record::Metadata(m) = record.unwrap() {
            zero = m.metadata.get("recording_start_unix_ns").cloned();
        }
    }
    let zero: u64 = zero.expect("no recording_start_unix_ns").parse().unwrap();
    mcap::MessageStream::new(bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/body/joint_angles")
        .map(|m| {
            let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
            let ts = &v["timestamp"];
            let t = ts["sec"].as_u64().unwrap() * 1_000_000_000 + ts["nsec"].as_u64().unwrap();
            let p = &v["pelvis"];
            let xyz = ["x", "y", "z"].map(|k| p[k].as_f64().unwrap());
            (t - zero, xyz)
        })
        .collect()
}

#[test]
fn the_root_is_the_recorded_pelvis_in_unity_axes_and_walks() {
    if !python_peer("pythonosc", "python-osc") {
        return;
    }
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/peers/vmc_receiver.py");
    let mut peer = Command::new("python3")
        .args([script, "--quiet", "2", "--limit", "60", "--roots"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(peer.stdout.take().unwrap()).lines();
    let port: u16 = lines.next().unwrap().unwrap().trim().parse().unwrap();
    let dir = scratch_dir("vmc-root");
    let rec = dir.join("walk.mcap");
    // The walk stands 3 s, then sets off north-east across the room.
    let sim = Command::new(env!("CARGO_BIN_EXE_tier2"))
        .args(["simulate", "--motion", "walk", "--duration", "6"])
        .args(["--real-time", "--vmc", &format!("127.0.0.1:{port}")])
        .arg("--out")
        .arg(&rec)
        .output()
        .unwrap();
    assert!(
        sim.status.success(),
        "{}",
        String::from_utf8_lossy(&sim.stderr)
    );
    let report: serde_json::Value = serde_json::from_str(&lines.next().unwrap().unwrap()).unwrap();
    assert!(peer.wait().unwrap().success());

    let recorded = recorded_pelvises(&std::fs::read(&rec).unwrap());
    let roots = report["roots"].as_array().unwrap();
    assert!(
        recorded.len() > 300 && roots.len() > 300,
        "{} {}",
        recorded.len(),
        roots.len()
    );
    let roots: Vec<Vec<f64>> = roots
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect()
        })
        .collect();
    // Each recorded pelvis against the bundles of its time (/VMC/Ext/T is f32 seconds: within a
    // microsecond). A time can repeat when a sensor's clock re-anchors, so the closest of them.
    let (mut matched, mut worst) = (0, 0.0f64);
    for (t, p) in &recorded {
        // ENU (east, north, up) → Unity (x east, y up, z north).
        let unity = [p[0], p[2], p[1]];
        let off = roots
            .iter()
            .filter(|r| (r[0] * 1e9 - *t as f64).abs() < 1e3)
            .map(|r| {
                (0..3)
                    .map(|k| (r[1 + k] - unity[k]).abs())
                    .fold(0.0, f64::max)
            })
            .reduce(f64::min);
        if let Some(off) = off {
            matched += 1;
            worst = worst.max(off);
        }
    }
    // Every body frame with a placed pelvis is a joint-angles message and a bundle.
    assert!(
        matched as f64 > 0.95 * recorded.len() as f64,
        "{matched} of {}",
        recorded.len()
    );
    assert!(worst < 1e-5, "root {worst} m from the recorded pelvis");
    // It walks: the root's ground track spans metres, the pelvis stays at hip height.
    let (first, last) = (&roots[0], &roots[roots.len() - 1]);
    let walked = ((last[1] - first[1]).powi(2) + (last[3] - first[3]).powi(2)).sqrt();
    println!(
        "root walked {walked:.2} m; worst {worst:e} m; {matched} of {} matched",
        recorded.len()
    );
    assert!(walked > 1.5, "the root moved {walked} m");
    for r in &roots {
        assert!((0.7..1.2).contains(&r[2]), "pelvis height {} m", r[2]);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
