//! The gyros from the still poses and the turns between them (thesis sec. 3.4.2, 3.4.4):
//! the 4× zero-rate levels over every still sample, then the sensitivity per board axis from
//! the turns ([`GyroCalibration::fit_sensitivity`]), which needs a fitted accelerometer for
//! the gravity direction at both ends of each turn.

use alloc::vec::Vec;

use protocol::GyroCounts;

use super::turns::{find_turns, turn_margin, DetectedTurn, TurnSkip};
use super::{CalibrationSample, ProcedureError, Stretch};
use crate::calibration::{
    AccelCalibration, GyroCalibration, GyroScaleError, GyroScaleFit, GyroTurn, SensorCalibration,
};

/// One 4× output's zero-rate level and how well the still samples agree with it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZeroRateOutput {
    /// Fitted zero level, counts.
    pub zero: f64,
    /// Datasheet zero level, counts.
    pub datasheet: f64,
    /// Fitted minus datasheet level as a rate, °/s.
    pub bias_dps: f64,
    /// Standard deviation of the still samples about the level, °/s.
    pub resid_sd_dps: f64,
    /// Spread (max − min) of the per-pose means: drift, or residual motion, °/s.
    pub pose_spread_dps: f64,
}

/// Whose sensitivities a gyro entry keeps when the turns cannot give new ones.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeptSensitivity {
    /// The datasheet's (the previous entry had no fitted ones).
    Datasheet,
    /// The previous entry's fitted ones.
    Previous,
}

/// What became of the sensitivity fit.
// One per calibration run: the variants' sizes do not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum SensitivityOutcome {
    /// Not attempted: the previous entry has no fitted accelerometer, and the turns need its
    /// gravity direction.
    NeedsAccel,
    /// Fitted.
    Fitted {
        /// The turns used.
        turns: Vec<DetectedTurn>,
        /// Turns skipped, with the reason.
        skipped: Vec<TurnSkip>,
        /// Sample period the turns were integrated with, s.
        dt_s: f64,
        /// The calibration the fit started from (fitted zero levels, datasheet
        /// sensitivities, so the result depends on this recording only).
        start: GyroCalibration,
        /// The fit.
        fit: GyroScaleFit,
    },
    /// Refused; the kept sensitivities stay.
    Refused {
        /// Turns found.
        turns: usize,
        /// Turns skipped, with the reason.
        skipped: Vec<TurnSkip>,
        /// Why.
        error: GyroScaleError,
    },
}

/// What [`fit_gyro`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct GyroFit {
    /// The new gyro entry.
    pub calibration: GyroCalibration,
    /// Still samples the zero levels come from.
    pub still_samples: usize,
    /// Per 4× output `[a_x, a_z, b_y, b_z]`.
    pub outputs: [ZeroRateOutput; 4],
    /// Whose sensitivities stay unless the turns give new ones.
    pub kept: KeptSensitivity,
    /// The sensitivity fit.
    pub sensitivity: SensitivityOutcome,
}

/// Zero-rate levels from every clean still sample, then sensitivities from the turns between
/// the stretches (`window` the still window, samples; `sample_rate_hz` the boards' rate),
/// starting from `previous`'s entry.
pub fn fit_gyro(
    samples: &[CalibrationSample],
    stretches: &[Stretch],
    previous: &SensorCalibration,
    window: usize,
    sample_rate_hz: f64,
) -> Result<GyroFit, ProcedureError> {
    let clean_gyro = |s: &Stretch| {
        samples[s.start..s.end]
            .iter()
            .filter(|x| x.clean)
            .filter_map(|x| x.gyro)
    };
    let still: Vec<GyroCounts> = stretches.iter().flat_map(clean_gyro).collect();
    let fit = previous
        .gyro
        .fit_zero_rate(&still)
        .map_err(ProcedureError::Fit)?;
    let outputs = core::array::from_fn(|k| {
        let get = |c: &GyroCounts| f64::from([c.a_x, c.a_z, c.b_y, c.b_z][k]);
        let z = f64::from(fit.zero_4x[k]);
        let sens = f64::from(fit.sens_4x[k]);
        let ds = f64::from(GyroCalibration::DATASHEET.zero_4x[k]);
        let var = still
            .iter()
            .map(|c| (get(c) - z) * (get(c) - z))
            .sum::<f64>()
            / still.len().max(1) as f64;
        let pose_means: Vec<f64> = stretches
            .iter()
            .filter_map(|s| {
                let v: Vec<f64> = clean_gyro(s).map(|c| get(&c)).collect();
                (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
            })
            .collect();
        let spread = pose_means.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
            - pose_means.iter().cloned().fold(f64::INFINITY, f64::min);
        let dps = |counts: f64| libm::fabs((counts / sens).to_degrees());
        ZeroRateOutput {
            zero: z,
            datasheet: ds,
            bias_dps: (z - ds) / sens * 180.0 / core::f64::consts::PI,
            resid_sd_dps: dps(libm::sqrt(var)),
            pose_spread_dps: dps(spread),
        }
    });
    let ds = GyroCalibration::DATASHEET;
    let kept = if (fit.sens_4x, fit.sens_1x) == (ds.sens_4x, ds.sens_1x) {
        KeptSensitivity::Datasheet
    } else {
        KeptSensitivity::Previous
    };
    let mut out = GyroFit {
        calibration: fit,
        still_samples: still.len(),
        outputs,
        kept,
        sensitivity: SensitivityOutcome::NeedsAccel,
    };
    if previous.accel == AccelCalibration::DATASHEET {
        return Ok(out);
    }
    let start = GyroCalibration {
        sens_4x: ds.sens_4x,
        sens_1x: ds.sens_1x,
        ..fit
    };
    let (turns, skipped) = find_turns(
        samples,
        stretches,
        turn_margin(window),
        sample_rate_hz,
        &previous.accel,
    );
    let dt_s = 1.0 / sample_rate_hz;
    let gyro_turns: Vec<GyroTurn> = turns.iter().map(|t| t.gyro_turn(dt_s, &start)).collect();
    let result = start.fit_sensitivity(&gyro_turns);
    drop(gyro_turns);
    out.sensitivity = match result {
        Ok(scale_fit) => {
            out.calibration = scale_fit.calibration;
            SensitivityOutcome::Fitted {
                turns,
                skipped,
                dt_s,
                start,
                fit: scale_fit,
            }
        }
        Err(error) => SensitivityOutcome::Refused {
            turns: turns.len(),
            skipped,
            error,
        },
    };
    Ok(out)
}
