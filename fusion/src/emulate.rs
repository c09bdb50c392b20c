//! HMC6343 emulation from raw accelerometer + magnetometer, so a filter that needs compass words
//! (the thesis filter) runs on sources without the part, such as BROAD's IMU logs
//! (`tier2 fuse`).
//!
//! The emulated part computes its words with [`tilt_compensate`] — the same function sim-bus's
//! HMC6343 model calls — quantises them with [`to_words`], and produces them at a configurable
//! rate (10 Hz, the part's maximum, by default).
//!
//! Frame switching follows the Tier-1 firmware's rule (thesis sec. 4.4): the next reading is
//! taken in "upright front" once the limb's pitch exceeds 60° in magnitude. To avoid chattering
//! around 60° it switches back to level only when |pitch| drops below 50° (10° hysteresis, the
//! same as `firmware-tier1`'s `LEVEL_BELOW_DECIDEG`; both thresholds configurable). The decision uses the limb pitch of the reading just taken
//! (`atan2(a_x, √(a_y² + a_z²))` from the same accelerometer sample), so like the real firmware
//! the new frame applies from the *next* reading.

use protocol::CompassFrame;

use crate::compass::{tilt_compensate, to_words};
use crate::estimator::{
    CompassReading, FramedAngles, ImuSample, OrientationEstimator, SampleError,
};

/// Settings of the emulated compass.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
pub struct CompassEmulatorConfig {
    /// Readings per second (the HMC6343 offers 1, 5 or 10).
    pub rate_hz: f32,
    /// Switch to upright front when |limb pitch| exceeds this, degrees.
    pub enter_upright_deg: f32,
    /// Switch back to level when |limb pitch| falls below this, degrees.
    pub exit_upright_deg: f32,
    /// `false` keeps the level frame throughout.
    pub switch_frames: bool,
}

impl Default for CompassEmulatorConfig {
    fn default() -> Self {
        CompassEmulatorConfig {
            rate_hz: 10.0,
            enter_upright_deg: 60.0,
            exit_upright_deg: 50.0,
            switch_frames: true,
        }
    }
}

/// An emulated HMC6343.
#[derive(Debug, Clone)]
pub struct CompassEmulator {
    config: CompassEmulatorConfig,
    period: f32,
    since_last: f32,
    frame: CompassFrame,
    started: bool,
}

impl CompassEmulator {
    /// A compass that reads on the first sample and every `1/rate_hz` s after. A rate that is
    /// not finite and positive is replaced by 10 Hz.
    pub fn new(config: CompassEmulatorConfig) -> CompassEmulator {
        let rate = if config.rate_hz.is_finite() && config.rate_hz > 0.0 {
            config.rate_hz
        } else {
            10.0
        };
        CompassEmulator {
            config: CompassEmulatorConfig {
                rate_hz: rate,
                ..config
            },
            period: 1.0 / rate,
            since_last: 0.0,
            frame: CompassFrame::Level,
            started: false,
        }
    }

    /// The frame the next reading will be in.
    pub fn frame(&self) -> CompassFrame {
        self.frame
    }

    /// Advance by `dt` s; a reading when one is due. Readings fall on the sample nearest to each
    /// period boundary. Non-finite or zero vectors give no reading (the time still passes).
    pub fn step(&mut self, dt: f32, accel: [f32; 3], mag: [f32; 3]) -> Option<CompassReading> {
        if dt.is_finite() && dt > 0.0 {
            self.since_last += dt;
        }
        if self.started && self.since_last + 0.5 * dt < self.period {
            return None;
        }
        let hpr = tilt_compensate(accel, mag, self.frame)?;
        let reading = CompassReading {
            words: to_words(hpr),
            frame: self.frame,
        };
        if self.started {
            self.since_last -= self.period;
            if !(0.0..self.period).contains(&self.since_last) {
                self.since_last = 0.0; // a long gap: restart the phase
            }
        } else {
            self.started = true;
            self.since_last = 0.0;
        }
        if self.config.switch_frames {
            let [ax, ay, az] = accel;
            let limb_pitch = libm::atan2f(ax, libm::sqrtf(ay * ay + az * az))
                .to_degrees()
                .abs();
            self.frame = match self.frame {
                CompassFrame::Level if limb_pitch > self.config.enter_upright_deg => {
                    CompassFrame::UprightFront
                }
                CompassFrame::UprightFront if limb_pitch < self.config.exit_upright_deg => {
                    CompassFrame::Level
                }
                f => f,
            };
        }
        Some(reading)
    }

    /// Back to the state of [`new`](Self::new).
    pub fn reset(&mut self) {
        *self = CompassEmulator::new(self.config);
    }
}

/// An estimator fed emulated compass readings whenever a sample has a magnetometer but no
/// compass reading of its own.
#[derive(Debug, Clone)]
pub struct WithCompassEmulation<E> {
    inner: E,
    compass: CompassEmulator,
}

impl<E: OrientationEstimator> WithCompassEmulation<E> {
    /// Wrap `inner`.
    pub fn new(inner: E, config: CompassEmulatorConfig) -> WithCompassEmulation<E> {
        WithCompassEmulation {
            inner,
            compass: CompassEmulator::new(config),
        }
    }

    /// The wrapped estimator.
    pub fn inner(&self) -> &E {
        &self.inner
    }

    /// The emulated compass.
    pub fn compass(&self) -> &CompassEmulator {
        &self.compass
    }
}

impl<E: OrientationEstimator> OrientationEstimator for WithCompassEmulation<E> {
    fn update(&mut self, sample: &ImuSample) -> Result<(), SampleError> {
        sample.check_common()?;
        match (sample.compass, sample.mag) {
            (None, Some(mag)) => {
                let reading = self.compass.step(sample.dt, sample.accel, mag);
                self.inner.update(&ImuSample {
                    compass: reading,
                    ..*sample
                })
            }
            _ => self.inner.update(sample),
        }
    }

    fn orientation(&self) -> nalgebra::UnitQuaternion<f32> {
        self.inner.orientation()
    }

    fn heading_pitch_roll(&self) -> FramedAngles {
        self.inner.heading_pitch_roll()
    }

    fn limb_vector(&self) -> [f32; 3] {
        self.inner.limb_vector()
    }

    fn reset(&mut self) {
        self.inner.reset();
        self.compass.reset();
    }

    fn name(&self) -> &'static str {
        self.inner.name()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::angles::{angles_in_frame, hpr_to_quaternion, wrap_pi};
    use crate::compass::HeadingPitchRoll;
    use crate::ThesisFilter;
    use nalgebra::Vector3;

    const INC: f32 = 65.0 * core::f32::consts::PI / 180.0;

    fn sensed(q: &nalgebra::UnitQuaternion<f32>) -> ([f32; 3], [f32; 3]) {
        let g = q.inverse() * Vector3::new(0.0, 0.0, 9.81);
        let m = q.inverse() * Vector3::new(0.0, 50.0 * INC.cos(), -50.0 * INC.sin());
        ([g.x, g.y, g.z], [m.x, m.y, m.z])
    }

    #[test]
    fn rate_and_frames_with_hysteresis() {
        let mut c = CompassEmulator::new(CompassEmulatorConfig::default());
        let dt = 1.0 / 60.0;
        let mut readings = 0;
        let mut frames = std::vec::Vec::new();
        // Pitch ramps 0 → 80° → 0 over 4 s.
        for i in 0..240 {
            let t = i as f32 * dt;
            let p = 80f32.to_radians() * (1.0 - (t - 2.0).abs() / 2.0);
            let q = hpr_to_quaternion(HeadingPitchRoll {
                heading: 0.5,
                pitch: p,
                roll: 0.0,
            });
            let (a, m) = sensed(&q);
            if let Some(r) = c.step(dt, a, m) {
                readings += 1;
                frames.push((p.to_degrees(), r.frame));
                // The words describe the board in their frame.
                let want = angles_in_frame(&q, r.frame);
                let got = crate::compass::from_words(r.words);
                assert!(wrap_pi(got.heading - want.heading).abs() < 0.01 || want.pitch.abs() > 1.5);
                assert!((got.pitch - want.pitch).abs() < 0.01);
            }
        }
        assert_eq!(readings, 40, "10 Hz over 4 s at 60 Hz");
        // Upright front only after a reading above 60°, level again only after one below 50°.
        for w in frames.windows(2) {
            let ((p0, f0), (_, f1)) = (w[0], w[1]);
            if f0 == CompassFrame::Level && f1 == CompassFrame::UprightFront {
                assert!(p0 > 60.0);
            }
            if f0 == CompassFrame::UprightFront && f1 == CompassFrame::Level {
                assert!(p0 < 50.0);
            }
        }
        assert!(frames.iter().any(|(_, f)| *f == CompassFrame::UprightFront));
        assert_eq!(frames.last().unwrap().1, CompassFrame::Level);
    }

    #[test]
    fn thesis_filter_runs_on_accel_and_mag_only() {
        let q = hpr_to_quaternion(HeadingPitchRoll {
            heading: 2.0,
            pitch: -1.3,
            roll: 0.4,
        });
        let (a, m) = sensed(&q);
        let mut f =
            WithCompassEmulation::new(ThesisFilter::default(), CompassEmulatorConfig::default());
        for _ in 0..100 {
            let s = ImuSample {
                dt: 0.01,
                gyro: [0.0; 3],
                accel: a,
                compass: None,
                mag: Some(m),
            };
            f.update(&s).unwrap();
        }
        assert_eq!(f.inner().reported_frame(), CompassFrame::UprightFront);
        assert!(f.orientation().angle_to(&q).to_degrees() < 0.3);
        // Bad magnetometer data gives no reading but does not stop the gyro path.
        let s = ImuSample {
            dt: 0.01,
            gyro: [0.0; 3],
            accel: a,
            compass: None,
            mag: Some([f32::NAN; 3]),
        };
        assert!(f.update(&s).is_ok());
    }
}
