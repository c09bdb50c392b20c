//! LPR530AL pair calibration (thesis sec. 3.4.4): the zero-rate level of each output from still
//! data, the sensitivity per board axis from the turns between still poses, and the combination
//! of the two chips' z readings.
//!
//! Counts → rate for one output: `ω = (c − zero) / sensitivity`, sensitivity in LSB per rad/s
//! (signed: a chip mounted with its axis against the board axis has a negative one).
//!
//! **Board z is measured twice** (chip A and chip B). The two readings are combined by
//! inverse-variance weighting with each output's quantisation variance, which is ∝ 1/sens²:
//! both from the 4× outputs → their mean (noise ÷ √2); one from the 1× fallback (saturated 4×)
//! → weights 16 : 1, effectively the 4× reading; one chip faulty → the other alone.
//!
//! Sensitivities per board axis from the turns between still poses: [`sensitivity`].

mod sensitivity;

pub use sensitivity::{
    GyroScaleError, GyroScaleFit, GyroTurn, TurnSample, MAX_SCALE_ERROR, MIN_OBSERVED_ROTATION_RAD,
    MIN_TURNS,
};

use protocol::{Faults, GyroCounts, Saturation};

use super::FitError;

/// ADC counts per volt: a 10-bit converter on a 3.3 V reference (SENSORS.md).
pub const ADC_COUNTS_PER_VOLT: f32 = 1024.0 / 3.3;
/// 4× output sensitivity, V per rad/s (3.33 mV/(°/s), LPR530AL datasheet).
pub const SENSITIVITY_4X_V_PER_RAD_S: f32 = 3.33e-3 * 180.0 / core::f32::consts::PI;
/// 1× output sensitivity, V per rad/s (0.83 mV/(°/s)).
pub const SENSITIVITY_1X_V_PER_RAD_S: f32 = 0.83e-3 * 180.0 / core::f32::consts::PI;
/// Typical zero-rate level, V (1.23 V).
pub const ZERO_RATE_V: f32 = 1.23;

/// Calibration of the four rate outputs, indexed `[a_x, a_z, b_y, b_z]` as in [`GyroCounts`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
pub struct GyroCalibration {
    /// Zero-rate counts of the 4× outputs (fitted from still data).
    pub zero_4x: [f32; 4],
    /// Zero-rate counts of the 1× outputs (datasheet level; the 1× output is only sent when the
    /// 4× one saturates, so still data never shows it).
    pub zero_1x: [f32; 4],
    /// 4× sensitivities, counts per rad/s.
    pub sens_4x: [f32; 4],
    /// 1× sensitivities, counts per rad/s.
    pub sens_1x: [f32; 4],
}

impl Default for GyroCalibration {
    fn default() -> Self {
        GyroCalibration::DATASHEET
    }
}

/// Why counts could not be turned into rates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GyroError {
    /// Chip A is faulty: no board x rate.
    ChipAFaulty,
    /// Chip B is faulty: no board y rate.
    ChipBFaulty,
}

impl GyroCalibration {
    /// Datasheet values for every output.
    pub const DATASHEET: GyroCalibration = GyroCalibration {
        zero_4x: [ZERO_RATE_V * ADC_COUNTS_PER_VOLT; 4],
        zero_1x: [ZERO_RATE_V * ADC_COUNTS_PER_VOLT; 4],
        sens_4x: [SENSITIVITY_4X_V_PER_RAD_S * ADC_COUNTS_PER_VOLT; 4],
        sens_1x: [SENSITIVITY_1X_V_PER_RAD_S * ADC_COUNTS_PER_VOLT; 4],
    };

    /// Fit the 4× zero-rate levels from still samples (none saturated): the mean per output.
    /// Sensitivities are kept.
    pub fn fit_zero_rate(&self, still: &[GyroCounts]) -> Result<GyroCalibration, FitError> {
        if still.is_empty() {
            return Err(FitError::TooFewSamples { needed: 1, got: 0 });
        }
        let mut sum = [0f64; 4];
        for c in still {
            for (s, v) in sum.iter_mut().zip([c.a_x, c.a_z, c.b_y, c.b_z]) {
                *s += v as f64;
            }
        }
        let n = still.len() as f64;
        Ok(GyroCalibration {
            zero_4x: sum.map(|s| (s / n) as f32),
            ..*self
        })
    }

    fn rate(&self, i: usize, counts: u16, one_x: bool) -> (f32, f32) {
        let (zero, sens) = if one_x {
            (self.zero_1x[i], self.sens_1x[i])
        } else {
            (self.zero_4x[i], self.sens_4x[i])
        };
        let sens = if sens == 0.0 || !sens.is_finite() {
            1.0
        } else {
            sens
        };
        ((counts as f32 - zero) / sens, sens * sens)
    }

    /// Board FLU rates, rad/s, from one packet's counts, saturation flags and faults.
    pub fn rates(
        &self,
        counts: &GyroCounts,
        saturation: &Saturation,
        faults: &Faults,
    ) -> Result<[f32; 3], GyroError> {
        if faults.gyro_a {
            return Err(GyroError::ChipAFaulty);
        }
        if faults.gyro_b {
            return Err(GyroError::ChipBFaulty);
        }
        let (x, _) = self.rate(0, counts.a_x, saturation.a_x);
        let (y, _) = self.rate(2, counts.b_y, saturation.b_y);
        let (za, wa) = self.rate(1, counts.a_z, saturation.a_z);
        let (zb, wb) = self.rate(3, counts.b_z, saturation.b_z);
        let z = (wa * za + wb * zb) / (wa + wb);
        Ok([x, y, z])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_rate_fit_and_z_combination() {
        let cal = GyroCalibration::DATASHEET;
        let still: Vec<GyroCounts> = (0..100)
            .map(|i| GyroCounts {
                a_x: 380 + (i % 2),
                a_z: 383,
                b_y: 379,
                b_z: 381 + (i % 3 == 0) as u16,
            })
            .collect();
        let fit = cal.fit_zero_rate(&still).unwrap();
        assert!((fit.zero_4x[0] - 380.5).abs() < 1e-4);
        let r = fit
            .rates(&still[1], &Saturation::default(), &Faults::default())
            .unwrap();
        assert!(r.iter().all(|v| v.abs() < 0.02), "{r:?}");
        // z: both 4× → mean.
        let c = GyroCounts {
            a_x: 381,
            a_z: 383 + 20,
            b_y: 379,
            b_z: 381 + 30,
        };
        let z = fit
            .rates(&c, &Saturation::default(), &Faults::default())
            .unwrap()[2];
        let expect = (20.0 + 30.0 - (fit.zero_4x[3] - 381.0)) / 2.0 / fit.sens_4x[1];
        assert!((z - expect).abs() < 1e-3, "{z} {expect}");
        // One 1× reading: weighted 1/16 relative to the 4× one.
        let sat = Saturation {
            b_z: true,
            ..Saturation::default()
        };
        let za = 20.0 / fit.sens_4x[1];
        let c1 = GyroCounts {
            b_z: (fit.zero_1x[3] + za * fit.sens_1x[3] + 0.5) as u16,
            ..c
        };
        let z1 = fit.rates(&c1, &sat, &Faults::default()).unwrap()[2];
        // The 1× count alone is off by up to half its 4× larger LSB; weighted it moves z little.
        assert!(
            (z1 - za).abs() < 0.5 / fit.sens_1x[3] / 17.0 + 1e-4,
            "{z1} {za}"
        );
        assert_eq!(
            fit.rates(
                &c,
                &sat,
                &Faults {
                    gyro_b: true,
                    ..Faults::default()
                }
            ),
            Err(GyroError::ChipBFaulty)
        );
        assert!(cal.fit_zero_rate(&[]).is_err());
    }
}
