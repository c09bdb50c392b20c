//! The orientation filters a suit can run (`[filter]`, `--filter`), by name and with their
//! parameters.

use fusion::calibration::{AccelCalibration, SensorCalibration};
use fusion::{QuaternionConfig, ThesisConfig};
use serde::{Deserialize, Serialize};

/// The filter a configuration without `[filter] name` runs: the quaternion filter, far more
/// accurate than the thesis' on real data (docs/results.md, BROAD).
pub const DEFAULT_FILTER: FilterKind = FilterKind::Quaternion;

/// The orientation filters by name (`--filter`, `[filter] name`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FilterKind {
    /// The thesis' filter (ch. 4): eq. 4.6 gyro mapping, compass overwrite, Kalman smoothing.
    Thesis,
    /// The quaternion filter: accelerometer inclination, magnetic-disturbance rejection, gyro
    /// bias estimation.
    Quaternion,
}

impl FilterKind {
    /// Every filter, in the order they are listed.
    pub const ALL: [FilterKind; 2] = [FilterKind::Thesis, FilterKind::Quaternion];

    /// Its name on the command line and in the configuration.
    pub fn name(self) -> &'static str {
        match self {
            FilterKind::Thesis => "thesis",
            FilterKind::Quaternion => "quaternion",
        }
    }

    /// The filter with default parameters.
    pub fn with_defaults(self) -> FilterChoice {
        match self {
            FilterKind::Thesis => FilterChoice::Thesis(ThesisConfig::default()),
            FilterKind::Quaternion => FilterChoice::Quaternion(QuaternionConfig::default()),
        }
    }
}

/// Orientation filters the daemon can run, with their parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FilterChoice {
    /// The thesis' filter (ch. 4).
    Thesis(ThesisConfig),
    /// The quaternion filter (accelerometer inclination, magnetic-disturbance rejection, gyro
    /// bias estimation).
    Quaternion(QuaternionConfig),
}

impl FilterChoice {
    /// Which filter it is.
    pub fn kind(&self) -> FilterKind {
        match self {
            FilterChoice::Thesis(_) => FilterKind::Thesis,
            FilterChoice::Quaternion(_) => FilterKind::Quaternion,
        }
    }

    /// Its name.
    pub fn name(&self) -> &'static str {
        self.kind().name()
    }

    /// A fresh estimator for a sensor with `calibration`: the quaternion filter takes its
    /// inclination from an ADXL345 with a fitted calibration (`tier2 calibrate accel`, 0 g
    /// offsets known to a fraction of a mg) as it is, otherwise with its offsets learnt against
    /// the HMC6343's tilt (datasheet values leave up to ≈ 2.3° per axis;
    /// `QuaternionConfig::compass_inclination`).
    pub fn build_for(
        &self,
        calibration: &SensorCalibration,
    ) -> Box<dyn fusion::OrientationEstimator + Send> {
        match self.quaternion_config_for(calibration) {
            Some(c) => Box::new(fusion::QuaternionFilter::new(c).unwrap_or_default()),
            None => self.build(),
        }
    }

    /// The quaternion filter's parameters for a sensor with `calibration` (`None` for the
    /// thesis filter): a fitted accelerometer is its own inclination reference.
    pub fn quaternion_config_for(
        &self,
        calibration: &SensorCalibration,
    ) -> Option<QuaternionConfig> {
        match self {
            FilterChoice::Quaternion(c) if calibration.accel != AccelCalibration::DATASHEET => {
                Some(QuaternionConfig {
                    compass_inclination: false,
                    ..*c
                })
            }
            FilterChoice::Quaternion(c) => Some(*c),
            FilterChoice::Thesis(_) => None,
        }
    }

    /// A fresh estimator.
    pub fn build(&self) -> Box<dyn fusion::OrientationEstimator + Send> {
        match self {
            FilterChoice::Thesis(c) => Box::new(fusion::ThesisFilter::new(*c).unwrap_or_default()),
            FilterChoice::Quaternion(c) => {
                Box::new(fusion::QuaternionFilter::new(*c).unwrap_or_default())
            }
        }
    }
}
