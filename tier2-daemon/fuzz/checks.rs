//! What each fuzz target does with one input, and the invariants it checks: shared by the
//! stable mutation loop (`tests/fuzz.rs`, CI) and the libFuzzer targets (`fuzz/fuzz_targets/`,
//! long runs with `cargo +nightly fuzz run TARGET`), so both search for the same failures.
//! A check panics on a broken invariant; the code under test must never panic itself.

// Each libFuzzer target uses one of these; tests/fuzz.rs uses them all.
#![allow(dead_code)]

use std::collections::BTreeSet;
use std::io::Cursor;
use std::path::Path;

/// `protocol::Decoder::feed`, fed in two pieces so frames split across reads are exercised:
/// accepted frames name a sensor id 0..=15 and the decoder's count agrees.
pub fn frames(bytes: &[u8]) {
    let mut decoder = protocol::Decoder::new();
    let mut accepted = 0u64;
    let (a, b) = bytes.split_at(bytes.len() / 3);
    for part in [a, b] {
        for p in decoder.feed(part).flatten() {
            accepted += 1;
            assert!(p.header().sensor.get() < 16);
        }
    }
    assert_eq!(decoder.stats().frames_accepted, accepted);
}

/// `fuse`/`joint`'s IMU CSV reader: accepted rows are finite (1e300 → f32 ∞ is refused).
pub fn csv(bytes: &[u8]) {
    use tier2_tools::fuse::imu_log::read_imu_log;
    if let Ok(rows) = read_imu_log(&mut Cursor::new(bytes)) {
        for r in &rows {
            assert!(r.gyro.iter().chain(&r.accel).all(|v| v.is_finite()));
        }
    }
}

/// The suit config loader.
pub fn config(bytes: &[u8]) {
    if let Ok(text) = std::str::from_utf8(bytes) {
        let _ = tier2_pipeline::config::SuitConfig::parse(text, Path::new("fuzz-suit.toml"));
    }
}

/// The calibration loader (`run`'s `[calibration] file`, `calibrate`'s `--out`): an accepted
/// calibration validates.
pub fn calibration(bytes: &[u8]) {
    if let Ok(text) = std::str::from_utf8(bytes) {
        let parsed = tier2_pipeline::config::parse_calibration(text, Path::new("fuzz-calib.toml"));
        if let Ok(set) = parsed {
            assert!(set.validate().is_ok(), "an accepted calibration validates");
        }
    }
}

/// The live server's client-message handling, applied twice to one client's state: replies
/// are error statuses, at most 9 per request, subscriptions only on advertised channels; and
/// the same bytes as a binary service call.
pub fn live(bytes: &[u8]) {
    use tier2_outlets::live::{handle_request_text, Subscriptions, STATUS_ERROR};
    let channels: BTreeSet<u32> = (1..=40).collect();
    let text = String::from_utf8_lossy(bytes);
    let mut subs = Subscriptions::default();
    for _ in 0..2 {
        let out = handle_request_text(&text, &mut subs, &channels);
        for s in &out.status {
            let v: serde_json::Value = serde_json::from_str(s).unwrap();
            assert_eq!(v["op"], "status");
            assert_eq!(v["level"], STATUS_ERROR);
        }
        assert!(out.status.len() <= 9);
    }
    for (channel, ids) in subs.by_channel() {
        assert!(channels.contains(&channel) && !ids.is_empty());
    }
    // The same bytes as a binary client message: a service call, or a reason.
    match tier2_outlets::live::service::parse_call(bytes) {
        Ok(c) => assert_eq!(c.service_id, tier2_outlets::live::service::NPOSE_SERVICE_ID),
        Err(e) => assert!(!e.message.is_empty()),
    }
}

/// The recording reader, every channel wanted (`export`, `plot`, `replay`, `calibrate`), and
/// `recover` on the same bytes: the rewritten file reads back whole.
pub fn recording(bytes: &[u8]) {
    use tier2_recording::reader::{read_bytes, Want};
    let want = Want {
        orientation: true,
        truth: true,
        packets: true,
        raw: true,
        scene: true,
        calibration: true,
        suit: None,
    };
    let _ = read_bytes(Path::new("fuzz.mcap"), bytes, want.clone());
    // One suit of a studio's file: the same walk with every topic's prefix checked.
    let suit = Want {
        suit: Some("alice".into()),
        ..want
    };
    let _ = read_bytes(Path::new("fuzz.mcap"), bytes, suit);
    let mut out = Cursor::new(Vec::new());
    if let Ok(summary) = tier2_recording::recover::recover_bytes(bytes, &mut out) {
        let again = tier2_recording::recover::recover_bytes(out.get_ref(), Cursor::new(Vec::new()))
            .expect("a recovered file is an MCAP file");
        assert_eq!(
            again.total(),
            summary.total(),
            "a recovered file reads back whole"
        );
    }
}
