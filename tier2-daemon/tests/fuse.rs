//! `tier2 fuse` on the CSV files people actually have (issues 14 and 15): a pandas-written log,
//! Excel's byte-order mark, a 6-axis log, a gap in `t`, and refused input.
//!
//! `data/pandas_imu.csv` is written by `data/make_pandas_imu.py` with pandas' default
//! `to_csv()`: an unnamed index column first, columns out of order, an extra `label` column. The
//! motion is a level board turning about the vertical at 0.5 rad/s, heading 0.5·t, in the earth
//! field (exact values), so the truth is known at every row.

use std::path::PathBuf;

mod common;
use common::{s, tier2};

fn dir() -> PathBuf {
    common::scratch_dir("fuse")
}

const PANDAS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/pandas_imu.csv");

/// Run fuse on `csv` (written to a file named `name`) and return (stderr, rows of t,q).
fn fuse(name: &str, csv: &str, extra: &[&str]) -> (String, Vec<[f64; 5]>) {
    let imu = dir().join(name);
    std::fs::write(&imu, csv).unwrap();
    let out = dir().join(format!("{name}.est.csv"));
    let mut args = vec!["fuse", "--imu", s(&imu), "--out", s(&out)];
    args.extend_from_slice(extra);
    let r = tier2(&args);
    let err = String::from_utf8_lossy(&r.stderr).into_owned();
    assert!(r.status.success(), "fuse {name} failed: {err}");
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t,qw,qx,qy,qz"));
    let rows = lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|f| f.parse().unwrap()).collect();
            [v[0], v[1], v[2], v[3], v[4]]
        })
        .collect();
    (err, rows)
}

/// Error angle (°) between an output row and the truth: heading 0.5·t about the vertical.
fn error_deg(r: &[f64; 5]) -> f64 {
    let h = 0.5 * r[0];
    let (tw, tz) = ((h / 2.0).cos(), (h / 2.0).sin());
    // w of q · truth⁻¹.
    let w = r[1] * tw + r[4] * tz;
    let _ = (r[2], r[3]);
    2.0 * w.abs().min(1.0).acos().to_degrees()
}

fn max_error_after(rows: &[[f64; 5]], t0: f64) -> f64 {
    rows.iter()
        .filter(|r| r[0] >= t0)
        .map(error_deg)
        .fold(0.0, f64::max)
}

fn pandas() -> String {
    std::fs::read_to_string(PANDAS).unwrap()
}

#[test]
fn pandas_csv_by_header_names_with_t() {
    let csv = pandas();
    assert!(
        csv.starts_with(",label,t,"),
        "fixture is pandas' default format"
    );
    // No --rate: the steps come from t.
    let (_, rows) = fuse("pandas.csv", &csv, &[]);
    assert_eq!(rows.len(), 500);
    assert_eq!(rows[1][0], 0.02);
    // Exact data: the heading is right from the first seconds on (measured max 0.00° after 1 s).
    let e = max_error_after(&rows, 1.0);
    assert!(e < 0.5, "max error after 1 s: {e}°");
}

#[test]
fn utf8_bom_is_accepted() {
    let (_, rows) = fuse("bom.csv", &format!("\u{feff}{}", pandas()), &[]);
    assert_eq!(rows.len(), 500);
    assert!(max_error_after(&rows, 1.0) < 0.5);
}

#[test]
fn six_axis_log_without_magnetometer_columns() {
    // Drop mx,my,mz (the last three columns) and the index.
    let csv: String = pandas()
        .lines()
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            format!("{}\n", f[1..f.len() - 3].join(","))
        })
        .collect();
    assert!(csv.starts_with("label,t,ax,ay,az,gx,gy,gz\n"));
    let (_, rows) = fuse("six.csv", &csv, &[]);
    assert_eq!(rows.len(), 500);
    // 6-axis: heading starts at 0 (the truth's at t = 0) and follows the exact gyro; the
    // inclination is level throughout. The first row's gyro step (0.5 rad/s over one period,
    // 0.57°) puts the estimate one sample ahead, and without a field nothing pulls it back:
    // measured 0.574°.
    let e = max_error_after(&rows, 0.0);
    assert!(e < 0.85, "6-axis max error {e}°");
}

#[test]
fn a_gap_in_t_restarts_the_filter_with_a_warning() {
    // Rows 200..300 (t = 4 s … 6 s) missing: a 2-s gap, over which the board turned 1 rad.
    let csv: String = pandas()
        .lines()
        .enumerate()
        .filter(|(i, _)| !(201..301).contains(i))
        .map(|(_, l)| format!("{l}\n"))
        .collect();
    let (err, rows) = fuse("gap.csv", &csv, &["--rate", "50"]);
    assert_eq!(rows.len(), 400);
    assert!(err.contains("gap in t"), "no gap warning: {err}");
    // Integrated across the gap as one 20-ms step, the heading would be 57° off; restarted,
    // the filter takes its heading from the field again within a second.
    let e = max_error_after(&rows, 7.0);
    assert!(e < 0.5, "max error after the gap: {e}°");
    // Without t, the same rows at --rate would miss the gap: shown by the error it leaves.
    let no_t: String = csv
        .lines()
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            format!("{}\n", [&f[3..]].concat().join(","))
        })
        .collect();
    let imu = dir().join("gap_no_t.csv");
    std::fs::write(&imu, no_t).unwrap();
    let out = dir().join("gap_no_t.est.csv");
    let r = tier2(&["fuse", "--imu", s(&imu), "--out", s(&out)]);
    assert!(!r.status.success(), "no t and no --rate must be refused");
    assert!(String::from_utf8_lossy(&r.stderr).contains("--rate"));
}

#[test]
fn offline_smoothing_runs_on_the_same_files() {
    let (_, rows) = fuse("off.csv", &pandas(), &["--offline"]);
    assert_eq!(rows.len(), 500);
    let e = max_error_after(&rows, 0.0);
    assert!(e < 0.5, "offline max error {e}°");
}

fn refused(name: &str, csv: &str, extra: &[&str], needle: &str) {
    let imu = dir().join(name);
    std::fs::write(&imu, csv).unwrap();
    let out = dir().join(format!("{name}.est.csv"));
    let mut args = vec!["fuse", "--imu", s(&imu), "--out", s(&out)];
    args.extend_from_slice(extra);
    let r = tier2(&args);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success(), "{name}: accepted");
    assert_ne!(r.status.code(), Some(101), "{name}: panicked: {err}");
    assert!(err.contains(needle), "{name}: {needle:?} not in {err}");
}

#[test]
fn bad_input_is_refused_with_line_and_column() {
    let head = "t,gx,gy,gz,ax,ay,az\n";
    refused("empty.csv", "", &["--rate", "100"], "empty");
    refused("header_only.csv", head, &["--rate", "100"], "no data rows");
    refused(
        "huge.csv",
        &format!("{head}0,0,0,0,0,0,9.8\n0.01,1e300,0,0,0,0,9.8\n"),
        &[],
        "line 3, column 2 (`gx`)",
    );
    refused(
        "text.csv",
        &format!("{head}0,0,0,0,0,0,9.8\n0.01,0,0,0,0,abc,9.8\n"),
        &[],
        "line 3, column 6 (`ay`): not a number",
    );
    refused(
        "backwards.csv",
        &format!("{head}0,0,0,0,0,0,9.8\n0.01,0,0,0,0,0,9.8\n0.005,0,0,0,0,0,9.8\n"),
        &[],
        "line 4: t = 0.005 does not increase",
    );
    let no_t = "gx,gy,gz,ax,ay,az\n0,0,0,0,0,9.8\n0,0,0,0,0,9.8\n";
    refused("slow.csv", no_t, &["--rate", "0.001"], "longer than");
    refused("zero.csv", no_t, &["--rate", "0"], "positive");
    refused("missing.csv", "t,gx,gy,ax,ay,az\n", &[], "no column `gz`");
}
