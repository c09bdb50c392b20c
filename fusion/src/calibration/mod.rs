//! Sensor calibration (thesis sec. 3.4, 5.4): accelerometer fits, gyro zero-rate levels, the
//! z combination and per-axis sensitivities from the turns between still poses, compass
//! misalignment (the hard-iron user calibration runs on the Tier-1 board), and (with `std`) a
//! serde calibration file keyed by sensor id.
//!
//! Fits are `f64` (see the crate docs on precision); applying a calibration yields `f32` SI
//! values for the filters.

mod accel;
mod compass;
mod gyro;
mod lm;
#[cfg(feature = "alloc")]
pub mod procedure;
mod sensor;
#[cfg(feature = "std")]
mod set;

pub use accel::{AccelCalibration, MagnitudeStats, DATASHEET_SENSITIVITY_MG, STANDARD_GRAVITY};
pub use compass::CompassMisalignment;
pub use gyro::{
    GyroCalibration, GyroError, GyroScaleError, GyroScaleFit, GyroTurn, TurnSample,
    ADC_COUNTS_PER_VOLT, MAX_SCALE_ERROR, MIN_OBSERVED_ROTATION_RAD, MIN_TURNS,
    SENSITIVITY_1X_V_PER_RAD_S, SENSITIVITY_4X_V_PER_RAD_S, ZERO_RATE_V,
};
pub use sensor::{InvalidCalibration, PacketError, SensorCalibration};
#[cfg(feature = "std")]
pub use set::{CalibrationSet, SegmentAlignment};

/// Why a calibration fit was refused.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FitError {
    /// Fewer samples than the fit has parameters (or needs).
    TooFewSamples {
        /// Samples needed.
        needed: usize,
        /// Samples given.
        got: usize,
    },
    /// A sample is NaN or infinite, or the cost became so.
    NonFinite,
    /// The samples do not determine the parameters (e.g. all poses alike): the scaled normal
    /// matrix JᵀJ has reciprocal condition number `rcond`.
    IllConditioned {
        /// Estimated reciprocal condition number.
        rcond: f64,
    },
}

impl core::fmt::Display for FitError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            FitError::TooFewSamples { needed, got } => {
                write!(f, "too few samples: need {needed}, got {got}")
            }
            FitError::NonFinite => f.write_str("sample or cost not finite"),
            FitError::IllConditioned { rcond } => write!(
                f,
                "samples do not determine the parameters (rcond {rcond:.1e}); add varied poses"
            ),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for FitError {}
