//! `tier2 fuse`: offline orientation for any IMU log (the format of BROAD,
//! `../shared/data/broad`, scored by `shared/bench/broad_eval.py`).
//!
//! Input: CSV with header `t,gx,gy,gz,ax,ay,az,mx,my,mz` (s, rad/s, m/s², µT, sensor frame).
//! Output: CSV `t,qw,qx,qy,qz`, one row per input row, sensor → ENU, scalar first. Filters that
//! need compass words (the thesis filter) get an emulated HMC6343 computing them from accel +
//! mag at `--compass-rate`; empty magnetometer columns mean 6-axis mode where the filter has
//! one.

use std::io::{BufRead, Write};

use anyhow::{bail, Context, Result};
use fusion::{CompassEmulatorConfig, ImuSample, OrientationEstimator, WithCompassEmulation};

use crate::config::FilterChoice;

/// One parsed row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuRow {
    /// Time, s.
    pub t: f64,
    /// Gyro, rad/s.
    pub gyro: [f32; 3],
    /// Accelerometer, m/s².
    pub accel: [f32; 3],
    /// Magnetometer, µT, if the row has one.
    pub mag: Option<[f32; 3]>,
}

/// Why a log could not be read.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ImuLogError {
    /// The first line is not the expected header.
    #[error("line 1: header must be `t,gx,gy,gz,ax,ay,az,mx,my,mz`, got `{0}`")]
    Header(String),
    /// A row with the wrong number of fields.
    #[error("line {line}: expected 10 comma-separated fields, got {got}")]
    FieldCount {
        /// 1-based line number.
        line: usize,
        /// Fields found.
        got: usize,
    },
    /// A field that is not a number.
    #[error("line {line}: field `{field}` is not a number: `{text}`")]
    NotANumber {
        /// 1-based line number.
        line: usize,
        /// Column name.
        field: &'static str,
        /// The text found.
        text: String,
    },
    /// NaN or infinity.
    #[error("line {line}: field `{field}` is {text}; NaN and infinity are refused")]
    NotFinite {
        /// 1-based line number.
        line: usize,
        /// Column name.
        field: &'static str,
        /// The text found.
        text: String,
    },
    /// Some but not all magnetometer fields empty.
    #[error("line {line}: magnetometer fields must be all present or all empty")]
    PartialMag {
        /// 1-based line number.
        line: usize,
    },
    /// Reading failed.
    #[error("line {line}: {message}")]
    Io {
        /// 1-based line number.
        line: usize,
        /// The I/O error.
        message: String,
    },
}

const COLUMNS: [&str; 10] = ["t", "gx", "gy", "gz", "ax", "ay", "az", "mx", "my", "mz"];

/// Parse a whole log. Rows are checked as they come; the first bad one ends the read with an
/// error naming its line.
pub fn read_imu_log(input: &mut dyn BufRead) -> Result<Vec<ImuRow>, ImuLogError> {
    let mut rows = Vec::new();
    let mut line = String::new();
    let mut number = 0usize;
    loop {
        line.clear();
        let n = input.read_line(&mut line).map_err(|e| ImuLogError::Io {
            line: number + 1,
            message: e.to_string(),
        })?;
        if n == 0 {
            break;
        }
        number += 1;
        let text = line.trim_end_matches(['\n', '\r']);
        if number == 1 {
            let header: String = text.chars().filter(|c| !c.is_whitespace()).collect();
            if header.to_ascii_lowercase() != COLUMNS.join(",") {
                return Err(ImuLogError::Header(text.to_string()));
            }
            continue;
        }
        if text.trim().is_empty() {
            continue;
        }
        rows.push(parse_row(text, number)?);
    }
    Ok(rows)
}

fn parse_row(text: &str, line: usize) -> Result<ImuRow, ImuLogError> {
    let mut fields = [""; 10];
    let mut count = 0;
    for f in text.split(',') {
        if count < 10 {
            fields[count] = f.trim();
        }
        count += 1;
    }
    if count != 10 {
        return Err(ImuLogError::FieldCount { line, got: count });
    }
    let num = |i: usize| -> Result<f64, ImuLogError> {
        let t = fields[i];
        let v: f64 = t.parse().map_err(|_| ImuLogError::NotANumber {
            line,
            field: COLUMNS[i],
            text: t.to_string(),
        })?;
        if !v.is_finite() {
            return Err(ImuLogError::NotFinite {
                line,
                field: COLUMNS[i],
                text: t.to_string(),
            });
        }
        Ok(v)
    };
    let t = num(0)?;
    let gyro = [num(1)? as f32, num(2)? as f32, num(3)? as f32];
    let accel = [num(4)? as f32, num(5)? as f32, num(6)? as f32];
    let empty = fields[7..].iter().filter(|f| f.is_empty()).count();
    let mag = match empty {
        3 => None,
        0 => Some([num(7)? as f32, num(8)? as f32, num(9)? as f32]),
        _ => return Err(ImuLogError::PartialMag { line }),
    };
    Ok(ImuRow {
        t,
        gyro,
        accel,
        mag,
    })
}

/// Options of a fuse run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FuseOptions {
    /// Gyro sample rate, Hz (dt = 1/rate).
    pub rate_hz: f64,
    /// The filter.
    pub filter: FilterChoice,
    /// Emulated compass rate for filters that need compass words, Hz.
    pub compass_rate_hz: f64,
}

/// Build the estimator a fuse run uses: filters that need compass words get an emulated
/// HMC6343.
pub fn fuse_estimator(options: &FuseOptions) -> Box<dyn OrientationEstimator + Send> {
    match options.filter {
        FilterChoice::Thesis(c) => Box::new(WithCompassEmulation::new(
            fusion::ThesisFilter::new(c).unwrap_or_default(),
            CompassEmulatorConfig {
                rate_hz: options.compass_rate_hz as f32,
                ..CompassEmulatorConfig::default()
            },
        )),
        // Takes the magnetometer directly (no compass emulation); without one it runs 6-axis.
        FilterChoice::Quaternion(c) => {
            Box::new(fusion::QuaternionFilter::new(c).unwrap_or_default())
        }
    }
}

/// Whether the filter can run without a magnetometer.
pub fn supports_six_axis(filter: &FilterChoice) -> bool {
    match filter {
        FilterChoice::Thesis(_) => false,
        FilterChoice::Quaternion(_) => true,
    }
}

/// Fuse `rows`, writing the output CSV to `out`. Returns rows written.
pub fn fuse(rows: &[ImuRow], options: &FuseOptions, out: &mut dyn Write) -> Result<usize> {
    if !(options.rate_hz.is_finite() && options.rate_hz > 0.0) {
        bail!(
            "--rate must be a positive number of Hz, got {}",
            options.rate_hz
        );
    }
    if !(options.compass_rate_hz.is_finite() && options.compass_rate_hz > 0.0) {
        bail!(
            "--compass-rate must be a positive number of Hz, got {}",
            options.compass_rate_hz
        );
    }
    if let Some(i) = rows.iter().position(|r| r.mag.is_none()) {
        if !supports_six_axis(&options.filter) {
            bail!(
                "row {} has no magnetometer and filter `{}` needs one (it has no 6-axis mode)",
                i + 2,
                options.filter.name()
            );
        }
    }
    let mut est = fuse_estimator(options);
    let dt = (1.0 / options.rate_hz) as f32;
    let mut line = String::with_capacity(96);
    writeln!(out, "t,qw,qx,qy,qz")?;
    for (i, row) in rows.iter().enumerate() {
        let sample = ImuSample {
            dt,
            gyro: row.gyro,
            accel: row.accel,
            compass: None,
            mag: row.mag,
        };
        // A refused sample (out-of-range rate) leaves the state as it was: the row still gets
        // the current estimate, so the output keeps one row per input row.
        if let Err(e) = est.update(&sample) {
            tracing::debug!(line = i + 2, error = %e, "sample refused");
        }
        let q = est.orientation();
        line.clear();
        use std::fmt::Write as _;
        let _ = write!(line, "{},{},{},{},{}", row.t, q.w, q.i, q.j, q.k);
        writeln!(out, "{line}")?;
    }
    Ok(rows.len())
}

/// `tier2 fuse` on files or stdin/stdout (`-`).
pub fn fuse_command(imu: &str, out: &str, options: &FuseOptions) -> Result<()> {
    let rows = if imu == "-" {
        read_imu_log(&mut std::io::stdin().lock())
    } else {
        let f = std::fs::File::open(imu).with_context(|| format!("cannot open {imu}"))?;
        read_imu_log(&mut std::io::BufReader::new(f))
    }
    .with_context(|| format!("in {imu}"))?;
    if out == "-" {
        let mut w = std::io::BufWriter::new(std::io::stdout().lock());
        fuse(&rows, options, &mut w)?;
        w.flush()?;
    } else {
        let f = std::fs::File::create(out).with_context(|| format!("cannot create {out}"))?;
        let mut w = std::io::BufWriter::new(f);
        fuse(&rows, options, &mut w)?;
        w.flush().with_context(|| format!("cannot write {out}"))?;
    }
    Ok(())
}
