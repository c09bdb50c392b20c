//! The thesis' calibration procedure from a recording of still poses (sec. 3.4, 5.4), in
//! memory: a sensor's packets become [`CalibrationSample`]s ([`SensorSeries`]), are split
//! into still stretches ([`still_stretches`]), and each kind has one fit taking them
//! ([`fit_accel`], [`fit_gyro`], [`fit_compass`]); [`calibrate`] runs one kind against a
//! sensor's previous entry. Needs `alloc`.

mod accel;
mod compass;
mod gyro;
mod sample;
mod still;
mod turns;

pub use accel::{fit_accel, AccelFit, AccelModel, PoseMean};
pub use compass::{fit_compass, CompassFit};
pub use gyro::{fit_gyro, GyroFit, KeptSensitivity, SensitivityOutcome, ZeroRateOutput};
pub use sample::{CalibrationSample, SensorSeries, DEFAULT_RATE_HZ};
pub use still::{still_stretches, StillCriteria, Stretch};
pub use turns::{find_turns, turn_margin, DetectedTurn, TurnSkip, TURN_MARGIN_WINDOWS};

use alloc::vec::Vec;

use super::{FitError, InvalidCalibration, SensorCalibration};

/// Why a calibration from a recording was refused.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ProcedureError {
    /// The sensor sent no data packets.
    NoDataPackets,
    /// The packet rate is not a positive number.
    BadRate {
        /// The rate, Hz.
        rate_hz: f64,
    },
    /// No window met the still criteria.
    NoStillStretches {
        /// Samples searched.
        samples: usize,
    },
    /// Fewer poses than the accelerometer model has parameters.
    TooFewPoses {
        /// Still stretches found.
        found: usize,
        /// Needed.
        needed: usize,
    },
    /// The accelerometer or zero-rate fit failed.
    Fit(FitError),
    /// The compass misalignment fit failed.
    CompassFit {
        /// Why.
        error: FitError,
        /// Level-frame still readings with |pitch| ≤ 60° offered.
        readings: usize,
        /// Still readings in another frame.
        other_frame: usize,
    },
    /// The fitted entry is not a usable calibration.
    Invalid(InvalidCalibration),
}

impl core::fmt::Display for ProcedureError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ProcedureError::NoDataPackets => f.write_str("no data packets"),
            ProcedureError::BadRate { rate_hz } => {
                write!(f, "packet rate {rate_hz} Hz is not a positive number")
            }
            ProcedureError::NoStillStretches { samples } => {
                write!(f, "no still stretches found in {samples} samples")
            }
            ProcedureError::TooFewPoses { found, needed } => write!(
                f,
                "too few poses: {found} still stretches found, the {needed}-parameter fit needs \
                 at least {needed} (thesis method D: the six axis extremes and slanted poses)"
            ),
            ProcedureError::Fit(e) => write!(f, "the fit failed: {e}"),
            ProcedureError::CompassFit {
                error,
                readings,
                other_frame,
            } => write!(
                f,
                "the compass fit failed: {error} ({readings} level-frame still compass readings \
                 with |pitch| <= 60°, {other_frame} in another frame)"
            ),
            ProcedureError::Invalid(e) => write!(f, "the fitted calibration is invalid: {e}"),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for ProcedureError {}

/// What to calibrate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CalibrationKind {
    /// ADXL345 sensitivity and offset per axis.
    Accel,
    /// LPR530AL zero-rate levels, and the sensitivity per board axis.
    Gyro,
    /// HMC6343 pitch/roll misalignment against the board.
    Compass,
}

/// The procedure's settings (`tier2 calibrate`'s options).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProcedureSettings {
    /// Still window, s.
    pub window_s: f64,
    /// Largest 4× gyro standard deviation in a still window, counts.
    pub gyro_sd: f64,
    /// Largest accelerometer standard deviation in a still window, counts.
    pub accel_sd: f64,
    /// Accelerometer model.
    pub accel_model: AccelModel,
}

impl Default for ProcedureSettings {
    /// 1 s windows, 1.5 gyro counts (≈1.5 °/s), 3 accelerometer counts (≈12 mg), 6 parameters.
    fn default() -> Self {
        ProcedureSettings {
            window_s: 1.0,
            gyro_sd: 1.5,
            accel_sd: 3.0,
            accel_model: AccelModel::SixParameters,
        }
    }
}

/// One kind's fit.
// One per calibration run: the variants' sizes do not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum KindFit {
    /// Accelerometer.
    Accel(AccelFit),
    /// Gyros.
    Gyro(GyroFit),
    /// Compass.
    Compass(CompassFit),
}

/// What [`calibrate`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorFit {
    /// The sensor's new entry: the previous one with this kind's part replaced.
    pub entry: SensorCalibration,
    /// The still criteria used (the window in samples).
    pub criteria: StillCriteria,
    /// The still stretches found.
    pub stretches: Vec<Stretch>,
    /// The fit.
    pub fit: KindFit,
}

/// Calibrates `kind` from a sensor's samples, starting from its `previous` entry (the gyro
/// turns and the compass use its accelerometer part: calibrate the accelerometer first).
pub fn calibrate(
    series: &SensorSeries,
    previous: &SensorCalibration,
    kind: CalibrationKind,
    settings: &ProcedureSettings,
) -> Result<SensorFit, ProcedureError> {
    let criteria = StillCriteria::new(
        settings.window_s,
        series.packet_rate_hz,
        settings.gyro_sd,
        settings.accel_sd,
    );
    let samples = &series.samples;
    let stretches = still_stretches(samples, &criteria);
    if stretches.is_empty() {
        return Err(ProcedureError::NoStillStretches {
            samples: samples.len(),
        });
    }
    let mut entry = *previous;
    let fit = match kind {
        CalibrationKind::Accel => {
            let fit = fit_accel(samples, &stretches, settings.accel_model)?;
            entry.accel = fit.calibration;
            KindFit::Accel(fit)
        }
        CalibrationKind::Gyro => {
            let fit = fit_gyro(
                samples,
                &stretches,
                previous,
                criteria.window,
                series.sample_rate_hz,
            )?;
            entry.gyro = fit.calibration;
            KindFit::Gyro(fit)
        }
        CalibrationKind::Compass => {
            let fit = fit_compass(samples, &stretches, &previous.accel)?;
            entry.compass = fit.misalignment;
            KindFit::Compass(fit)
        }
    };
    entry.validate().map_err(ProcedureError::Invalid)?;
    Ok(SensorFit {
        entry,
        criteria,
        stretches,
        fit,
    })
}
