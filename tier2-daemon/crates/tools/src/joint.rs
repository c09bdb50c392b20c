//! `tier2 joint`: the relative orientation of two IMUs across a joint (issue 17), offline on two
//! logs (the format of `../shared/data/joints`, scored by `shared/bench/joint_eval.py`).
//!
//! Input: two CSVs (gzip-compressed or not) with a time column and `gx,gy,gz,ax,ay,az` (rad/s,
//! m/s², each sensor's own frame), found by header name (other columns are ignored; a UTF-8
//! byte-order mark is accepted; the time's unit from its name, `t_ms` …, or `--time-unit`, as
//! `tier2 fuse` reads it); row i of A and row i of B are one sample pair, and `--rate` must
//! agree with the times' median spacing. Output: CSV `t,qw,qx,qy,qz` (t in seconds), b's frame
//! in a's, one row per pair, starting from identity (the frames are aligned at t = 0).

use std::io::{BufRead, Write};
use std::path::Path;

use anyhow::{bail, Context, Result};
use fusion::joint::{JointConfig, JointDof, JointEstimator, LeverArms, SensorSample};

use crate::fuse::imu_log::{read_log, ImuLogError};
use crate::fuse::time::{self, TimeColumn, TimeUnit};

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
    /// The CSV itself (`tier2 fuse`'s reader: header, fields, numbers).
    #[error(transparent)]
    Log(#[from] ImuLogError),
    /// A header without a time column: pairs are matched by time.
    #[error("line 1: no time column in the header (need t,gx,gy,gz,ax,ay,az; `t_ms`, `t_us`, `t_ns` name other units)")]
    NoTime,
    /// Times that do not increase.
    #[error("line {line}: time {t} does not increase (previous {previous})")]
    TimeNotIncreasing {
        /// Line.
        line: usize,
        /// This row's time.
        t: f64,
        /// The previous row's.
        previous: f64,
    },
}

/// A whole log: its rows (times in seconds) and its time column.
#[derive(Debug, Clone, PartialEq)]
pub struct JointLog {
    /// The rows.
    pub rows: Vec<JointRow>,
    /// The time column: name, unit and where the unit came from.
    pub time: TimeColumn,
}

/// Parse a whole log (a time column and `gx,gy,gz,ax,ay,az` by name, others ignored, as `tier2
/// fuse` reads them; `unit` overrides the time column's); the first bad row ends the read with
/// an error naming its line.
pub fn read_joint_log(
    input: &mut dyn BufRead,
    unit: Option<TimeUnit>,
) -> Result<JointLog, JointLogError> {
    let log = read_log(input, unit)?;
    let time = log.time.ok_or(JointLogError::NoTime)?;
    let mut out: Vec<JointRow> = Vec::with_capacity(log.rows.len());
    for r in log.rows {
        let t = r.t.ok_or(JointLogError::NoTime)?;
        if let Some(prev) = out.last() {
            if t <= prev.t {
                return Err(JointLogError::TimeNotIncreasing {
                    line: r.line,
                    t,
                    previous: prev.t,
                });
            }
        }
        out.push(JointRow {
            t,
            sample: SensorSample {
                gyro: r.gyro,
                accel: r.accel,
            },
            line: r.line,
        });
    }
    Ok(JointLog { rows: out, time })
}

/// Read one log file (gzip or not), errors prefixed with its name.
pub fn read_joint_file(path: &Path, unit: Option<TimeUnit>) -> Result<JointLog> {
    let name = path.display().to_string();
    let mut input = crate::fuse::input::open_log(&name)?;
    read_joint_log(&mut input, unit).with_context(|| name.clone())
}

/// Check that `--rate` is the rate of the log's times ([`time::check_rate`]), and that a bare
/// `t` gives a plausible one; `name` is the file's name for errors.
pub fn check_rate(log: &JointLog, rate_hz: f64, name: &str) -> Result<()> {
    let t: Vec<f64> = log.rows.iter().map(|r| r.t).collect();
    if let Some(note) = log.time.override_note() {
        tracing::warn!("{name}: {note}");
    }
    let Some(period) = time::median_spacing(&t) else {
        return Ok(());
    };
    time::check_rate(rate_hz, period, &log.time)
        .and_then(|()| time::check_plausible(period, &log.time))
        .map_err(|e| anyhow::anyhow!("{name}: {e}"))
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

/// `tier2 joint` on files; `time_unit` overrides both logs' time columns.
pub fn joint_command(
    a: &Path,
    b: &Path,
    out: &Path,
    rate_hz: f64,
    dof: JointDof,
    lever_arms: Option<LeverArms>,
    time_unit: Option<TimeUnit>,
) -> Result<()> {
    if !(0.1..=1.0e6).contains(&rate_hz) {
        bail!("--rate must be a sample rate between 0.1 Hz and 1 MHz, got {rate_hz}");
    }
    let log_a = read_joint_file(a, time_unit)?;
    let log_b = read_joint_file(b, time_unit)?;
    let names = (a.display().to_string(), b.display().to_string());
    check_rate(&log_a, rate_hz, &names.0)?;
    check_rate(&log_b, rate_hz, &names.1)?;
    let (rows_a, rows_b) = (log_a.rows, log_b.rows);
    check_pairs(&rows_a, &rows_b, rate_hz, (&names.0, &names.1))?;
    let mut estimator = JointEstimator::new(JointConfig::DEFAULT, dof, lever_arms)
        .context("cannot start the joint estimator")?;
    // Through the safe-write path: a partial file never takes `out`'s name.
    let mut w = tier2_recording::atomic_file::Output::create(out)?;
    estimate(
        &rows_a,
        &rows_b,
        &mut estimator,
        rate_hz,
        (&names.0, &names.1),
        &mut w,
    )
    .with_context(|| format!("writing {}", out.display()))?;
    w.commit()?;
    Ok(())
}
