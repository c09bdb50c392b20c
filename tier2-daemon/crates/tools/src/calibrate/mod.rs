//! `tier2 calibrate accel|gyro|compass`: the thesis' calibration procedures (sec. 3.4, 5.4) from
//! a recording of still poses — a tier2 MCAP recording (its `/sensor/N/packet` channel, or its
//! `/raw` channel re-decoded) or a raw capture of bridge bytes.
//!
//! Read ([`crate::recording`]) → detect and fit ([`fusion::calibration::procedure`]: still
//! stretches, then [`fit_accel`](fusion::calibration::procedure::fit_accel),
//! [`fit_gyro`](fusion::calibration::procedure::fit_gyro) or
//! [`fit_compass`](fusion::calibration::procedure::fit_compass)) → merge into `--out` (a
//! [`CalibrationSet`] TOML, `[[sensor]]` tables, which the suit config reads through
//! `[calibration] file = ...`: only this sensor's part is replaced, other sensors and parts
//! are kept) → print ([`report`]).
//!
//! [`calibrate_set`] runs the whole procedure in memory (packets in, a set out), as
//! `tier2 simulate --calibrated` does.

pub mod body;
mod options;
mod report;

pub use options::{
    CalibrateKind, CalibrateOptions, DEFAULT_ACCEL_SD, DEFAULT_GYRO_SD, DEFAULT_PARAMS,
    DEFAULT_WINDOW_S,
};

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{bail, Context, Result};
use fusion::calibration::procedure::{
    self, CalibrationKind, ProcedureError, ProcedureSettings, SensorFit, SensorSeries,
};
use fusion::calibration::{CalibrationSet, SensorCalibration};
use protocol::SensorId;

use crate::progress::Progress;
use tier2_recording::reader::{self, TimedPacket, Want};

/// The result of a run (also printed).
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationReport {
    /// The new entry for the sensor.
    pub entry: SensorCalibration,
    /// Still stretches found.
    pub stretches: usize,
    /// Everything the fit found.
    pub fit: SensorFit,
    /// The sensor's samples and rates.
    pub series: SensorSeries,
    /// The text printed.
    pub text: String,
}

/// Every sensor's packets in `path` (a tier2 recording or a raw capture), and where in the
/// file they came from.
pub fn read_packets(path: &Path) -> Result<(BTreeMap<u8, Vec<TimedPacket>>, &'static str)> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    if !bytes.starts_with(reader::container::MAGIC) {
        return Ok((
            reader::packets_from_bytes(&bytes),
            "the raw capture's frames",
        ));
    }
    let want = Want {
        packets: true,
        raw: true,
        ..Want::default()
    };
    let rec = crate::progress::read_recording_bytes(path, &bytes, want)?;
    if !rec.packets.is_empty() {
        return Ok((rec.packets, "its /sensor/N/packet channels"));
    }
    if rec.raw.is_empty() {
        bail!(
            "{} has neither /sensor/N/packet nor /raw messages: nothing to calibrate from",
            path.display()
        );
    }
    Ok((rec.packets_from_raw(), "its /raw channel"))
}

/// The procedure's error with the sensor, the file and the options that matter.
fn explain(e: ProcedureError, opts: &CalibrateOptions, series: Option<&SensorSeries>) -> String {
    let (sensor, file) = (opts.sensor, opts.input.display());
    match e {
        ProcedureError::NoDataPackets => format!("sensor {sensor} has no data packets in {file}"),
        ProcedureError::NoStillStretches { samples } => format!(
            "no still stretches found for sensor {sensor} in {file} ({samples} samples at \
             {:.1} Hz): no {:.1} s window with gyro sd <= {} counts and accel sd <= {} counts; \
             hold each pose still longer, or raise --gyro-sd/--accel-sd",
            series.map_or(f64::NAN, |s| s.packet_rate_hz),
            opts.window_s,
            opts.gyro_sd,
            opts.accel_sd
        ),
        ProcedureError::TooFewPoses { .. } | ProcedureError::CompassFit { .. } => {
            format!("sensor {sensor} in {file}: {e}")
        }
        ProcedureError::Fit(fit) => format!(
            "the {} fit for sensor {sensor} in {file} failed: {fit}",
            match opts.kind {
                CalibrateKind::Accel => "accelerometer",
                CalibrateKind::Gyro => "gyro",
                CalibrateKind::Compass | CalibrateKind::Body => "compass",
            }
        ),
        ProcedureError::Invalid(_) | ProcedureError::BadRate { .. } => {
            format!("sensor {sensor}: {e}")
        }
    }
}

/// One sensor's series from every sensor's packets.
fn series_of(
    packets: &BTreeMap<u8, Vec<TimedPacket>>,
    opts: &CalibrateOptions,
    source: &str,
) -> Result<SensorSeries> {
    let Some(mine) = packets.get(&opts.sensor) else {
        let present: Vec<String> = packets.keys().map(|k| k.to_string()).collect();
        bail!(
            "sensor {} is not in {} ({}: sensors present: {})",
            opts.sensor,
            opts.input.display(),
            source,
            if present.is_empty() {
                "none".to_string()
            } else {
                present.join(", ")
            }
        );
    };
    SensorSeries::new(mine.iter().map(|p| (p.t_ns, &p.packet)), opts.rate_hz)
        .map_err(|e| anyhow::anyhow!(explain(e, opts, None)))
}

/// Run a calibration: fit, print, merge into `opts.out`.
pub fn calibrate(opts: &CalibrateOptions) -> Result<CalibrationReport> {
    if opts.kind == CalibrateKind::Body {
        bail!("`calibrate body` calibrates every board at once: see commands::calibrate::body");
    }
    let id = SensorId::new(opts.sensor)
        .with_context(|| format!("--sensor {} is not a sensor id 0..=15", opts.sensor))?;
    let settings = opts.settings()?;
    // Read (and check) the file first: a bad --out is reported before any work.
    let mut set = load_set(&opts.out)?;
    let previous = set.get_or_datasheet(id);
    let (packets, source) = read_packets(&opts.input)?;
    let series = series_of(&packets, opts, source)?;
    let progress = Progress::spinner("finding still stretches and fitting");
    let fit = procedure::calibrate(&series, &previous, opts.kind.procedure(), &settings);
    progress.finish();
    let fit = fit.map_err(|e| anyhow::anyhow!(explain(e, opts, Some(&series))))?;
    let mut text = report::text(opts, &series, &previous, &fit);
    set.insert(fit.entry);
    save_set(&opts.out, &set)?;
    report::wrote(&mut text, opts.sensor, opts.kind.name(), &opts.out, &set);
    Ok(CalibrationReport {
        entry: fit.entry,
        stretches: fit.stretches.len(),
        fit,
        series,
        text,
    })
}

/// The whole procedure in memory, as `tier2 calibrate` with its defaults would run it on a
/// fresh file: for each of `sensors`, the accelerometer, the gyros, then the compass (which
/// use the accelerometer's fit), from `packets` (every sensor's, as [`read_packets`] gives).
pub fn calibrate_set(
    packets: &BTreeMap<u8, Vec<TimedPacket>>,
    sensors: impl IntoIterator<Item = u8>,
) -> Result<CalibrationSet> {
    let settings = ProcedureSettings::default();
    let mut set = CalibrationSet::default();
    for sensor in sensors {
        let id = SensorId::new(sensor).with_context(|| format!("{sensor} is not a sensor id"))?;
        let Some(mine) = packets.get(&sensor) else {
            bail!("no packets from sensor {sensor} to calibrate it");
        };
        let series = SensorSeries::new(mine.iter().map(|p| (p.t_ns, &p.packet)), None)
            .with_context(|| format!("sensor {sensor}"))?;
        for kind in [
            CalibrationKind::Accel,
            CalibrationKind::Gyro,
            CalibrationKind::Compass,
        ] {
            let previous = set.get_or_datasheet(id);
            let fit = procedure::calibrate(&series, &previous, kind, &settings)
                .with_context(|| format!("calibrating sensor {sensor} ({kind:?})"))?;
            set.insert(fit.entry);
        }
    }
    Ok(set)
}

/// The calibration file at `path` (empty if there is none), checked as the suit config checks
/// it (`config::parse_calibration`: unknown keys, ids, duplicates, unusable sensitivities), so
/// a file `run` would refuse is not merged into and overwritten.
pub fn load_set(path: &Path) -> Result<CalibrationSet> {
    if !path.exists() {
        return Ok(CalibrationSet::default());
    }
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read the calibration file {}", path.display()))?;
    tier2_pipeline::config::parse_calibration(&text, path).map_err(|e| {
        anyhow::anyhow!("{e}\n(not a calibration file tier2 accepts; not overwriting it)")
    })
}

/// Write `set` to `path` (through [`tier2_recording::atomic_file`]: a temporary beside it,
/// created new, renamed only over a regular file; a device or a planted link is never
/// replaced).
pub fn save_set(path: &Path, set: &CalibrationSet) -> Result<()> {
    let text = toml::to_string(set).context("cannot serialise the calibration")?;
    let header = "# Sensor calibration written by `tier2 calibrate` (fusion::calibration::CalibrationSet).\n\
                  # Read by the suit config with [calibration] file = \"<this file>\".\n";
    let mut w = tier2_recording::atomic_file::Output::create(path)?;
    std::io::Write::write_all(&mut w, format!("{header}{text}").as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))?;
    w.commit()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `calibrate --out` renamed a temporary (`OUT.toml.tmp`, followed if planted) over a
    /// symlink or a device (issue 31); now through the one safe-write path.
    #[test]
    fn a_calibration_is_written_through_a_link_and_never_through_a_planted_temporary() {
        let dir = std::env::temp_dir().join(format!("tier2-save-set-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let (real, link) = (dir.join("real.toml"), dir.join("calib.toml"));
        std::os::unix::fs::symlink(&real, &link).unwrap();
        let victim = dir.join("victim");
        std::fs::write(&victim, "keep").unwrap();
        std::os::unix::fs::symlink(&victim, dir.join("calib.toml.tmp")).unwrap();
        std::os::unix::fs::symlink(&victim, dir.join("real.toml.tmp")).unwrap();
        let mut set = CalibrationSet::default();
        set.insert(SensorCalibration::datasheet(SensorId::new(3).unwrap()));
        save_set(&link, &set).unwrap();
        assert!(std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink());
        assert_eq!(load_set(&real).unwrap(), set);
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep");
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// A typo key in the file `--out` names was accepted (and the file overwritten without
    /// it) before `load_set` used the suit config's calibration check (issue 15).
    #[test]
    fn a_calibration_file_with_an_unknown_key_is_refused_not_overwritten() {
        let dir = std::env::temp_dir().join(format!("tier2-load-set-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("calib.toml");
        let mut set = CalibrationSet::default();
        set.insert(SensorCalibration::datasheet(SensorId::new(3).unwrap()));
        let good = toml::to_string(&set).unwrap();
        std::fs::write(&file, &good).unwrap();
        assert_eq!(load_set(&file).unwrap(), set);
        let typo = good.replacen(
            "[sensor.accel]",
            "[sensor.accel]\noffest_mg = [0.0, 0.0, 0.0]",
            1,
        );
        assert_ne!(typo, good);
        std::fs::write(&file, &typo).unwrap();
        let e = load_set(&file).unwrap_err().to_string();
        assert!(e.contains("unknown key") && e.contains("offest_mg"), "{e}");
        assert!(
            e.contains("calib.toml") && e.contains("not overwriting"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
