//! `tier2 fuse` and `tier2 joint` on time columns in other units than seconds (issue 27): the
//! unit read from the header name or `--time-unit`, a `--rate` that contradicts the times
//! refused with both numbers, milliseconds under a bare `t` refused with the unit's flag named
//! (they used to be integrated as seconds: exit 0, heading 90° off), and gzip-compressed logs.
//!
//! The log: a level board turning about the vertical at 0.5 rad/s in the earth field, exact
//! values (as `data/make_pandas_imu.py` writes it), so the heading 0.5·t is the truth.

use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Stdio};

mod common;
use common::{s, tier2};

fn dir() -> PathBuf {
    common::scratch_dir("time-columns")
}

/// `seconds` of the turning board at `rate` Hz, the time column named `t_name`, its values
/// times `scale` (1000 for milliseconds).
fn turning_log(rate: f64, seconds: f64, t_name: &str, scale: f64) -> String {
    let mut text = format!("{t_name},gx,gy,gz,ax,ay,az,mx,my,mz\n");
    for i in 0..(rate * seconds) as usize {
        let t = i as f64 / rate;
        let psi = 0.5 * t;
        text += &format!(
            "{},0,0,0.5,0,0,9.81,{},{},-40\n",
            t * scale,
            20.0 * psi.sin(),
            20.0 * psi.cos()
        );
    }
    text
}

fn write(name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir().join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

fn gzip(text: &str) -> Vec<u8> {
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    e.write_all(text.as_bytes()).unwrap();
    e.finish().unwrap()
}

/// `tier2 fuse` on `bytes` (as file `name`): exit status, stderr, output rows `t,qw,qx,qy,qz`.
fn fuse(name: &str, bytes: &[u8], extra: &[&str]) -> (bool, String, Vec<[f64; 5]>) {
    let imu = write(name, bytes);
    let out = dir().join(format!("{name}.est.csv"));
    let _ = std::fs::remove_file(&out);
    let mut args = vec!["fuse", "--imu", s(&imu), "--out", s(&out)];
    args.extend_from_slice(extra);
    let r = tier2(&args);
    let err = String::from_utf8_lossy(&r.stderr).into_owned();
    assert_ne!(r.status.code(), Some(101), "{name} panicked: {err}");
    let rows = std::fs::read_to_string(&out)
        .map(|text| {
            text.lines()
                .skip(1)
                .map(|l| {
                    let v: Vec<f64> = l.split(',').map(|f| f.parse().unwrap()).collect();
                    [v[0], v[1], v[2], v[3], v[4]]
                })
                .collect()
        })
        .unwrap_or_default();
    (r.status.success(), err, rows)
}

/// Largest heading error (°) after 1 s: the truth is 0.5·t about the vertical.
fn max_error(rows: &[[f64; 5]]) -> f64 {
    rows.iter()
        .filter(|r| r[0] >= 1.0)
        .map(|r| {
            let h = 0.5 * r[0];
            let w = r[1] * (h / 2.0).cos() + r[4] * (h / 2.0).sin();
            2.0 * w.abs().min(1.0).acos().to_degrees()
        })
        .fold(0.0, f64::max)
}

#[test]
fn a_named_unit_is_read_in_that_unit() {
    for (name, scale) in [("t_ms", 1e3), ("timestamp_us", 1e6), ("t_ns", 1e9)] {
        let log = turning_log(100.0, 5.0, name, scale);
        let (ok, err, rows) = fuse(&format!("{name}.csv"), log.as_bytes(), &[]);
        assert!(ok, "{name}: {err}");
        assert_eq!(rows.len(), 500);
        // The output's t is in seconds.
        assert!((rows[100][0] - 1.0).abs() < 1e-9, "{name}: {:?}", rows[100]);
        let e = max_error(&rows);
        assert!(e < 0.5, "{name}: max error {e}°");
    }
}

#[test]
fn milliseconds_under_a_bare_t_are_refused_with_the_flag_named() {
    // At 100 Hz this used to exit 0 with the heading up to 90° off; at 50 Hz it said "a sample
    // period of 20 s" and no more.
    for (rate, spacing, hz) in [
        (100.0, "10 s (0.1 Hz)", "100 Hz"),
        (50.0, "20 s (0.05 Hz)", "50 Hz"),
    ] {
        let log = turning_log(rate, 5.0, "t", 1e3);
        let (ok, err, _) = fuse("bare_ms.csv", log.as_bytes(), &[]);
        assert!(!ok, "{rate} Hz in ms under `t` accepted");
        assert!(
            err.contains(&format!("median spacing is {spacing}")),
            "{err}"
        );
        assert!(
            err.contains(&format!("in ms it would be {hz}: give --time-unit ms")),
            "{err}"
        );
        // The flag reads it right, and says so.
        let (ok, err, rows) = fuse("bare_ms.csv", log.as_bytes(), &["--time-unit", "ms"]);
        assert!(ok, "{err}");
        assert!(
            err.contains("--time-unit ms: the `t` column is read in ms"),
            "{err}"
        );
        assert!(max_error(&rows) < 0.5);
    }
}

#[test]
fn the_flag_overrides_the_header_and_says_so() {
    // Named seconds, written in milliseconds.
    let log = turning_log(100.0, 3.0, "t_s", 1e3);
    let (ok, err, rows) = fuse("wrong_name.csv", log.as_bytes(), &["--time-unit", "ms"]);
    assert!(ok, "{err}");
    assert!(
        err.contains("--time-unit ms overrides the s that the column name `t_s` says"),
        "{err}"
    );
    assert!(max_error(&rows) < 0.5);
    // A unit the header names is taken at its word: 10 "s" steps are the filters' limit.
    let (ok, err, _) = fuse("wrong_name.csv", log.as_bytes(), &[]);
    assert!(ok, "{err}");
    let no_t = "gx,gy,gz,ax,ay,az\n0,0,0,0,0,9.8\n0,0,0,0,0,9.8\n";
    let (ok, err, _) = fuse(
        "no_t.csv",
        no_t.as_bytes(),
        &["--rate", "50", "--time-unit", "ms"],
    );
    assert!(!ok && err.contains("--time-unit ms but"), "{err}");
}

#[test]
fn a_rate_that_contradicts_the_times_is_refused_with_both_numbers() {
    let log = turning_log(50.0, 3.0, "t", 1.0);
    let (ok, err, _) = fuse("rate.csv", log.as_bytes(), &["--rate", "100"]);
    assert!(!ok, "--rate 100 on 50-Hz times accepted");
    assert!(
        err.contains("--rate 100 Hz but the `t` column's median spacing is 20 ms (50 Hz)"),
        "{err}"
    );
    let (ok, err, _) = fuse("rate.csv", log.as_bytes(), &["--rate", "50"]);
    assert!(ok, "{err}");
}

#[test]
fn gzip_logs_are_read_from_files_and_stdin() {
    let log = turning_log(50.0, 4.0, "t", 1.0);
    let (ok, err, plain) = fuse("plain.csv", log.as_bytes(), &[]);
    assert!(ok, "{err}");
    let (ok, err, gz) = fuse("log.csv.gz", &gzip(&log), &[]);
    assert!(ok, "{err}");
    assert_eq!(gz, plain);
    let mut child = Command::new(env!("CARGO_BIN_EXE_tier2"))
        .args(["fuse", "--imu", "-", "--out", "-"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(&gzip(&log)).unwrap();
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(String::from_utf8(o.stdout).unwrap().lines().count(), 201);
    // A `.gz` name on a plain file is refused, not read as text with a UTF-8 error.
    let (ok, err, _) = fuse("plain.csv.gz", log.as_bytes(), &[]);
    assert!(
        !ok && err.contains("is named .gz but is not gzip-compressed"),
        "{err}"
    );
}

/// A still pair then b turning at 0.5 rad/s about z, `rate` Hz, time column `t_name` × `scale`.
fn joint_log(rows: usize, rate: f64, turn: f64, t_name: &str, scale: f64) -> String {
    let mut text = format!("{t_name},gx,gy,gz,ax,ay,az\n");
    for i in 0..rows {
        text += &format!("{},0,0,{turn},0,0,9.81\n", i as f64 / rate * scale);
    }
    text
}

fn joint(a: &[u8], b: &[u8], names: (&str, &str), extra: &[&str]) -> (bool, String, String) {
    let (pa, pb) = (write(names.0, a), write(names.1, b));
    let out = dir().join(format!("{}.rel.csv", names.0));
    let _ = std::fs::remove_file(&out);
    let mut args = vec!["joint", "--a", s(&pa), "--b", s(&pb), "--out", s(&out)];
    args.extend_from_slice(extra);
    let r = tier2(&args);
    let err = String::from_utf8_lossy(&r.stderr).into_owned();
    assert_ne!(r.status.code(), Some(101), "panicked: {err}");
    let text = std::fs::read_to_string(&out).unwrap_or_default();
    (r.status.success(), err, text)
}

#[test]
fn joint_refuses_a_rate_against_its_times() {
    // 50-Hz data, --rate 100: it used to exit 0 with b's turn halved (48° off after 4 s).
    let a = joint_log(200, 50.0, 0.0, "t", 1.0);
    let b = joint_log(200, 50.0, 0.5, "t", 1.0);
    let (ok, err, _) = joint(
        a.as_bytes(),
        b.as_bytes(),
        ("r.a.csv", "r.b.csv"),
        &["--rate", "100"],
    );
    assert!(!ok, "--rate 100 on 50-Hz logs accepted");
    assert!(
        err.contains("r.a.csv: --rate 100 Hz but the `t` column's median spacing is 20 ms (50 Hz)"),
        "{err}"
    );
    let (ok, err, _) = joint(
        a.as_bytes(),
        b.as_bytes(),
        ("r.a.csv", "r.b.csv"),
        &["--rate", "50"],
    );
    assert!(ok, "{err}");
}

#[test]
fn joint_reads_milliseconds_and_gzip() {
    let a = joint_log(200, 50.0, 0.0, "t_ms", 1e3);
    let b = joint_log(200, 50.0, 0.5, "timestamp_ms", 1e3);
    let (ok, err, text) = joint(
        &gzip(&a),
        b.as_bytes(),
        ("ms.a.csv.gz", "ms.b.csv"),
        &["--rate", "50", "--dof", "1"],
    );
    assert!(ok, "{err}");
    let last: Vec<f64> = text
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|f| f.parse().unwrap())
        .collect();
    // t in seconds; b turned 0.5 rad/s for 3.98 s about z.
    assert!((last[0] - 3.98).abs() < 1e-6, "{last:?}");
    let expected = (0.5f64 * 3.98 / 2.0).sin();
    assert!(
        (last[4] - expected).abs() < 0.02,
        "{last:?} vs qz {expected}"
    );
    // The same in a bare `t`: refused with the hint, read with the flag.
    let a = joint_log(200, 50.0, 0.0, "t", 1e3);
    let (ok, err, _) = joint(
        a.as_bytes(),
        b.as_bytes(),
        ("bare.a.csv", "bare.b.csv"),
        &["--rate", "50"],
    );
    assert!(!ok && err.contains("give --time-unit ms"), "{err}");
    let (ok, err, _) = joint(
        a.as_bytes(),
        b.as_bytes(),
        ("bare.a.csv", "bare.b.csv"),
        &["--rate", "50", "--time-unit", "ms"],
    );
    assert!(ok, "{err}");
}
