//! The thesis' per-sensor orientation algorithm (ch. 4): heading/pitch/roll state kept in both
//! compass frames (sec. 4.4), advanced by the gyro through eq. 4.6 (sec. 4.5), overwritten by
//! each compass reading (Table 4.1), then smoothed by a Kalman filter per angle (sec. 4.6).
//!
//! ```
//! use fusion::{ImuSample, OrientationEstimator, ThesisFilter, CompassReading};
//! use protocol::{CompassFrame, CompassWords};
//!
//! let mut f = ThesisFilter::default();
//! // A full packet: compass says heading 90°, level.
//! let words = CompassWords { heading: 900, pitch: 0, roll: 0 };
//! let mut s = ImuSample::gyro_only(1.0 / 30.0, [0.0; 3]);
//! s.compass = Some(CompassReading { words, frame: CompassFrame::Level });
//! f.update(&s).unwrap();
//! // Half packets: the board pitches up (FLU ω_y < 0 raises the nose) at 30 °/s for 1/30 s.
//! f.update(&ImuSample::gyro_only(1.0 / 30.0, [0.0, -30f32.to_radians(), 0.0])).unwrap();
//! let hpr = f.raw(CompassFrame::Level);
//! assert!((hpr.heading.to_degrees() - 90.0).abs() < 1e-3);
//! assert!((hpr.pitch.to_degrees() - 1.0).abs() < 1e-3);
//! ```
//!
//! Design notes:
//! - The gyro steps of the two frames are independent: the upright-front state integrates the
//!   rates expressed in its virtual board's axes (`board_to_frame`). A compass reading in either
//!   frame overwrites both, the other one through the exact rotation, so the two agree after every
//!   compass tick. Readings in the unused "upright sideways" frame are accepted the same way and
//!   reported in the level frame.
//! - The Kalman output is what is reported; it is not fed back into the gyro/compass state (the
//!   thesis filters "the new state information"; Table 4.1 is the unfiltered state).
//! - On a compass sample the state is the compass reading and that sample's gyro is not
//!   integrated (Table 4.1: sample 4 is `c_4`).

use nalgebra::UnitQuaternion;
use protocol::CompassFrame;

use crate::angles::{angles_in_frame, board_orientation, normalise, wrap_2pi, wrap_pi};
use crate::compass::{board_to_frame, from_words, HeadingPitchRoll};
use crate::estimator::{FramedAngles, ImuSample, OrientationEstimator, SampleError};
use crate::kalman::{update_angle, GainSchedule, KalmanConfig};
use crate::kinematics::{delta, thesis_rot, GyroMapping};

/// The two frames the garment's compasses use (sec. 4.4), in state-array order.
pub const FRAMES: [CompassFrame; 2] = [CompassFrame::Level, CompassFrame::UprightFront];

/// Options of the thesis filter.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
pub struct ThesisConfig {
    /// Eq. 4.6 (default) or the exact ZYX rates.
    pub mapping: GyroMapping,
    /// The Kalman filter of sec. 4.6, or `None` to report the raw state.
    pub kalman: Option<KalmanConfig>,
}

impl Default for ThesisConfig {
    fn default() -> Self {
        ThesisConfig {
            mapping: GyroMapping::Thesis,
            kalman: Some(KalmanConfig::DEFAULT),
        }
    }
}

/// A [`ThesisConfig`] with unusable Kalman parameters (see [`KalmanConfig::is_valid`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InvalidConfig;

impl core::fmt::Display for InvalidConfig {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("Kalman Q, R, P0 must be finite with Q >= 0, R > 0, P0 >= 0")
    }
}

#[cfg(feature = "std")]
impl std::error::Error for InvalidConfig {}

fn frame_index(frame: CompassFrame) -> usize {
    match frame {
        CompassFrame::UprightFront => 1,
        _ => 0,
    }
}

/// The thesis' orientation filter for one sensor.
#[derive(Debug, Clone)]
pub struct ThesisFilter {
    config: ThesisConfig,
    /// Gyro-integrated / compass-overwritten state per frame (Table 4.1).
    raw: [HeadingPitchRoll; 2],
    /// Kalman output per frame.
    filtered: [HeadingPitchRoll; 2],
    gains: Option<GainSchedule>,
    reported: usize,
    compass_seen: bool,
}

impl Default for ThesisFilter {
    fn default() -> Self {
        ThesisFilter::with_valid_config(ThesisConfig::default())
    }
}

impl ThesisFilter {
    /// A filter at heading, pitch and roll 0 in both frames, reporting the level frame.
    pub fn new(config: ThesisConfig) -> Result<ThesisFilter, InvalidConfig> {
        match config.kalman {
            Some(k) if !k.is_valid() => Err(InvalidConfig),
            _ => Ok(ThesisFilter::with_valid_config(config)),
        }
    }

    fn with_valid_config(config: ThesisConfig) -> ThesisFilter {
        ThesisFilter {
            config,
            raw: [HeadingPitchRoll::default(); 2],
            filtered: [HeadingPitchRoll::default(); 2],
            gains: config.kalman.map(GainSchedule::new),
            reported: 0,
            compass_seen: false,
        }
    }

    /// The configuration.
    pub fn config(&self) -> ThesisConfig {
        self.config
    }

    /// The unfiltered state in `frame` (level or upright front; upright sideways gives level).
    pub fn raw(&self, frame: CompassFrame) -> HeadingPitchRoll {
        self.raw[frame_index(frame)]
    }

    /// The Kalman output in `frame` (equal to [`raw`](Self::raw) without the Kalman filter).
    pub fn filtered(&self, frame: CompassFrame) -> HeadingPitchRoll {
        self.filtered[frame_index(frame)]
    }

    /// The frame being reported: that of the latest compass reading.
    pub fn reported_frame(&self) -> CompassFrame {
        FRAMES[self.reported]
    }

    /// True once a compass reading has set the absolute orientation.
    pub fn has_compass_fix(&self) -> bool {
        self.compass_seen
    }

    #[inline]
    fn gyro_step(&mut self, gyro: [f32; 3], dt: f32) {
        for (i, frame) in FRAMES.iter().enumerate() {
            let rot = thesis_rot(board_to_frame(gyro, *frame), dt);
            let s = self.raw[i];
            let d = delta(self.config.mapping, s, rot);
            self.raw[i] = normalise(HeadingPitchRoll {
                heading: s.heading + d.heading,
                pitch: s.pitch + d.pitch,
                roll: s.roll + d.roll,
            });
        }
    }

    fn compass_step(&mut self, reading: crate::estimator::CompassReading) {
        let hpr = normalise(from_words(reading.words));
        let q = board_orientation(hpr, reading.frame);
        for (i, frame) in FRAMES.iter().enumerate() {
            self.raw[i] = if *frame == reading.frame {
                hpr
            } else {
                angles_in_frame(&q, *frame)
            };
        }
        self.reported = frame_index(reading.frame);
        self.compass_seen = true;
    }

    #[inline]
    fn kalman_step(&mut self) {
        match self.gains.as_mut() {
            None => self.filtered = self.raw,
            Some(g) => {
                let k = g.step();
                for i in 0..2 {
                    let (x, y) = (self.filtered[i], self.raw[i]);
                    self.filtered[i] = HeadingPitchRoll {
                        heading: wrap_2pi(update_angle(x.heading, y.heading, k, true)),
                        pitch: update_angle(x.pitch, y.pitch, k, false),
                        roll: wrap_pi(update_angle(x.roll, y.roll, k, true)),
                    };
                }
            }
        }
    }
}

impl OrientationEstimator for ThesisFilter {
    fn update(&mut self, sample: &ImuSample) -> Result<(), SampleError> {
        sample.check_common()?;
        match sample.compass {
            Some(reading) => self.compass_step(reading),
            None => self.gyro_step(sample.gyro, sample.dt),
        }
        self.kalman_step();
        Ok(())
    }

    fn orientation(&self) -> UnitQuaternion<f32> {
        board_orientation(self.filtered[self.reported], FRAMES[self.reported])
    }

    fn heading_pitch_roll(&self) -> FramedAngles {
        FramedAngles {
            angles: self.filtered[self.reported],
            frame: FRAMES[self.reported],
        }
    }

    fn reset(&mut self) {
        *self = ThesisFilter::with_valid_config(self.config);
    }

    fn name(&self) -> &'static str {
        match (self.config.mapping, self.config.kalman.is_some()) {
            (GyroMapping::Thesis, true) => "thesis",
            (GyroMapping::Thesis, false) => "thesis-no-kalman",
            (GyroMapping::ExactZyx, true) => "thesis-exact-zyx",
            (GyroMapping::ExactZyx, false) => "thesis-exact-zyx-no-kalman",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimator::CompassReading;
    use protocol::CompassWords;

    fn compass(h: u16, p: i16, r: i16, frame: CompassFrame) -> ImuSample {
        let mut s = ImuSample::gyro_only(1.0 / 30.0, [0.0; 3]);
        s.compass = Some(CompassReading {
            words: CompassWords {
                heading: h,
                pitch: p,
                roll: r,
            },
            frame,
        });
        s
    }

    fn raw_only() -> ThesisFilter {
        ThesisFilter::new(ThesisConfig {
            mapping: GyroMapping::Thesis,
            kalman: None,
        })
        .unwrap()
    }

    #[test]
    fn table_4_1_compass_overwrites_gyro_accumulates() {
        let mut f = raw_only();
        let dt = 1.0 / 30.0;
        let yaw_rate = -0.3; // FLU ω_z < 0: turning clockwise, heading increases
        f.update(&compass(100, 0, 0, CompassFrame::Level)).unwrap(); // c1
        let c1 = f.raw(CompassFrame::Level).heading;
        f.update(&ImuSample::gyro_only(dt, [0.0, 0.0, yaw_rate]))
            .unwrap();
        f.update(&ImuSample::gyro_only(dt, [0.0, 0.0, yaw_rate]))
            .unwrap();
        let got = f.raw(CompassFrame::Level).heading;
        assert!((got - (c1 + 2.0 * 0.3 * dt)).abs() < 1e-5);
        // c4 overwrites, and that sample's gyro is not integrated.
        let mut s = compass(200, 0, 0, CompassFrame::Level);
        s.gyro = [0.0, 0.0, yaw_rate];
        f.update(&s).unwrap();
        assert!((f.raw(CompassFrame::Level).heading - 20f32.to_radians()).abs() < 1e-5);
    }

    #[test]
    fn both_frames_track_the_same_board() {
        let mut f = raw_only();
        // Arm hanging down, compass switched to upright front.
        f.update(&compass(450, 0, 0, CompassFrame::UprightFront))
            .unwrap();
        assert_eq!(f.reported_frame(), CompassFrame::UprightFront);
        let lvl = f.raw(CompassFrame::Level);
        assert!((lvl.pitch.to_degrees() + 90.0).abs() < 0.05, "{lvl:?}");
        // Swing the arm forward about board y... in upright front it is a pitch of the virtual
        // board, and both states keep describing one board.
        for _ in 0..30 {
            f.update(&ImuSample::gyro_only(1.0 / 30.0, [0.0, -0.5, 0.0]))
                .unwrap();
        }
        let a = board_orientation(f.raw(CompassFrame::Level), CompassFrame::Level);
        let b = board_orientation(
            f.raw(CompassFrame::UprightFront),
            CompassFrame::UprightFront,
        );
        assert!(a.angle_to(&b).to_degrees() < 3.0, "{}", a.angle_to(&b));
        assert!(f.limb_vector()[2] > -0.95); // moved away from straight down
    }

    #[test]
    fn refuses_bad_samples_without_changing_state() {
        let mut f = ThesisFilter::default();
        f.update(&compass(100, 50, -20, CompassFrame::Level))
            .unwrap();
        let before = f.heading_pitch_roll();
        for bad in [
            ImuSample::gyro_only(0.0, [0.0; 3]),
            ImuSample::gyro_only(f32::NAN, [0.0; 3]),
            ImuSample::gyro_only(-1.0, [0.0; 3]),
            ImuSample::gyro_only(1e9, [0.0; 3]),
            ImuSample::gyro_only(0.01, [f32::INFINITY, 0.0, 0.0]),
            ImuSample::gyro_only(0.01, [0.0, f32::NAN, 0.0]),
            compass(3601, 0, 0, CompassFrame::Level),
            compass(0, 901, 0, CompassFrame::Level),
            compass(0, 0, -1801, CompassFrame::Level),
        ] {
            assert!(f.update(&bad).is_err(), "{bad:?}");
        }
        assert!(f
            .update(&ImuSample::gyro_only(0.01, [1e30, 0.0, 0.0]))
            .is_err());
        assert_eq!(f.heading_pitch_roll(), before);
        // The largest accepted step stays finite.
        f.update(&ImuSample::gyro_only(10.0, [1000.0, -1000.0, 1000.0]))
            .unwrap();
        let q = f.orientation();
        assert!(q.coords.iter().all(|c| c.is_finite()));
    }

    #[test]
    fn invalid_kalman_config_is_an_error() {
        for k in [
            KalmanConfig {
                q: -1.0,
                ..KalmanConfig::DEFAULT
            },
            KalmanConfig {
                r: 0.0,
                ..KalmanConfig::DEFAULT
            },
            KalmanConfig {
                p0: f32::NAN,
                ..KalmanConfig::DEFAULT
            },
        ] {
            let c = ThesisConfig {
                kalman: Some(k),
                ..ThesisConfig::default()
            };
            assert_eq!(ThesisFilter::new(c).err(), Some(InvalidConfig));
        }
    }

    #[test]
    fn reset_and_names() {
        let mut f = ThesisFilter::default();
        f.update(&compass(100, 50, -20, CompassFrame::UprightFront))
            .unwrap();
        f.reset();
        assert!(!f.has_compass_fix());
        assert_eq!(f.reported_frame(), CompassFrame::Level);
        assert_eq!(f.name(), "thesis");
        let boxed: std::boxed::Box<dyn OrientationEstimator> = std::boxed::Box::new(raw_only());
        assert_eq!(boxed.name(), "thesis-no-kalman");
    }
}
