//! A running `tier2 run` re-takes the N-pose on request without a restart: SIGUSR1 before any
//! estimate is refused with the reason (logged), the line `npose` on stdin after the wearer
//! stood still with the elbows bent is refused as no N-pose (each segment's offset named),
//! `npose force` takes it, and the recording marks both the alignment it started with and the
//! forced re-take on `/body/calibration`. In-process: the offsets a true N-pose and bent elbows
//! give across seeds (where [`NPOSE_SHAPE_DEG`] comes from), and the gate on both.

use std::io::Write;
use std::process::{Command, Stdio};
use std::time::Duration;

use fusion::body::Segment;
use tier2_pipeline::config::SuitConfig;
use tier2_pipeline::{Pipeline, NPOSE_SHAPE_DEG};
use tier2_sim::simulate::MotionChoice;

/// The pipeline after `seconds` of `motion` (seed), square boards as configured.
fn pipeline_after(motion: MotionChoice, seed: u64, seconds: f64) -> Pipeline {
    let reads = tests::garment_reads(motion, seed, seconds).unwrap();
    let mut pipeline = Pipeline::new(SuitConfig::default(), 1);
    for chunk in &reads {
        pipeline.feed(chunk, &mut ()).unwrap();
    }
    pipeline
}

#[test]
fn npose_offsets_separate_an_npose_from_bent_elbows() {
    // 6 s in (the filters' tilt still settling: the harder case): the body calibration's
    // wearer has stood in the N-pose (arms 3° out) since the start; `StillPose` stands with the
    // arms 8° out and the elbows 10° bent. Measured: N-pose at most 6.0°; bent forearms at
    // least 11.3° (upper arms from 4.2°: the forearms are what tell).
    let (mut npose_max, mut bent_upper, mut bent_fore) = (0.0f32, f32::MAX, f32::MAX);
    for seed in 1..=10 {
        let n = pipeline_after(MotionChoice::BodyCalibration, seed, 6.0)
            .npose_offsets()
            .unwrap();
        let b = pipeline_after(MotionChoice::Still, seed, 6.0)
            .npose_offsets()
            .unwrap();
        println!("seed {seed}: N-pose {n:.1?}\n        bent   {b:.1?}");
        npose_max = n.iter().copied().fold(npose_max, f32::max);
        for s in [Segment::LeftUpperArm, Segment::RightUpperArm] {
            bent_upper = bent_upper.min(b[s.index()]);
        }
        for s in [Segment::LeftForearm, Segment::RightForearm] {
            bent_fore = bent_fore.min(b[s.index()]);
        }
    }
    println!("N-pose at most {npose_max:.1}°; bent: upper arms ≥ {bent_upper:.1}°, forearms ≥ {bent_fore:.1}°");
    assert!(npose_max < NPOSE_SHAPE_DEG, "{npose_max}");
    assert!(
        bent_fore > NPOSE_SHAPE_DEG,
        "{bent_fore} (upper arms {bent_upper})"
    );
}

#[test]
fn a_pose_with_bent_elbows_is_refused_unless_forced_and_an_npose_is_taken() {
    let mut bent = pipeline_after(MotionChoice::Still, 5, 6.0);
    let e = bent.retake_npose("test", false, &mut ()).unwrap_err();
    println!("{e}");
    assert!(e.starts_with("not an N-pose: "), "{e}");
    assert!(
        e.contains(&format!("more than {NPOSE_SHAPE_DEG}° from vertical")),
        "{e}"
    );
    for name in [
        "left_forearm",
        "right_forearm",
        "left_upper_arm",
        "torso",
        "right_shin",
    ] {
        assert!(e.contains(&format!("{name} ")), "{name} not in {e}");
    }
    assert!(e.contains("npose force"), "{e}");
    let done = bent.retake_npose("test", true, &mut ()).unwrap();
    assert!(
        done.starts_with("N-pose re-taken (forced: the pose is no N-pose, "),
        "{done}"
    );
    let mut npose = pipeline_after(MotionChoice::BodyCalibration, 5, 6.0);
    let done = npose.retake_npose("test", false, &mut ()).unwrap();
    assert!(done.starts_with("N-pose re-taken; changes: "), "{done}");
}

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
    // Apart: requests waiting together are one re-take.
    std::thread::sleep(Duration::from_millis(500));
    stdin.write_all(b"npose force\n").unwrap();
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
    assert!(
        log.contains("N-pose not re-taken: not an N-pose: ") && log.contains("left_forearm 1"),
        "{log}"
    );
    assert!(
        log.contains("N-pose re-taken (forced: the pose is no N-pose"),
        "{log}"
    );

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
    assert_eq!(marks[1]["stage"], "N-pose (re-taken, forced)");
    let sensors = marks[1]["sensors"].as_array().unwrap();
    assert_eq!(sensors.len(), 9);
    // The boards sit square, the wearer stands with the arms 8° out and the elbows 10° bent
    // (sim-bus `StillPose`): a forced N-pose takes the pose as it is, so the upper arms' alignment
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
