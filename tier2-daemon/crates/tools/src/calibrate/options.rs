//! What a calibration run is asked for: the kind, the input, the still-detection thresholds.

use std::path::PathBuf;

use anyhow::{bail, Result};
use fusion::calibration::procedure::{AccelModel, CalibrationKind, ProcedureSettings};

/// What to calibrate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CalibrateKind {
    /// ADXL345 sensitivity and offset per axis.
    Accel,
    /// LPR530AL zero-rate levels, and the sensitivity per board axis from the turns between
    /// the poses (needs `accel` first).
    Gyro,
    /// HMC6343 pitch/roll misalignment against the board.
    Compass,
    /// Every board's rotation to its segment, from the wearer's N-pose (and T-pose, and
    /// functional movements) in the recording (`--sensor` not needed).
    Body,
}

impl CalibrateKind {
    /// The procedure's kind.
    pub fn procedure(self) -> CalibrationKind {
        match self {
            CalibrateKind::Accel => CalibrationKind::Accel,
            CalibrateKind::Gyro => CalibrationKind::Gyro,
            CalibrateKind::Compass => CalibrationKind::Compass,
            // `body` is no sensor procedure; `calibrate` refuses it before asking.
            CalibrateKind::Body => CalibrationKind::Accel,
        }
    }

    /// Its name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            CalibrateKind::Accel => "accel",
            CalibrateKind::Gyro => "gyro",
            CalibrateKind::Compass => "compass",
            CalibrateKind::Body => "body",
        }
    }
}

/// Default still window, s (`--window`).
pub const DEFAULT_WINDOW_S: f64 = 1.0;
/// Default largest 4× gyro standard deviation in a still window, counts (`--gyro-sd`).
pub const DEFAULT_GYRO_SD: f64 = 1.5;
/// Default largest accelerometer standard deviation in a still window, counts (`--accel-sd`).
pub const DEFAULT_ACCEL_SD: f64 = 3.0;
/// Default accelerometer model parameters (`--params`).
pub const DEFAULT_PARAMS: u8 = 6;

/// Options of a calibration run.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrateOptions {
    /// What.
    pub kind: CalibrateKind,
    /// The recording or capture.
    pub input: PathBuf,
    /// Sensor id.
    pub sensor: u8,
    /// Calibration file to merge into.
    pub out: PathBuf,
    /// Accelerometer model parameters, 6 or 9.
    pub params: u8,
    /// Still window, s.
    pub window_s: f64,
    /// Largest gyro standard deviation in a still window, counts.
    pub gyro_sd: f64,
    /// Largest accelerometer standard deviation in a still window, counts.
    pub accel_sd: f64,
    /// Packet rate for captures without times, Hz (default: the announced rate, else 60).
    pub rate_hz: Option<f64>,
}

impl CalibrateOptions {
    /// `tier2 calibrate KIND --input INPUT --sensor SENSOR --out OUT` with every other option
    /// at its default.
    pub fn new(kind: CalibrateKind, input: PathBuf, sensor: u8, out: PathBuf) -> CalibrateOptions {
        CalibrateOptions {
            kind,
            input,
            sensor,
            out,
            params: DEFAULT_PARAMS,
            window_s: DEFAULT_WINDOW_S,
            gyro_sd: DEFAULT_GYRO_SD,
            accel_sd: DEFAULT_ACCEL_SD,
            rate_hz: None,
        }
    }

    /// The procedure's settings, if the options are valid.
    pub fn settings(&self) -> Result<ProcedureSettings> {
        if !(self.window_s.is_finite() && self.window_s > 0.0) {
            bail!("--window must be a positive number of seconds");
        }
        let Some(accel_model) = AccelModel::with_parameters(self.params) else {
            bail!("--params must be 6 or 9, got {}", self.params);
        };
        Ok(ProcedureSettings {
            window_s: self.window_s,
            gyro_sd: self.gyro_sd,
            accel_sd: self.accel_sd,
            accel_model,
        })
    }
}
