//! HMC6343 calibration (thesis sec. 3.4.3): the board-misalignment offset of the compass
//! against the (calibrated) accelerometer's gravity direction. The part's hard-iron user
//! calibration runs on the Tier-1 board, which owns the compass (`firmware_tier1::node`,
//! `NodeConfig::hard_iron_calibration_ms`); its offsets stay in the part's EEPROM.

use crate::angles::wrap_pi;
use crate::compass::{from_words, HeadingPitchRoll};
use protocol::CompassWords;

use super::FitError;

/// Pitch and roll offsets of the compass breakout relative to the board (rad), level frame.
/// Heading misalignment is not observable from gravity and is not estimated.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
pub struct CompassMisalignment {
    /// Compass pitch minus the accelerometer's pitch.
    pub pitch: f32,
    /// Compass roll minus the accelerometer's roll.
    pub roll: f32,
}

impl CompassMisalignment {
    /// Mean offset over still samples `(accel in board axes, level-frame compass words)`.
    /// Samples with |pitch| > 60° (where the level frame's roll is ill-conditioned) are
    /// skipped; at least 3 usable samples are needed.
    pub fn fit(still: &[([f32; 3], CompassWords)]) -> Result<CompassMisalignment, FitError> {
        let (mut dp, mut dr, mut n) = (0f64, 0f64, 0usize);
        for (a, w) in still {
            if !a.iter().all(|v| v.is_finite()) {
                return Err(FitError::NonFinite);
            }
            let [ax, ay, az] = *a;
            let norm = libm::sqrtf(ax * ax + ay * ay + az * az);
            if norm == 0.0 {
                continue;
            }
            let pitch = libm::atan2f(ax, libm::sqrtf(ay * ay + az * az));
            if pitch.abs() > 60f32.to_radians() {
                continue;
            }
            let roll = libm::atan2f(ay, az);
            let c = from_words(*w);
            dp += (c.pitch - pitch) as f64;
            dr += wrap_pi(c.roll - roll) as f64;
            n += 1;
        }
        if n < 3 {
            return Err(FitError::TooFewSamples { needed: 3, got: n });
        }
        Ok(CompassMisalignment {
            pitch: (dp / n as f64) as f32,
            roll: (dr / n as f64) as f32,
        })
    }

    /// Remove the offset from level-frame angles.
    pub fn correct(&self, hpr: HeadingPitchRoll) -> HeadingPitchRoll {
        crate::angles::normalise(HeadingPitchRoll {
            heading: hpr.heading,
            pitch: hpr.pitch - self.pitch,
            roll: hpr.roll - self.roll,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn misalignment_recovers_offsets() {
        let (dp, dr) = (2f32.to_radians(), -1.5f32.to_radians());
        let mut still = std::vec::Vec::new();
        for i in 0..10 {
            let p = (i as f32 * 10.0 - 40.0).to_radians();
            let r = (i as f32 * 25.0 - 100.0).to_radians();
            // Gravity reading for pitch p, roll r (docs/frames.md tilt compensation).
            let a = [p.sin(), p.cos() * r.sin(), p.cos() * r.cos()].map(|v| v * 9.81);
            let w = CompassWords {
                heading: 100,
                pitch: ((p + dp).to_degrees() * 10.0).round() as i16,
                roll: ((r + dr).to_degrees() * 10.0).round() as i16,
            };
            still.push((a, w));
        }
        let m = CompassMisalignment::fit(&still).unwrap();
        assert!((m.pitch - dp).abs() < 0.1f32.to_radians());
        assert!((m.roll - dr).abs() < 0.1f32.to_radians());
        assert!(CompassMisalignment::fit(&still[..2]).is_err());
    }
}
