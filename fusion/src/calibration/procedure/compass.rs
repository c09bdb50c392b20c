//! The compass misalignment from the level-frame readings of the still poses (thesis sec.
//! 3.4.3), against the accelerometer's gravity direction.

use alloc::vec::Vec;

use protocol::{CompassFrame, CompassWords};

use super::{CalibrationSample, ProcedureError, Stretch};
use crate::calibration::{AccelCalibration, CompassMisalignment};

/// What [`fit_compass`] found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompassFit {
    /// The misalignment.
    pub misalignment: CompassMisalignment,
    /// Level-frame still readings used.
    pub readings: usize,
    /// Still readings in another frame (not used).
    pub other_frame: usize,
    /// Rms residual of the readings' pitch offsets about the fitted one, rad.
    pub rms_pitch_rad: f64,
    /// And of the roll offsets.
    pub rms_roll_rad: f64,
}

/// Fits the misalignment from the still full packets' level-frame compass words, gravity from
/// their accelerometer counts through `accel`.
pub fn fit_compass(
    samples: &[CalibrationSample],
    stretches: &[Stretch],
    accel: &AccelCalibration,
) -> Result<CompassFit, ProcedureError> {
    let mut pairs: Vec<([f32; 3], CompassWords)> = Vec::new();
    let mut other_frame = 0usize;
    for s in stretches {
        for x in &samples[s.start..s.end] {
            if let (Some(a), Some((w, frame))) = (x.accel, x.compass) {
                if frame != CompassFrame::Level {
                    other_frame += 1;
                    continue;
                }
                let g = accel.apply_g(a);
                pairs.push(([g[0] as f32, g[1] as f32, g[2] as f32], w));
            }
        }
    }
    let misalignment =
        CompassMisalignment::fit(&pairs).map_err(|error| ProcedureError::CompassFit {
            error,
            readings: pairs.len(),
            other_frame,
        })?;
    // Residuals: per-reading offsets about the fitted mean (the fit's own pitch limit).
    let (mut sp, mut sr, mut n) = (0.0f64, 0.0f64, 0usize);
    for (a, w) in &pairs {
        let [ax, ay, az] = *a;
        let pitch = libm::atan2f(ax, libm::sqrtf(ay * ay + az * az));
        if pitch.abs() > 60f32.to_radians() {
            continue;
        }
        let roll = libm::atan2f(ay, az);
        let c = crate::compass::from_words(*w);
        let dp = f64::from(c.pitch - pitch - misalignment.pitch);
        let dr = f64::from(crate::angles::wrap_pi(c.roll - roll - misalignment.roll));
        sp += dp * dp;
        sr += dr * dr;
        n += 1;
    }
    let n = n.max(1) as f64;
    Ok(CompassFit {
        misalignment,
        readings: pairs.len(),
        other_frame,
        rms_pitch_rad: libm::sqrt(sp / n),
        rms_roll_rad: libm::sqrt(sr / n),
    })
}
