//! `tier2 joint` as a process: a good pair of logs gives one quaternion row per input row from
//! identity; bad files exit non-zero with a message naming the file, line and column; the CLI
//! parses `--dof` and the lever arms.

use std::path::PathBuf;
use std::process::{Command, Output};

use clap::Parser;
use tier2_daemon::cli::{Cli, Command as Sub, DofArg};

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tier2-joint-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn write(name: &str, text: &str) -> PathBuf {
    let p = tmp(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// A still pair then a slow turn of b about z: `rows` rows at 50 Hz.
fn log(rows: usize, turn: f64) -> String {
    let mut s = String::from("t,gx,gy,gz,ax,ay,az\n");
    for i in 0..rows {
        s += &format!("{:.2},0,0,{turn},0,0,9.81\n", i as f64 * 0.02);
    }
    s
}

fn joint(a: &PathBuf, b: &PathBuf, out: &PathBuf, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tier2"))
        .args(["joint", "--a"])
        .arg(a)
        .arg("--b")
        .arg(b)
        .arg("--out")
        .arg(out)
        .args(["--rate", "50"])
        .args(extra)
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn good_logs_give_one_row_per_pair_from_identity() {
    // Columns in another order, an extra column and a byte-order mark: found by name.
    let a = write("good.a.csv", &log(100, 0.0));
    let mut b_text = String::from("\u{feff}temp,gz,gx,gy,t,ax,ay,az\n");
    for i in 0..100 {
        b_text += &format!("21.5,0.5,0,0,{:.2},0,0,9.81\n", i as f64 * 0.02);
    }
    let b = write("good.b.csv", &b_text);
    let out = tmp("good.out.csv");
    let o = joint(
        &a,
        &b,
        &out,
        &[
            "--dof",
            "1",
            "--lever-a=-0.1,0,0.02",
            "--lever-b=0.1,0,0.02",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "t,qw,qx,qy,qz");
    assert_eq!(lines.len(), 101);
    assert_eq!(lines[1], "0.000000,1.0000000,0.0000000,0.0000000,0.0000000");
    // b turns at 0.5 rad/s about z for 1.98 s: b's frame in a's is that turn (qz = sin(θ/2)).
    let last: Vec<f64> = lines[100].split(',').map(|f| f.parse().unwrap()).collect();
    let expected = (0.5f64 * 1.98 / 2.0).sin();
    assert!(
        (last[4] - expected).abs() < 0.02,
        "{last:?} vs qz {expected}"
    );
}

fn assert_fails(o: &Output, needles: &[&str]) {
    assert!(!o.status.success(), "expected failure");
    let e = stderr(o);
    for n in needles {
        assert!(e.contains(n), "`{n}` not in: {e}");
    }
    assert!(!e.contains("panicked"), "{e}");
}

#[test]
fn missing_column_is_named() {
    let a = write("nocol.a.csv", "t,gx,gy,ax,ay,az\n0,0,0,0,0,9.81\n");
    let b = write("nocol.b.csv", &log(1, 0.0));
    let o = joint(&a, &b, &tmp("nocol.out"), &[]);
    assert_fails(&o, &["nocol.a.csv", "line 1", "no column `gz`"]);
}

#[test]
fn garbage_number_names_line_and_column() {
    let a = write("garbage.a.csv", &log(5, 0.0));
    let b = write(
        "garbage.b.csv",
        "t,gx,gy,gz,ax,ay,az\n0,0,0,0,0,0,9.81\n0.02,0,zero,0,0,0,9.81\n",
    );
    let o = joint(&a, &b, &tmp("garbage.out"), &[]);
    assert_fails(&o, &["garbage.b.csv", "line 3, column 3 (`gy`)", "`zero`"]);
}

#[test]
fn mismatched_lengths_are_reported() {
    let a = write("len.a.csv", &log(10, 0.0));
    let b = write("len.b.csv", &log(9, 0.0));
    let o = joint(&a, &b, &tmp("len.out"), &[]);
    assert_fails(
        &o,
        &[
            "do not pair up",
            "len.a.csv has 10 data rows",
            "len.b.csv has 9",
        ],
    );
}

#[test]
fn rows_that_do_not_pair_in_time_are_reported() {
    let a = write("time.a.csv", &log(10, 0.0));
    // b's clock jumps by 15 ms (more than half a 20-ms sample) from its 6th row on.
    let mut shifted = String::from("t,gx,gy,gz,ax,ay,az\n");
    for i in 0..10 {
        let t = i as f64 * 0.02 + if i >= 5 { 0.015 } else { 0.0 };
        shifted += &format!("{t:.3},0,0,0,0,0,9.81\n");
    }
    let b = write("time.b.csv", &shifted);
    let o = joint(&a, &b, &tmp("time.out"), &[]);
    assert_fails(&o, &["do not pair up", "time.b.csv line 7 has t = 0.115"]);
}

#[test]
fn empty_files_and_header_only_files_are_refused() {
    let good = write("empty.good.csv", &log(3, 0.0));
    let empty = write("empty.csv", "");
    assert_fails(
        &joint(&empty, &good, &tmp("empty.out"), &[]),
        &["empty.csv", "the file is empty"],
    );
    let header = write("header.csv", "t,gx,gy,gz,ax,ay,az\n");
    assert_fails(
        &joint(&good, &header, &tmp("header.out"), &[]),
        &["header.csv", "no data rows"],
    );
}

#[test]
fn non_finite_values_wrong_widths_and_binary_junk_are_refused() {
    let good = write("junk.good.csv", &log(3, 0.0));
    let nan = write("nan.csv", "t,gx,gy,gz,ax,ay,az\n0,0,0,0,NaN,0,9.81\n");
    assert_fails(
        &joint(&good, &nan, &tmp("nan.out"), &[]),
        &["nan.csv", "line 2, column 5 (`ax`)"],
    );
    let short = write("short.csv", "t,gx,gy,gz,ax,ay,az\n0,0,0,0,0,9.81\n");
    assert_fails(
        &joint(&good, &short, &tmp("short.out"), &[]),
        &["short.csv", "line 2", "6 comma-separated fields"],
    );
    let junk = tmp("junk.csv");
    std::fs::write(&junk, [0xff, 0xfe, 0x00, 0x80, b'\n', 0xc3]).unwrap();
    assert_fails(
        &joint(&good, &junk, &tmp("junk.out"), &[]),
        &["junk.csv", "line 1"],
    );
    let huge = write(
        "huge.csv",
        "t,gx,gy,gz,ax,ay,az\n0,0,0,0,0,0,9.81\n0.02,5000,0,0,0,0,9.81\n0.04,0,0,0,0,0,9.81\n",
    );
    assert_fails(
        &joint(&good, &huge, &tmp("huge.out"), &[]),
        &["huge.csv line 3", "sensor b: gyro"],
    );
}

#[test]
fn cli_parses_dof_and_lever_arms() {
    let cli = Cli::try_parse_from([
        "tier2",
        "joint",
        "--a",
        "a.csv",
        "--b",
        "b.csv",
        "--out",
        "o.csv",
        "--rate",
        "50",
        "--dof",
        "2",
        "--lever-a=-0.1,0,0.02",
        "--lever-b=0.1,0,0.02",
    ])
    .unwrap();
    let Sub::Joint(args) = cli.command else {
        panic!("not joint")
    };
    assert_eq!(args.dof, DofArg::Two);
    assert_eq!(args.lever_a, Some([-0.1, 0.0, 0.02]));
    assert_eq!(args.lever_b, Some([0.1, 0.0, 0.02]));
    // One lever arm without the other, an unknown dof, a malformed vector: refused by clap.
    let base = [
        "tier2", "joint", "--a", "a", "--b", "b", "--out", "o", "--rate", "50",
    ];
    for extra in [
        &["--lever-a=0,0,0"][..],
        &["--dof", "4"],
        &["--lever-a=1,2", "--lever-b=0,0,0"],
    ] {
        assert!(
            Cli::try_parse_from(base.iter().chain(extra.iter())).is_err(),
            "{extra:?}"
        );
    }
}
