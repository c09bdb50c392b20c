//! HMC6343 calibration (thesis sec. 3.4.3): the board-misalignment offset of the compass
//! against the (calibrated) accelerometer's gravity direction, and the part's hard-iron user
//! calibration as a command sequence the daemon can drive.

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

/// HMC6343 "enter user calibration mode" command (SENSORS.md).
pub const CMD_ENTER_USER_CALIBRATION: u8 = 0x71;
/// HMC6343 "exit user calibration mode" command; the part stores the new hard-iron offsets.
pub const CMD_EXIT_USER_CALIBRATION: u8 = 0x7E;

/// One thing the daemon must do during the hard-iron procedure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HardIronStep {
    /// Send this one-byte command to the sensor's HMC6343.
    Command(u8),
    /// Wait this long before the next step, ms.
    Wait(u32),
    /// Ask the user to turn the sensor steadily; the step is done once the heading has turned
    /// through `degrees` in total (report progress with [`HardIronProcedure::observe_heading`])
    /// and at least `min_seconds` have passed.
    Rotate {
        /// Total heading change required, degrees.
        degrees: u16,
        /// Shortest acceptable duration, s (steady turns, not a flick).
        min_seconds: u16,
    },
}

/// The hard-iron user calibration (thesis sec. 3.4.3: two steady rotations, then the part
/// resets its magnetometer offsets): enter calibration mode, two full level turns, exit.
pub const HARD_IRON_SEQUENCE: [HardIronStep; 4] = [
    HardIronStep::Command(CMD_ENTER_USER_CALIBRATION),
    HardIronStep::Wait(1),
    HardIronStep::Rotate {
        degrees: 720,
        min_seconds: 20,
    },
    HardIronStep::Command(CMD_EXIT_USER_CALIBRATION),
];

/// A driver for [`HARD_IRON_SEQUENCE`]: ask for the current step, report heading observations
/// and elapsed time, advance.
#[derive(Debug, Clone, Default)]
pub struct HardIronProcedure {
    index: usize,
    turned_deg: f32,
    elapsed_s: f32,
    last_heading: Option<f32>,
}

impl HardIronProcedure {
    /// At the first step.
    pub fn new() -> HardIronProcedure {
        HardIronProcedure::default()
    }

    /// The step to perform now; `None` when finished.
    pub fn current(&self) -> Option<HardIronStep> {
        HARD_IRON_SEQUENCE.get(self.index).copied()
    }

    /// Mark a `Command` or `Wait` step done (ignored during `Rotate`, which completes itself).
    pub fn step_done(&mut self) {
        if !matches!(self.current(), Some(HardIronStep::Rotate { .. }) | None) {
            self.index += 1;
        }
    }

    /// During `Rotate`: a heading observation (rad) after `dt` s. Returns the turn so far,
    /// degrees. Advances past `Rotate` when it is complete.
    pub fn observe_heading(&mut self, heading: f32, dt: f32) -> f32 {
        if let Some(HardIronStep::Rotate {
            degrees,
            min_seconds,
        }) = self.current()
        {
            if heading.is_finite() {
                if let Some(last) = self.last_heading {
                    self.turned_deg += wrap_pi(heading - last).to_degrees().abs();
                }
                self.last_heading = Some(heading);
            }
            if dt.is_finite() && dt > 0.0 {
                self.elapsed_s += dt;
            }
            if self.turned_deg >= degrees as f32 && self.elapsed_s >= min_seconds as f32 {
                self.index += 1;
            }
        }
        self.turned_deg
    }

    /// True when every step is done.
    pub fn finished(&self) -> bool {
        self.current().is_none()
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

    #[test]
    fn hard_iron_sequence_runs_to_the_end() {
        let mut p = HardIronProcedure::new();
        assert_eq!(p.current(), Some(HardIronStep::Command(0x71)));
        p.step_done();
        p.step_done();
        assert!(matches!(p.current(), Some(HardIronStep::Rotate { .. })));
        p.step_done(); // ignored
        let mut h = 0.0f32;
        for _ in 0..300 {
            h += 0.1; // rad per 0.1 s: 2.4 turns in 30 s
            p.observe_heading(crate::angles::wrap_2pi(h), 0.1);
        }
        assert_eq!(p.current(), Some(HardIronStep::Command(0x7E)));
        p.step_done();
        assert!(p.finished());
    }
}
