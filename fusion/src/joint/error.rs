//! Why the joint estimator refused a sample or a configuration. Hand-written (no `thiserror`:
//! the crate is `no_std`), like [`crate::SampleError`].

/// Which of the two sensors a sample error concerns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Sensor a, the reference segment (the output is b's frame in a's).
    A,
    /// Sensor b.
    B,
}

/// Why a sample pair was refused. A refused pair leaves the estimator's state unchanged.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointSampleError {
    /// `dt` not finite, not positive or above [`crate::MAX_DT`].
    BadDt,
    /// A gyro component of that sensor is NaN, infinite or beyond ±[`crate::MAX_RATE`].
    BadGyro(Side),
    /// An accelerometer component of that sensor is NaN, infinite or beyond ±10⁴ m/s².
    BadAccel(Side),
}

impl core::fmt::Display for JointSampleError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let side = |s: &Side| match s {
            Side::A => "a",
            Side::B => "b",
        };
        match self {
            JointSampleError::BadDt => {
                f.write_str("sample interval not finite, not positive or above 10 s")
            }
            JointSampleError::BadGyro(s) => write!(
                f,
                "sensor {}: gyro rate not finite or beyond 1000 rad/s",
                side(s)
            ),
            JointSampleError::BadAccel(s) => write!(
                f,
                "sensor {}: acceleration not finite or beyond 10000 m/s²",
                side(s)
            ),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for JointSampleError {}

/// A configuration or lever arm the estimator cannot run with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InvalidJointConfig {
    /// A noise, sigma or time constant that is not finite and > 0 (the field's name).
    NotPositive(&'static str),
    /// A noise that is not finite and ≥ 0 (the field's name).
    Negative(&'static str),
    /// The axis-confidence ratio is not in (0.5, 1).
    AxisConfidence,
    /// A lever-arm component that is not finite or longer than 10 m.
    LeverArm,
}

impl core::fmt::Display for InvalidJointConfig {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            InvalidJointConfig::NotPositive(name) => {
                write!(f, "joint estimator: `{name}` must be finite and > 0")
            }
            InvalidJointConfig::Negative(name) => {
                write!(f, "joint estimator: `{name}` must be finite and >= 0")
            }
            InvalidJointConfig::AxisConfidence => {
                f.write_str("joint estimator: `axis_confidence` must lie in (0.5, 1)")
            }
            InvalidJointConfig::LeverArm => {
                f.write_str("joint estimator: lever arms must be finite and within 10 m")
            }
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for InvalidJointConfig {}
