//! Process-level behaviour of `tier2 run`: signals, exit codes, the recording on disk.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;
use tier2_sim::simulate::MotionChoice;

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("tier2-process-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Start `tier2 run` on a fresh pty, feed it `seconds` of the simulated garment, return the
/// child (still running) and the pty (kept open so the port stays).
fn daemon_fed(out: &Path, seconds: f64) -> (std::process::Child, tests::pty::Pty) {
    let reads = tests::garment_reads(MotionChoice::Natural, 5, seconds).unwrap();
    let mut pty = tests::pty::Pty::open().unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_tier2"))
        .args(["run", "--port"])
        .arg(&pty.path)
        .arg("--out")
        .arg(out)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(500));
    pty.play(&reads).unwrap();
    // Past one chunk interval, so at least one chunk is closed on disk.
    std::thread::sleep(Duration::from_millis(1500));
    (child, pty)
}

fn signal(child: &std::process::Child, sig: libc::c_int) {
    // SAFETY: kill with a pid we spawned and a valid signal number.
    #[allow(unsafe_code)]
    let rc = unsafe { libc::kill(child.id() as libc::pid_t, sig) };
    assert_eq!(rc, 0);
}

fn packet_messages(bytes: &[u8], options: enumset::EnumSet<mcap::read::Options>) -> (u64, bool) {
    let mut n = 0;
    let mut clean = true;
    for m in mcap::MessageStream::new_with_options(bytes, options).unwrap() {
        match m {
            Ok(m) if m.channel.topic.ends_with("/packet") => n += 1,
            Ok(_) => {}
            Err(_) => {
                clean = false;
                break;
            }
        }
    }
    (n, clean)
}

#[test]
fn sigterm_finishes_the_recording_and_exits_zero() {
    let out = tmp("term.mcap");
    let (mut child, _pty) = daemon_fed(&out, 3.0);
    signal(&child, libc::SIGTERM);
    let status = child.wait().unwrap();
    assert!(status.success(), "exit status {status:?}");
    let bytes = std::fs::read(&out).unwrap();
    // A complete file: a standard reader with no leniency reads every message and the summary.
    let (n, clean) = packet_messages(&bytes, enumset::EnumSet::empty());
    assert!(clean);
    assert!(n > 1500, "{n} packets");
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("summary section");
    assert!(summary.stats.unwrap().message_count > n);
}

#[test]
fn sigkill_leaves_every_closed_chunk_readable() {
    let out = tmp("kill.mcap");
    let (mut child, _pty) = daemon_fed(&out, 3.0);
    signal(&child, libc::SIGKILL);
    let _ = child.wait();
    let bytes = std::fs::read(&out).unwrap();
    // No footer: a standard reader told not to insist on the end magic reads what was flushed.
    let (n, _) = packet_messages(&bytes, mcap::read::Options::IgnoreEndMagic.into());
    // 3 s of nine sensors at 60 Hz were fed; chunks close every second, so all but the last
    // second's packets must be there.
    assert!(
        n >= 2 * 9 * 60 - 60,
        "only {n} packets readable after SIGKILL"
    );
    // An indexed reader needs a summary, which the killed file lacks; `tier2 recover` writes
    // one over the same messages.
    assert!(!matches!(mcap::read::Summary::read(&bytes), Ok(Some(_))));
    let recovered = tmp("kill-recovered.mcap");
    let status = Command::new(env!("CARGO_BIN_EXE_tier2"))
        .arg("recover")
        .arg(&out)
        .arg(&recovered)
        .stderr(Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    let fixed = std::fs::read(&recovered).unwrap();
    let summary = mcap::read::Summary::read(&fixed)
        .unwrap()
        .expect("a summary");
    assert!(summary.chunk_indexes.len() >= 2);
    let (m, _) = packet_messages(&fixed, enumset::EnumSet::empty());
    assert_eq!(m, n, "recover keeps every readable packet");
    // The recovered file's log times are Unix times (issue 14).
    let first = summary.stats.unwrap().message_start_time;
    assert!(first > 1_600_000_000 * 1_000_000_000, "{first}");
}

#[test]
fn tier2_log_is_honoured_and_the_journal_gets_no_colour_codes() {
    let out = Command::new(env!("CARGO_BIN_EXE_tier2"))
        .args(["recover", "/nonexistent/in.mcap", "/tmp/out.mcap"])
        .env("TIER2_LOG", "off")
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("cannot read /nonexistent/in.mcap"), "{err}");
    // A run with warnings: at `off` none are printed, at the default they are, uncoloured.
    let run = |log: Option<&str>| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_tier2"));
        c.args([
            "run",
            "--port",
            "/nonexistent/tty",
            "--duration",
            "1.5",
            "--out",
        ])
        .arg(tmp("log.mcap"));
        if let Some(l) = log {
            c.env("TIER2_LOG", l);
        } else {
            c.env_remove("TIER2_LOG");
        }
        String::from_utf8_lossy(&c.output().unwrap().stderr).into_owned()
    };
    let quiet = run(Some("error"));
    assert!(!quiet.contains("WARN"), "{quiet}");
    let loud = run(None);
    assert!(
        loud.contains("WARN") && loud.contains("serial port unavailable"),
        "{loud}"
    );
    assert!(
        !loud.contains('\x1b'),
        "ANSI codes in non-terminal output: {loud:?}"
    );
}

#[test]
fn bad_arguments_and_config_exit_nonzero_with_the_reason() {
    let cfg = tmp("bad.toml");
    std::fs::write(&cfg, "[garment]\nsample_rate_hz = -1\n").unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_tier2"))
        .args(["run", "--port", "/dev/null", "--config"])
        .arg(&cfg)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("bad.toml") && err.contains("garment.sample_rate_hz"),
        "{err}"
    );

    let o = Command::new(env!("CARGO_BIN_EXE_tier2"))
        .args(["simulate", "--motion", "moonwalk"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    // clap refuses it naming the value and the motions there are.
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("invalid value 'moonwalk' for '--motion"),
        "{err}"
    );
    assert!(
        err.contains("natural") && err.contains("over-the-top"),
        "{err}"
    );
}

#[test]
fn replay_and_decode_read_a_capture_on_stdin() {
    use std::io::Write;
    let reads = tests::garment_reads(MotionChoice::Still, 8, 2.0).unwrap();
    let capture: Vec<u8> = reads.iter().flat_map(|c| c.bytes.iter().copied()).collect();
    let mut decoder = protocol::Decoder::new();
    let frames = decoder.feed(&capture).filter(|r| r.is_ok()).count();
    let out = tmp("stdin.mcap");
    let mut child = Command::new(env!("CARGO_BIN_EXE_tier2"))
        .args(["replay", "-", "--out"])
        .arg(&out)
        .stdin(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(&capture).unwrap();
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains(&format!("replayed {frames} packets")), "{err}");

    let mut child = Command::new(env!("CARGO_BIN_EXE_tier2"))
        .args(["decode", "-"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(&capture).unwrap();
    let o = child.wait_with_output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        text.lines()
            .filter(|l| l.starts_with("sensor ") && l.contains(" seq "))
            .count(),
        frames
    );
    assert!(
        text.contains(&format!("{frames} accepted, 0 rejected")),
        "{text}"
    );
}

#[test]
fn a_reader_that_goes_away_ends_the_output_quietly() {
    // `tier2 simulate --motion list | head -1`, `tier2 bench --json | jq …` that quits early:
    // the closed pipe is the reader's choice, not a failure, and must not be a panic.
    for args in [
        &["simulate", "--motion", "list"][..],
        &["decode", "-", "--json"][..],
    ] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_tier2"))
            .args(args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Close our end of stdout before the program writes anything.
        drop(child.stdout.take());
        if let Some(mut stdin) = child.stdin.take() {
            use std::io::Write;
            // A capture of a few frames for `decode -`, then end of input.
            let frames = protocol_frames();
            let _ = stdin.write_all(&frames);
        }
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            o.status.success(),
            "{args:?}: {:?}, stderr: {err}",
            o.status
        );
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

/// A few encoded data frames (a short simulated garment's bridge bytes).
fn protocol_frames() -> Vec<u8> {
    let reads = tests::garment_reads(MotionChoice::Still, 1, 0.5).unwrap();
    reads.iter().flat_map(|c| c.bytes.iter().copied()).collect()
}
