//! Zenoh out read by a real peer: Zenoh's own Python API (`eclipse-zenoh`) subscribes to a
//! simulated suit's keys and queries its configuration.
//!
//! Without python3 or eclipse-zenoh the test says why and passes as skipped — unless
//! `REQUIRE_PEERS=1` (as `.ci/run` sets it), when that is a failure.
//!
//! Needs the `zenoh` feature (`cargo test -p tier2-daemon --features zenoh`; CI runs it).

#![cfg(feature = "zenoh")]

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

mod common;
use common::{free_port, python_peer, scratch_dir};

#[test]
fn eclipse_zenoh_receives_the_poses_and_reads_the_configuration() {
    if !python_peer("zenoh", "eclipse-zenoh") {
        return;
    }
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let suit = format!("peer-{}", std::process::id());
    let script = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/peers/zenoh_subscriber.py"
    );
    let mut peer = Command::new("python3")
        .args([script, "--listen", &endpoint, "--suit", &suit])
        .args(["--quiet", "2", "--limit", "60"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(peer.stdout.take().unwrap()).lines();
    assert_eq!(lines.next().unwrap().unwrap().trim(), "ready");

    let dir = scratch_dir("zenoh-peer");
    let seconds = 4.0;
    let sim = Command::new(env!("CARGO_BIN_EXE_tier2"))
        .args([
            "simulate",
            "--json",
            "--real-time",
            "--duration",
            &seconds.to_string(),
        ])
        .args(["--zenoh", &suit, "--zenoh-connect", &endpoint])
        .arg("--out")
        .arg(dir.join("zenoh.mcap"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&sim.stderr);
    assert!(sim.status.success(), "{stderr}");
    let summary: serde_json::Value = serde_json::from_slice(&sim.stdout).unwrap();
    let estimates = summary["packets"]["pipeline"]["estimates"]
        .as_u64()
        .unwrap();

    let report: serde_json::Value = serde_json::from_str(&lines.next().unwrap().unwrap()).unwrap();
    assert!(peer.wait().unwrap().success());
    eprintln!("eclipse-zenoh peer: {report}");
    eprintln!(
        "suit: {}",
        stderr
            .lines()
            .filter(|l| l.contains("zenoh"))
            .collect::<Vec<_>>()
            .join("\n")
    );

    assert_eq!(report["bad"], serde_json::json!([]), "{report}");
    // Poses: all nine sensors, unit quaternions, acquisition time in the envelope and payload.
    let orientations = report["orientations"].as_u64().unwrap();
    let per_sensor = report["per_sensor"].as_object().unwrap();
    assert_eq!(per_sensor.len(), 9, "{report}");
    // Messages made while the session opens wait in the suit's queue, so on loopback every
    // orientation arrives (measured: all); allow 1 % for a machine under load.
    assert!(
        orientations <= estimates && orientations as f64 >= 0.99 * estimates as f64,
        "{orientations} of {estimates} estimates"
    );
    // Measured 8.6e-6 (the filter's f32 quaternions).
    assert!(
        report["worst_norm_error"].as_f64().unwrap() < 1.3e-5,
        "{report}"
    );
    assert_eq!(report["time_steps_back"], 0, "{report}");
    assert_eq!(report["acquired_matches_payload"], orientations, "{report}");
    assert_eq!(
        report["with_zenoh_timestamp"], report["samples"],
        "{report}"
    );
    let schemas: Vec<&str> = report["schemas"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap())
        .collect();
    for s in [
        "etextile.Orientation",
        "etextile.Packet",
        "foxglove.SceneUpdate",
        "foxglove.FrameTransforms",
        "etextile.Diagnostics",
    ] {
        assert!(schemas.contains(&s), "{s} not among {schemas:?}");
    }
    // Configuration: the queryable answers with the suit's placements and calibration.
    let config = &report["config"];
    assert!(report["config_error"].is_null(), "{report}");
    assert_eq!(config["suit"], suit.as_str());
    assert_eq!(config["_reply_key"], format!("etextile/{suit}/config"));
    assert_eq!(config["sensors"].as_array().unwrap().len(), 9, "{config}");
    assert_eq!(config["sensors"][0]["segment"], "torso", "{config}");
    assert!(
        config["body"]["upper_arm"].as_f64().unwrap() > 0.1,
        "{config}"
    );
    assert!(config["calibration"].is_array() || config["calibration"].is_object());
}
