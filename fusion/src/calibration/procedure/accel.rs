//! The accelerometer from the poses' mean counts (thesis sec. 3.4.1, 5.4 method D).

use alloc::vec::Vec;

use super::still::mean3;
use super::{CalibrationSample, ProcedureError, Stretch};
use crate::calibration::AccelCalibration;

/// Which accelerometer model to fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AccelModel {
    /// Sensitivity and offset per axis ([`AccelCalibration::fit_6`]).
    SixParameters,
    /// Also the three cross-axis terms ([`AccelCalibration::fit_9`]).
    NineParameters,
}

impl AccelModel {
    /// The model of `n` parameters (6 or 9).
    pub fn with_parameters(n: u8) -> Option<AccelModel> {
        match n {
            6 => Some(AccelModel::SixParameters),
            9 => Some(AccelModel::NineParameters),
            _ => None,
        }
    }

    /// Parameters, which is also the least number of poses.
    pub fn parameters(self) -> usize {
        match self {
            AccelModel::SixParameters => 6,
            AccelModel::NineParameters => 9,
        }
    }
}

/// One pose: its stretch and mean counts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseMean {
    /// The still stretch.
    pub stretch: Stretch,
    /// Mean accelerometer counts over it.
    pub counts: [f64; 3],
}

/// What [`fit_accel`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct AccelFit {
    /// The fitted calibration.
    pub calibration: AccelCalibration,
    /// The poses it was fitted to.
    pub poses: Vec<PoseMean>,
    /// Every still sample's counts (for Table 5.4's |a| statistics).
    pub still: Vec<[f64; 3]>,
}

/// Fits `model` to the mean counts of each still stretch.
pub fn fit_accel(
    samples: &[CalibrationSample],
    stretches: &[Stretch],
    model: AccelModel,
) -> Result<AccelFit, ProcedureError> {
    let poses: Vec<PoseMean> = stretches
        .iter()
        .map(|s| {
            let v: Vec<[f64; 3]> = samples[s.start..s.end]
                .iter()
                .filter_map(|x| x.accel)
                .collect();
            PoseMean {
                stretch: *s,
                counts: mean3(&v),
            }
        })
        .collect();
    let needed = model.parameters();
    if poses.len() < needed {
        return Err(ProcedureError::TooFewPoses {
            found: poses.len(),
            needed,
        });
    }
    let means: Vec<[f64; 3]> = poses.iter().map(|p| p.counts).collect();
    let calibration = match model {
        AccelModel::SixParameters => AccelCalibration::fit_6(&means),
        AccelModel::NineParameters => AccelCalibration::fit_9(&means),
    }
    .map_err(ProcedureError::Fit)?;
    let still = stretches
        .iter()
        .flat_map(|s| samples[s.start..s.end].iter().filter_map(|x| x.accel))
        .collect();
    Ok(AccelFit {
        calibration,
        poses,
        still,
    })
}
