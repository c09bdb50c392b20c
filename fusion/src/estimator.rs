//! The interface every orientation filter offers the daemon: fed one calibrated sample at a
//! time, in SI units, board FLU axes; asked for the board's orientation (board → ENU).
//!
//! The trait is object safe, so the daemon can hold a `Box<dyn OrientationEstimator>` per
//! sensor and a quaternion filter can sit beside the thesis one.

use nalgebra::{UnitQuaternion, Vector3};
use protocol::{CompassFrame, CompassWords};

use crate::angles::quaternion_to_hpr;
use crate::compass::HeadingPitchRoll;

/// Longest sample interval accepted, s. The daemon's dt is the sequence step times the sample
/// period; a 255-packet gap at 30 Hz is 8.5 s.
pub const MAX_DT: f32 = 10.0;

/// Largest angular rate accepted, rad/s (the LPR530AL's 1× range is ±1200 °/s ≈ 21 rad/s);
/// bounds every gyro step so angles stay finite.
pub const MAX_RATE: f32 = 1000.0;

/// One HMC6343 heading-data reading and the frame its words are in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CompassReading {
    /// Heading, pitch, roll words (tenths of a degree).
    pub words: CompassWords,
    /// Orientation frame the words are expressed in.
    pub frame: CompassFrame,
}

/// One calibrated sample of one sensor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuSample {
    /// Time since the previous sample, s (> 0).
    pub dt: f32,
    /// Angular rate, rad/s, board FLU axes.
    pub gyro: [f32; 3],
    /// Specific force, m/s², board FLU axes (a board lying still face-up reads (0, 0, +9.81)).
    pub accel: [f32; 3],
    /// The compass reading of a full packet; `None` in half packets.
    pub compass: Option<CompassReading>,
    /// Magnetic field, µT, board FLU axes, when the source has a raw magnetometer (BROAD).
    pub mag: Option<[f32; 3]>,
}

/// Why a sample was refused. A refused sample leaves the estimator's state unchanged.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleError {
    /// `dt` not finite, not positive, or above [`MAX_DT`].
    BadDt,
    /// A gyro component is NaN, infinite or beyond ±[`MAX_RATE`].
    BadGyro,
    /// An accelerometer component is NaN or infinite (only filters that use it check).
    NonFiniteAccel,
    /// A magnetometer component is NaN or infinite (only filters that use it check).
    NonFiniteMag,
    /// Compass words outside the HMC6343's ranges (heading ≤ 3600, |pitch| ≤ 900,
    /// |roll| ≤ 1800).
    CompassOutOfRange,
}

impl core::fmt::Display for SampleError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            SampleError::BadDt => "sample interval not finite, not positive or above 10 s",
            SampleError::BadGyro => "gyro rate not finite or beyond 1000 rad/s",
            SampleError::NonFiniteAccel => "acceleration not finite",
            SampleError::NonFiniteMag => "magnetic field not finite",
            SampleError::CompassOutOfRange => "compass words out of range",
        })
    }
}

#[cfg(feature = "std")]
impl std::error::Error for SampleError {}

impl ImuSample {
    /// A sample with only dt and gyro (and a still, level accelerometer).
    pub fn gyro_only(dt: f32, gyro: [f32; 3]) -> ImuSample {
        ImuSample {
            dt,
            gyro,
            accel: [0.0, 0.0, 9.81],
            compass: None,
            mag: None,
        }
    }

    /// Check dt and gyro, and the compass words if present.
    pub fn check_common(&self) -> Result<(), SampleError> {
        if !(self.dt.is_finite() && self.dt > 0.0 && self.dt <= MAX_DT) {
            return Err(SampleError::BadDt);
        }
        if !self
            .gyro
            .iter()
            .all(|g| g.is_finite() && g.abs() <= MAX_RATE)
        {
            return Err(SampleError::BadGyro);
        }
        if let Some(c) = self.compass {
            let w = c.words;
            if w.heading > 3600 || w.pitch.abs() > 900 || w.roll.abs() > 1800 {
                return Err(SampleError::CompassOutOfRange);
            }
        }
        Ok(())
    }
}

/// Angles as an estimator reports them, with the frame they are in.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FramedAngles {
    /// Heading, pitch, roll, rad.
    pub angles: HeadingPitchRoll,
    /// The compass frame whose virtual board they describe.
    pub frame: CompassFrame,
}

/// An orientation filter for one sensor.
pub trait OrientationEstimator {
    /// Feed one sample. On error the sample is ignored and the state unchanged.
    fn update(&mut self, sample: &ImuSample) -> Result<(), SampleError>;

    /// The board's orientation, board FLU → ENU (scalar-first semantics, as BROAD).
    fn orientation(&self) -> UnitQuaternion<f32>;

    /// Heading, pitch and roll as the filter reports them (the thesis filter: in the frame the
    /// latest compass reading named; others: the level frame).
    fn heading_pitch_roll(&self) -> FramedAngles {
        FramedAngles {
            angles: quaternion_to_hpr(&self.orientation()),
            frame: CompassFrame::Level,
        }
    }

    /// The limb unit vector (board x in ENU, thesis sec. 4.7). In the level frame this is
    /// `(sin h·cos p, cos h·cos p, sin p)` and independent of roll.
    fn limb_vector(&self) -> [f32; 3] {
        let v = self.orientation() * Vector3::x();
        [v.x, v.y, v.z]
    }

    /// Forget all state (as if just constructed with the same configuration).
    fn reset(&mut self);

    /// A short stable name for logs and reports, e.g. `"thesis"`.
    fn name(&self) -> &'static str;
}

/// Lets `Box<dyn OrientationEstimator>` go wherever an estimator is expected (e.g. inside
/// [`crate::emulate::WithCompassEmulation`]).
#[cfg(feature = "std")]
impl<E: OrientationEstimator + ?Sized> OrientationEstimator for std::boxed::Box<E> {
    fn update(&mut self, sample: &ImuSample) -> Result<(), SampleError> {
        (**self).update(sample)
    }
    fn orientation(&self) -> UnitQuaternion<f32> {
        (**self).orientation()
    }
    fn heading_pitch_roll(&self) -> FramedAngles {
        (**self).heading_pitch_roll()
    }
    fn limb_vector(&self) -> [f32; 3] {
        (**self).limb_vector()
    }
    fn reset(&mut self) {
        (**self).reset()
    }
    fn name(&self) -> &'static str {
        (**self).name()
    }
}
