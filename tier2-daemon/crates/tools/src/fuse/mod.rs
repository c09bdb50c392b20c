//! `tier2 fuse`: orientation for any IMU log (the format of BROAD, `../shared/data/broad`,
//! scored by `shared/bench/broad_eval.py`).
//!
//! Input: CSV whose header names its columns ([`imu_log`]). Output: CSV `t,qw,qx,qy,qz`, one
//! row per input row, sensor → ENU, scalar first, `t` in seconds. The time step comes from the
//! log's time column where it has one (its unit from the header name or `--time-unit`,
//! [`time`]; a `--rate` that contradicts it, or a spacing no IMU has under a bare `t`, is
//! refused), from `--rate` otherwise; gzip-compressed logs are read as they are ([`input`]). A gap of more than [`GAP_PERIODS`] sample periods restarts the
//! filter after it, with a warning. Filters that need compass words (the thesis filter) get an
//! emulated HMC6343 computing them from accel + mag at `--compass-rate`; rows without a
//! magnetometer run in 6-axis mode where the filter has one. `--offline` smooths each
//! stretch between gaps forward and backward ([`fusion::quaternion::smooth`]).

pub mod imu_log;
pub mod input;
pub mod time;

use std::io::Write;

use anyhow::{bail, Context, Result};
use fusion::{CompassEmulatorConfig, ImuSample, OrientationEstimator, WithCompassEmulation};
use nalgebra::UnitQuaternion;

pub use imu_log::{read_imu_log, read_log, ImuLog, ImuLogError, ImuRow};
use tier2_pipeline::config::FilterChoice;
pub use time::{TimeColumn, TimeUnit};

/// A step between two rows longer than this many nominal sample periods is a gap: the filter
/// restarts after it instead of integrating the gyro across it.
pub const GAP_PERIODS: f64 = 5.0;

/// Options of a fuse run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FuseOptions {
    /// Sample rate, Hz: required when the log has no time column; with one, the times decide
    /// and a rate more than [`time::RATE_TOLERANCE`] from their median spacing is refused.
    pub rate_hz: Option<f64>,
    /// The time column's unit, over what its name says.
    pub time_unit: Option<TimeUnit>,
    /// The filter.
    pub filter: FilterChoice,
    /// Emulated compass rate for filters that need compass words, Hz.
    pub compass_rate_hz: f64,
    /// Smooth the whole recording (non-causal) instead of filtering sample by sample.
    pub offline: bool,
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

/// The time step of every row and where the filter restarts.
#[derive(Debug, Clone, PartialEq)]
pub struct Timing {
    /// Time step of each row, s (the nominal period for a row that starts a stretch).
    pub dt: Vec<f32>,
    /// Indices of the rows that start a stretch (the first row, and every row after a gap).
    pub starts: Vec<usize>,
    /// The nominal sample period, s.
    pub period: f64,
}

impl Timing {
    /// The filters' samples of `rows` with these time steps; magnetometer readings only with
    /// `magnetometer` (an import fuses 6-axis whatever the logs hold).
    pub fn samples(&self, rows: &[ImuRow], magnetometer: bool) -> Vec<ImuSample> {
        rows.iter()
            .zip(&self.dt)
            .map(|(r, &dt)| ImuSample {
                dt,
                gyro: r.gyro,
                accel: r.accel,
                compass: None,
                mag: r.mag.filter(|_| magnetometer),
            })
            .collect()
    }

    /// The rows of each stretch between gaps (the filter restarts at each), of `n` rows.
    pub fn stretches(&self, n: usize) -> impl Iterator<Item = std::ops::Range<usize>> + '_ {
        let ends = self.starts[1..].iter().copied().chain(std::iter::once(n));
        self.starts.iter().zip(ends).map(|(&a, b)| a..b)
    }
}

/// Time steps from the time column `column` (or `rate_hz`), checked: times must increase, a
/// given rate must agree with them ([`time::check_rate`]), a bare `t` must give a plausible
/// rate ([`time::check_plausible`]), and the nominal period must be one the filters can
/// integrate (≤ [`fusion::MAX_DT`]).
pub fn timing(
    rows: &[ImuRow],
    rate_hz: Option<f64>,
    column: Option<&TimeColumn>,
) -> Result<Timing> {
    if let Some(r) = rate_hz {
        if !(r.is_finite() && r > 0.0) {
            bail!("--rate must be a positive number of Hz, got {r}");
        }
    }
    let has_t = rows.first().is_some_and(|r| r.t.is_some());
    let (dt, starts, period) = if has_t {
        let t: Vec<f64> = rows.iter().map(|r| r.t.unwrap_or(f64::NAN)).collect();
        let mut steps = Vec::with_capacity(t.len());
        for i in 1..t.len() {
            let d = t[i] - t[i - 1];
            if d <= 0.0 {
                bail!(
                    "line {}: t = {} does not increase (previous row: {}); rows must be in time order",
                    i + 2,
                    t[i],
                    t[i - 1]
                );
            }
            steps.push(d);
        }
        let period = match (time::median_spacing(&t), rate_hz) {
            (Some(p), _) => p,
            (None, Some(r)) => 1.0 / r,
            (None, None) => bail!("a single row and no --rate: the sample period is unknown"),
        };
        if !steps.is_empty() {
            let column = column.cloned().unwrap_or_else(|| TimeColumn {
                name: "t".into(),
                unit: TimeUnit::S,
                source: time::UnitSource::Assumed,
                named: None,
            });
            if let Some(r) = rate_hz {
                time::check_rate(r, period, &column).map_err(anyhow::Error::msg)?;
            }
            time::check_plausible(period, &column).map_err(anyhow::Error::msg)?;
        }
        let mut dt = vec![period as f32];
        let mut starts = vec![0];
        for (i, &d) in steps.iter().enumerate() {
            if d > GAP_PERIODS * period {
                tracing::warn!(
                    line = i + 3,
                    gap_s = d,
                    "gap in t of {:.3} s ({:.0} sample periods): the filter restarts after it",
                    d,
                    d / period
                );
                starts.push(i + 1);
                dt.push(period as f32);
            } else {
                dt.push(d as f32);
            }
        }
        (dt, starts, period)
    } else {
        let Some(r) = rate_hz else {
            bail!("the log has no `t` column: give the sample rate with --rate");
        };
        (vec![(1.0 / r) as f32; rows.len()], vec![0], 1.0 / r)
    };
    if period > fusion::MAX_DT as f64 {
        bail!(
            "a sample period of {period} s ({} Hz) is longer than the {} s the filters integrate in one step",
            1.0 / period,
            fusion::MAX_DT
        );
    }
    Ok(Timing { dt, starts, period })
}

/// Orientation for every row: online (one filter per stretch between gaps) or smoothed;
/// `column` is the log's time column (for the checks' messages).
pub fn orientations(
    rows: &[ImuRow],
    column: Option<&TimeColumn>,
    options: &FuseOptions,
) -> Result<Vec<UnitQuaternion<f32>>> {
    if !(options.compass_rate_hz.is_finite() && options.compass_rate_hz > 0.0) {
        bail!(
            "--compass-rate must be a positive number of Hz, got {}",
            options.compass_rate_hz
        );
    }
    if let Some(i) = rows.iter().position(|r| r.mag.is_none()) {
        if !supports_six_axis(&options.filter) {
            bail!(
                "line {} has no magnetometer and filter `{}` needs one (it has no 6-axis mode)",
                i + 2,
                options.filter.name()
            );
        }
    }
    let timing = timing(rows, options.rate_hz, column)?;
    let samples = timing.samples(rows, true);
    let mut out = vec![UnitQuaternion::identity(); rows.len()];
    let mut refused = 0usize;
    for std::ops::Range { start: a, end: b } in timing.stretches(rows.len()) {
        match (options.offline, options.filter) {
            (true, FilterChoice::Quaternion(c)) => {
                let mut f = fusion::QuaternionFilter::new(c).unwrap_or_default();
                fusion::quaternion::smooth(&mut f, &samples[a..b], &mut out[a..b]);
            }
            (true, FilterChoice::Thesis(_)) => {
                bail!("--offline needs the quaternion filter (the thesis filter has no smoother)")
            }
            (false, _) => {
                let mut est = fuse_estimator(options);
                for i in a..b {
                    // A refused sample (out-of-range rate) leaves the state as it was: the row
                    // still gets the current estimate, so the output keeps one row per input row.
                    if let Err(e) = est.update(&samples[i]) {
                        if refused == 0 {
                            tracing::warn!(line = i + 2, error = %e, "sample refused");
                        }
                        refused += 1;
                    }
                    out[i] = est.orientation();
                }
            }
        }
    }
    if refused > 1 {
        tracing::warn!(
            refused,
            "samples refused in all (each keeps the previous estimate)"
        );
    }
    Ok(out)
}

/// Fuse `log`, writing the output CSV to `out`. Returns rows written.
pub fn fuse(log: &ImuLog, options: &FuseOptions, out: &mut dyn Write) -> Result<usize> {
    let rows = &log.rows;
    let column = log.time.as_ref();
    let q = orientations(rows, column, options)?;
    let period = timing(rows, options.rate_hz, column)?.period;
    let mut line = String::with_capacity(96);
    writeln!(out, "t,qw,qx,qy,qz")?;
    for (i, (row, q)) in rows.iter().zip(&q).enumerate() {
        line.clear();
        use std::fmt::Write as _;
        match row.t {
            Some(t) => write!(line, "{t}"),
            None => write!(line, "{}", i as f64 * period),
        }?;
        write!(line, ",{},{},{},{}", q.w, q.i, q.j, q.k)?;
        writeln!(out, "{line}")?;
    }
    Ok(rows.len())
}

/// `tier2 fuse` on files or stdin/stdout (`-`), gzip or not.
pub fn fuse_command(imu: &str, out: &str, options: &FuseOptions) -> Result<()> {
    let log = read_log(&mut input::open_log(imu)?, options.time_unit)
        .with_context(|| format!("in {imu}"))?;
    match (&log.time, options.time_unit) {
        (Some(column), _) => {
            if let Some(note) = column.override_note() {
                tracing::warn!("{imu}: {note}");
            }
        }
        (None, Some(u)) => bail!("--time-unit {u} but {imu} has no time column"),
        (None, None) => {}
    }
    if out == "-" {
        let mut w = std::io::BufWriter::new(std::io::stdout().lock());
        fuse(&log, options, &mut w).with_context(|| format!("in {imu}"))?;
        w.flush()?;
    } else {
        // Through the safe-write path: a partial file never takes `out`'s name.
        let mut w = tier2_recording::atomic_file::Output::create(std::path::Path::new(out))?;
        fuse(&log, options, &mut w).with_context(|| format!("in {imu}"))?;
        w.commit()?;
    }
    Ok(())
}
