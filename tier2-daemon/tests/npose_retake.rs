//! A running `tier2 run` re-takes the N-pose on request without a restart: SIGUSR1 before any
//! estimate is refused with the reason (logged), the line `npose` on stdin after the wearer
//! stood still is taken, and the recording marks both the alignment it started with and the
//! re-take on `/body/calibration`.

use std::io::Write;
use std::process::{Command, Stdio};
use std::time::Duration;

use tier2_sim::simulate::MotionChoice;

#[test]
fn npose_is_re_taken_on_stdin_and_sigusr1_and_the_recording_marks_it() {
    let dir = std::env::temp_dir().join(format!("tier2-npose-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("run.mcap");
    let reads = tests::garment_reads(MotionChoice::Still, 5, 5.0).unwrap();
    let mut pty = tests::pty::Pty::open().unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_tier2"))
        .args(["run", "--port"])
        .arg(&pty.path)
        .arg("--out")
        .arg(&out)
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(500));
    // SAFETY: kill with a pid we spawned and a valid signal number.
    #[allow(unsafe_code)]
    let rc = unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGUSR1) };
    assert_eq!(rc, 0);
    pty.play(&reads).unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let mut stdin = child.stdin.take().unwrap();
    stdin.write_all(b"hello\nnpose\n").unwrap();
    stdin.flush().unwrap();
    std::thread::sleep(Duration::from_millis(500));
    #[allow(unsafe_code)]
    let rc = unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
    assert_eq!(rc, 0);
    let done = child.wait_with_output().unwrap();
    let log = String::from_utf8_lossy(&done.stderr);
    assert!(done.status.success(), "{log}");
    assert!(log.contains("N-pose not re-taken: no estimates"), "{log}");
    assert!(log.contains("unknown command \"hello\""), "{log}");
    assert!(log.contains("N-pose re-taken"), "{log}");

    let bytes = std::fs::read(&out).unwrap();
    let marks: Vec<serde_json::Value> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/body/calibration")
        .map(|m| serde_json::from_slice(&m.data).unwrap())
        .collect();
    // Repeated every 2 s; `taken_at` tells the changes apart.
    assert!(marks.len() >= 3, "{marks:?}");
    let mut marks = marks;
    marks.dedup_by(|a, b| a["taken_at"] == b["taken_at"]);
    assert_eq!(marks.len(), 2, "{marks:?}");
    assert_eq!(marks[0]["source"], "configuration");
    assert_eq!(marks[0]["stage"], "mountings as configured");
    assert_eq!(marks[1]["source"], "stdin");
    assert_eq!(marks[1]["stage"], "N-pose (re-taken)");
    let sensors = marks[1]["sensors"].as_array().unwrap();
    assert_eq!(sensors.len(), 9);
    // The boards sit square, the wearer stands with the arms 8° out and the elbows 10° bent
    // (sim-bus `StillPose`): an N-pose takes the pose as it is, so the upper arms' alignment
    // turns by about 8°, the forearms' by about 13° (8° and 10° combined), the rest by the
    // filters' few degrees of tilt and heading (measured seed 5: torso 2.9°, upper arms 9.3 / 9.2°,
    // forearms 12.7 / 13.0°, legs 3.3–5.1°).
    for s in sensors {
        let c = s["change_deg"].as_f64().unwrap();
        let name = s["segment"].as_str().unwrap();
        println!("{name} {c:.2}°");
        let expected = match name {
            n if n.ends_with("upper_arm") => 8.0,
            n if n.ends_with("forearm") => 12.8,
            _ => 0.0,
        };
        assert!((c - expected).abs() < 7.0, "{s}");
    }
}
