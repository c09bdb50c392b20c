//! `tier2 import` on real people (issue 28): the first 5 s of one trial of the Kiel full-body
//! recordings (`data/fullbody_slice/`: 1 s standing, then walking; the ten sensors the map
//! names and the optical truth; Warmerdam et al., Sensors 2021, 21(17):5833 and Data 2022,
//! 7(10):136, participant pp002, `walk_preferred`), with the committed map
//! `docs/fullbody-map.toml`; and the errors of bad maps and CSVs.

use std::io::Read;
use std::path::{Path, PathBuf};

mod common;
use common::{fails_with, ok, s};

const SLICE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/fullbody_slice");
const MAP: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/fullbody-map.toml");
const COLUMNS: &str = "t,knee_flex_l,knee_flex_r,hip_flex_l,hip_flex_r,elbow_flex_l,elbow_flex_r";

fn dir() -> PathBuf {
    common::scratch_dir("import")
}

fn gunzip(path: &Path) -> String {
    let mut s = String::new();
    flate2::read::GzDecoder::new(std::fs::File::open(path).unwrap())
        .read_to_string(&mut s)
        .unwrap();
    s
}

/// Rows of a CSV with a header, as numbers (`nan` allowed).
fn table(text: &str) -> (String, Vec<Vec<f64>>) {
    let mut lines = text.lines();
    let header = lines.next().unwrap().to_string();
    let rows = lines
        .map(|l| l.split(',').map(|f| f.parse::<f64>().unwrap()).collect())
        .collect();
    (header, rows)
}

/// Offset-removed RMS and RMS of estimate − truth in one column, over the truth's finite rows
/// (both on the IMU clock, row for row).
fn errors(est: &[Vec<f64>], truth: &[Vec<f64>], col: usize) -> (f64, f64, usize) {
    let d: Vec<f64> = est
        .iter()
        .zip(truth)
        .filter(|(_, t)| t[col].is_finite())
        .map(|(e, t)| e[col] - t[col])
        .collect();
    let n = d.len() as f64;
    let mean = d.iter().sum::<f64>() / n;
    let ormse = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
    let rmse = (d.iter().map(|x| x * x).sum::<f64>() / n).sqrt();
    (ormse, rmse, d.len())
}

#[test]
fn a_real_walk_becomes_angles_near_the_optical_truth() {
    let out = dir().join("angles.csv");
    let mcap = dir().join("walk.mcap");
    ok(&[
        "import",
        SLICE,
        "--map",
        MAP,
        "--angles",
        s(&out),
        "--out",
        s(&mcap),
    ]);
    let (header, est) = table(&std::fs::read_to_string(&out).unwrap());
    assert_eq!(header, COLUMNS);
    assert_eq!(est.len(), 1000, "one row per IMU sample");
    assert!(est.iter().flatten().all(|v| v.is_finite()));
    let (_, truth) = table(&gunzip(&Path::new(SLICE).join("truth.csv.gz")));
    // Truth rows start at the IMU's second sample on this trial's clock.
    let offset = est
        .iter()
        .position(|r| (r[0] - truth[0][0]).abs() < 1e-6)
        .unwrap();
    let est = &est[offset..offset + truth.len()];
    // Bounds: 1.6–3× what the code reaches on this slice (knees 2.4/2.6°, hips 2.7/1.6°,
    // elbows 0.6/1.7° offset-removed); the scorer's peers reach 2.5–3° on the knees and hips
    // of whole trials (docs/body.md).
    for (col, name, max_ormse, max_rmse) in [
        (1, "left knee", 4.5, 6.5),
        (2, "right knee", 4.5, 6.5),
        (3, "left hip", 4.5, 10.0),
        (4, "right hip", 4.0, 12.0),
        (5, "left elbow", 2.0, 20.0),
        (6, "right elbow", 3.0, 20.0),
    ] {
        let (ormse, rmse, n) = errors(est, &truth, col);
        assert!(n > 250, "{name}: {n} rows of truth");
        assert!(ormse < max_ormse, "{name}: offset-removed RMSE {ormse:.2}°");
        assert!(rmse < max_rmse, "{name}: RMSE {rmse:.2}°");
    }
    // The recording: the body through the recorder of tier2 run, readable by its reader.
    let rec = tier2_recording::reader::read(
        &mcap,
        tier2_recording::reader::Want {
            scene: true,
            orientation: true,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(rec.scene.len() >= 240, "{} figures in 5 s", rec.scene.len());
    // The nine garment segments' orientations (sensor id = segment index), for export.
    assert_eq!(rec.orientation.len(), 9, "{:?}", rec.orientation.keys());
}

/// A copy of the slice, plain CSVs, with `edit` applied to the text of one file.
fn edited_copy(tag: &str, file: &str, edit: impl Fn(String) -> String) -> PathBuf {
    let d = dir().join(tag);
    std::fs::create_dir_all(&d).unwrap();
    for e in std::fs::read_dir(SLICE).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_str().unwrap();
        let Some(plain) = name.strip_suffix(".gz") else {
            continue; // the slice's README
        };
        let mut text = gunzip(&p);
        if plain == file {
            text = edit(text);
        }
        std::fs::write(d.join(plain), text).unwrap();
    }
    d
}

#[test]
fn bad_maps_and_csvs_are_named_with_file_and_line() {
    // A CSV row that is not numbers: the file and its line.
    let d = edited_copy("bad_csv", "imu_left_thigh.csv", |t| {
        t.replacen("\n0.5,", "\n0.5x,", 1)
    });
    fails_with(
        &["import", s(&d), "--map", MAP, "--angles", "/dev/null"],
        "imu_left_thigh.csv",
    );
    fails_with(
        &["import", s(&d), "--map", MAP, "--angles", "/dev/null"],
        "line 102",
    );
    // A file the map names is missing.
    let d = edited_copy("missing", "none", |t| t);
    std::fs::remove_file(d.join("imu_pelvis.csv")).unwrap();
    fails_with(
        &["import", s(&d), "--map", MAP, "--angles", "/dev/null"],
        "names `imu_pelvis.csv` (pelvis)",
    );
    // Map errors: syntax (its line), an unknown segment, a bad axis.
    let map = dir().join("bad.toml");
    std::fs::write(
        &map,
        "[[sensor]]\nfile = \"imu_pelvis.csv\"\nsegment = pelvis\n",
    )
    .unwrap();
    fails_with(
        &["import", SLICE, "--map", s(&map), "--angles", "/dev/null"],
        "line 3",
    );
    fails_with(
        &["import", SLICE, "--map", s(&map), "--angles", "/dev/null"],
        "bad.toml",
    );
    std::fs::write(
        &map,
        "[[sensor]]\nfile = \"imu_pelvis.csv\"\nsegment = \"tail\"\n",
    )
    .unwrap();
    fails_with(
        &["import", SLICE, "--map", s(&map), "--angles", "/dev/null"],
        "unknown segment `tail`",
    );
    std::fs::write(
        &map,
        "[[sensor]]\nfile = \"imu_pelvis.csv\"\nsegment = \"pelvis\"\nfront = \"forward\"\n",
    )
    .unwrap();
    fails_with(
        &["import", SLICE, "--map", s(&map), "--angles", "/dev/null"],
        "`front = \"forward\"` is not a sensor axis",
    );
    // Nothing to write.
    fails_with(&["import", SLICE, "--map", MAP], "nothing to write");
}

/// The left hip's offset-removed RMSE of an import of `d` against the slice's truth.
fn left_hip_ormse(d: &Path, tag: &str) -> f64 {
    let out = dir().join(format!("{tag}.csv"));
    ok(&["import", s(d), "--map", MAP, "--angles", s(&out)]);
    let (_, est) = table(&std::fs::read_to_string(&out).unwrap());
    assert!(est.iter().flatten().all(|v| v.is_finite()), "{tag}");
    let (_, truth) = table(&gunzip(&Path::new(SLICE).join("truth.csv.gz")));
    let offset = est
        .iter()
        .position(|r| (r[0] - truth[0][0]).abs() < 1e-6)
        .unwrap();
    errors(&est[offset..offset + truth.len()], &truth, 3).0
}

/// Headings come from the magnetometers only where the field is one field (docs/body.md,
/// step 3): a left thigh without a magnetometer, or with its field turned by up to 120° along
/// the recording (a disturbance), still imports, through the body's anchor, within the same
/// bound as the undisturbed recording.
#[test]
fn an_absent_or_disturbed_magnetometer_never_breaks_the_import() {
    let file = "imu_left_thigh.csv";
    let none = edited_copy("no_mag", file, |text| {
        text.lines()
            .map(|l| l.split(',').take(7).collect::<Vec<_>>().join(",") + "\n")
            .collect()
    });
    let bent = edited_copy("bent_mag", file, |text| {
        let n = text.lines().count() as f64;
        text.lines()
            .enumerate()
            .map(|(i, l)| {
                let mut f: Vec<String> = l.split(',').map(str::to_string).collect();
                if i > 0 {
                    let a = (120.0 * i as f64 / n).to_radians();
                    let (x, y): (f64, f64) = (f[7].parse().unwrap(), f[8].parse().unwrap());
                    f[7] = (x * a.cos() - y * a.sin()).to_string();
                    f[8] = (x * a.sin() + y * a.cos()).to_string();
                }
                f.join(",") + "\n"
            })
            .collect()
    });
    for (d, tag) in [(none, "no_mag"), (bent, "bent_mag")] {
        let e = left_hip_ormse(&d, tag);
        assert!(e < 4.5, "{tag}: left hip offset-removed RMSE {e:.2}°");
    }
}
