//! `tier2 joint`: the relative orientation of two IMUs across a joint (issue 17), offline on two
//! logs (the format of `../shared/data/joints`, scored by `shared/bench/joint_eval.py`).
//!
//! Input: two CSVs with the columns `t,gx,gy,gz,ax,ay,az` (s, rad/s, m/s², each sensor's own
//! frame), found by header name (other columns are ignored; a UTF-8 byte-order mark is
//! accepted); row i of A and row i of B are one sample pair. Output: CSV `t,qw,qx,qy,qz`, b's
//! frame in a's, one row per pair, starting from identity (the frames are aligned at t = 0).

use std::io::{BufRead, Write};
use std::path::Path;

use anyhow::{bail, Context, Result};
use fusion::joint::{JointConfig, JointDof, JointEstimator, LeverArms, SensorSample};

/// Columns every log needs, in the order the parser stores them.
pub const COLUMNS: [&str; 7] = ["t", "gx", "gy", "gz", "ax", "ay", "az"];

/// One row of a log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointRow {
    /// Time, s.
    pub t: f64,
    /// The sample.
    pub sample: SensorSample,
    /// 1-based line number in its file.
    pub line: usize,
}

/// Why a log could not be read. Line and column are 1-based; the file name is added by the
/// caller.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum JointLogError {
    /// No header line at all.
    #[error("empty file: no header line `t,gx,gy,gz,ax,ay,az`")]
    Empty,
    /// A header without one of the needed columns.
    #[error("line 1: no column `{0}` in the header (need t,gx,gy,gz,ax,ay,az)")]
    MissingColumn(&'static str),
    /// A header naming a needed column twice.
    #[error("line 1, column {column}: `{name}` appears twice in the header")]
    DuplicateColumn {
        /// The column's name.
        name: &'static str,
        /// Where it appears the second time.
        column: usize,
    },
    /// A header and no data.
    #[error("no data rows after the header")]
    NoRows,
    /// A row with the wrong number of fields.
    #[error("line {line}: {got} comma-separated fields, the header has {expected}")]
    FieldCount {
        /// Line.
        line: usize,
        /// Fields found.
        got: usize,
        /// Fields in the header.
        expected: usize,
    },
    /// A field that is not a finite number.
    #[error("line {line}, column {column} (`{name}`): `{text}` is not a finite number")]
    NotANumber {
        /// Line.
        line: usize,
        /// Column.
        column: usize,
        /// The column's name.
        name: &'static str,
        /// The text found.
        text: String,
    },
    /// Times that do not increase.
    #[error(
        "line {line}, column {column} (`t`): time {t} does not increase (previous {previous})"
    )]
    TimeNotIncreasing {
        /// Line.
        line: usize,
        /// Column of `t`.
        column: usize,
        /// This row's time.
        t: f64,
        /// The previous row's.
        previous: f64,
    },
    /// Reading failed (including text that is not UTF-8).
    #[error("line {line}: {message}")]
    Io {
        /// Line.
        line: usize,
        /// The I/O error.
        message: String,
    },
}

/// Where each needed column sits in a header, and how many fields it has.
fn header_columns(text: &str) -> Result<([usize; 7], usize), JointLogError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let names: Vec<String> = text
        .split(',')
        .map(|f| f.trim().to_ascii_lowercase())
        .collect();
    let mut index = [usize::MAX; 7];
    for (i, name) in names.iter().enumerate() {
        if let Some(c) = COLUMNS.iter().position(|c| c == name) {
            if index[c] != usize::MAX {
                return Err(JointLogError::DuplicateColumn {
                    name: COLUMNS[c],
                    column: i + 1,
                });
            }
            index[c] = i;
        }
    }
    if let Some(c) = index.iter().position(|&i| i == usize::MAX) {
        return Err(JointLogError::MissingColumn(COLUMNS[c]));
    }
    Ok((index, names.len()))
}

/// Parse a whole log; the first bad row ends the read with an error naming its line and column.
pub fn read_joint_log(input: &mut dyn BufRead) -> Result<Vec<JointRow>, JointLogError> {
    let mut rows: Vec<JointRow> = Vec::new();
    let mut header: Option<([usize; 7], usize)> = None;
    let mut line = String::new();
    let mut number = 0usize;
    loop {
        line.clear();
        let n = input.read_line(&mut line).map_err(|e| JointLogError::Io {
            line: number + 1,
            message: e.to_string(),
        })?;
        if n == 0 {
            break;
        }
        number += 1;
        let text = line.trim_end_matches(['\n', '\r']);
        let Some((index, width)) = header else {
            header = Some(header_columns(text)?);
            continue;
        };
        if text.trim().is_empty() {
            continue;
        }
        let row = parse_row(text, number, &index, width)?;
        if let Some(prev) = rows.last() {
            if row.t <= prev.t {
                return Err(JointLogError::TimeNotIncreasing {
                    line: number,
                    column: index[0] + 1,
                    t: row.t,
                    previous: prev.t,
                });
            }
        }
        rows.push(row);
    }
    match (header, rows.is_empty()) {
        (None, _) => Err(JointLogError::Empty),
        (Some(_), true) => Err(JointLogError::NoRows),
        _ => Ok(rows),
    }
}

fn parse_row(
    text: &str,
    line: usize,
    index: &[usize; 7],
    width: usize,
) -> Result<JointRow, JointLogError> {
    let fields: Vec<&str> = text.split(',').map(str::trim).collect();
    if fields.len() != width {
        return Err(JointLogError::FieldCount {
            line,
            got: fields.len(),
            expected: width,
        });
    }
    let mut values = [0.0f64; 7];
    for (c, &i) in index.iter().enumerate() {
        let text = fields[i];
        values[c] = text
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| JointLogError::NotANumber {
                line,
                column: i + 1,
                name: COLUMNS[c],
                text: text.to_string(),
            })?;
    }
    let v = |i: usize| values[i] as f32;
    Ok(JointRow {
        t: values[0],
        sample: SensorSample {
            gyro: [v(1), v(2), v(3)],
            accel: [v(4), v(5), v(6)],
        },
        line,
    })
}

/// Read one log file, errors prefixed with its name.
pub fn read_joint_file(path: &Path) -> Result<Vec<JointRow>> {
    let f = std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    read_joint_log(&mut std::io::BufReader::new(f)).with_context(|| format!("{}", path.display()))
}

/// Check that row i of A and row i of B are one sample pair: as many rows, and times within
/// half a sample period of each other.
pub fn check_pairs(
    a: &[JointRow],
    b: &[JointRow],
    rate_hz: f64,
    names: (&str, &str),
) -> Result<()> {
    if a.len() != b.len() {
        bail!(
            "the logs do not pair up: {} has {} data rows, {} has {}",
            names.0,
            a.len(),
            names.1,
            b.len()
        );
    }
    let tolerance = 0.5 / rate_hz;
    if let Some((ra, rb)) = a
        .iter()
        .zip(b)
        .find(|(ra, rb)| (ra.t - rb.t).abs() > tolerance)
    {
        bail!(
            "the logs do not pair up: {} line {} has t = {} but {} line {} has t = {} \
             (more than half a sample apart at {} Hz)",
            names.0,
            ra.line,
            ra.t,
            names.1,
            rb.line,
            rb.t,
            rate_hz
        );
    }
    Ok(())
}

/// Run the estimator over paired rows and write `t,qw,qx,qy,qz` (t from A); `names` are the
/// two files' names for error messages.
pub fn estimate(
    a: &[JointRow],
    b: &[JointRow],
    estimator: &mut JointEstimator,
    rate_hz: f64,
    names: (&str, &str),
    out: &mut dyn Write,
) -> Result<()> {
    let dt = (1.0 / rate_hz) as f32;
    writeln!(out, "t,qw,qx,qy,qz")?;
    for (ra, rb) in a.iter().zip(b) {
        let q = estimator
            .update(dt, &ra.sample, &rb.sample)
            .with_context(|| {
                format!(
                    "sample pair {} line {} / {} line {}",
                    names.0, ra.line, names.1, rb.line
                )
            })?;
        let c = q.quaternion().coords;
        writeln!(
            out,
            "{:.6},{:.7},{:.7},{:.7},{:.7}",
            ra.t, c.w, c.x, c.y, c.z
        )?;
    }
    Ok(())
}

/// `tier2 joint` on files.
pub fn joint_command(
    a: &Path,
    b: &Path,
    out: &Path,
    rate_hz: f64,
    dof: JointDof,
    lever_arms: Option<LeverArms>,
) -> Result<()> {
    if !(0.1..=1.0e6).contains(&rate_hz) {
        bail!("--rate must be a sample rate between 0.1 Hz and 1 MHz, got {rate_hz}");
    }
    let rows_a = read_joint_file(a)?;
    let rows_b = read_joint_file(b)?;
    let names = (a.display().to_string(), b.display().to_string());
    check_pairs(&rows_a, &rows_b, rate_hz, (&names.0, &names.1))?;
    let mut estimator = JointEstimator::new(JointConfig::DEFAULT, dof, lever_arms)
        .context("cannot start the joint estimator")?;
    let f =
        std::fs::File::create(out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut w = std::io::BufWriter::new(f);
    estimate(
        &rows_a,
        &rows_b,
        &mut estimator,
        rate_hz,
        (&names.0, &names.1),
        &mut w,
    )
    .with_context(|| format!("writing {}", out.display()))?;
    w.flush()
        .with_context(|| format!("cannot write {}", out.display()))?;
    Ok(())
}
