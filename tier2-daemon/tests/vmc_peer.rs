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
