//! Orientation estimation for the garment's Tier-2 board: the thesis' per-sensor filter
//! (eq. 4.6 gyro mapping, compass overwrite, Kalman smoothing), calibration, the body model and
//! error metrics. Conventions (frames, angles, units): `docs/frames.md`.
//!
//! ```
//! use fusion::{ImuSample, OrientationEstimator, ThesisFilter};
//!
//! // The daemon holds one boxed estimator per sensor and feeds it calibrated samples.
//! let mut est: Box<dyn OrientationEstimator> = Box::new(ThesisFilter::default());
//! est.update(&ImuSample::gyro_only(1.0 / 30.0, [0.0, 0.0, 0.1])).unwrap();
//! let q = est.orientation(); // board FLU → ENU; heading 0 = board x towards magnetic north
//! let north = q * nalgebra::Vector3::y();
//! assert!(est.limb_vector()[1] > 0.99 && north.x < -0.99);
//! ```
//!
//! # Module map
//! - [`estimator`]: [`ImuSample`], [`OrientationEstimator`] — what the daemon drives.
//! - [`thesis`]: [`ThesisFilter`], the thesis' algorithm (ch. 4).
//! - [`quaternion`]: [`QuaternionFilter`], a quaternion filter with accelerometer inclination,
//!   magnetic-disturbance rejection and gyro bias estimation.
//! - [`kinematics`]: eq. 4.6 and the exact ZYX Euler rates.
//! - [`joint`]: the relative orientation of two IMUs across a joint, magnetometer-free.
//! - [`kalman`]: the (corrected) Kalman filter of sec. 2.2/4.6.
//! - [`compass`]: the HMC6343's tilt compensation, frame maps, compass words.
//! - [`emulate`]: an emulated HMC6343 from accel + mag, for sources without the part (BROAD).
//! - [`angles`]: heading/pitch/roll ↔ quaternions, frame conversion, the limb vector.
//! - [`calibration`]: accelerometer 6/9-parameter fits, gyro zero rates, z combination and
//!   sensitivities from turns between still poses, compass misalignment, per-sensor calibration files (`std`).
//! - [`body`]: the nine-segment stick figure of sec. 4.8.
//! - [`metrics`]: the thesis' error angle; BROAD's total/heading/inclination errors.
//!
//! # Precision
//! The filter state and every per-sample computation are `f32`: the inputs are quantised to
//! 0.1° (compass words) and 10-bit counts (gyros, ≈1 °/s per LSB), so f32's 2⁻²⁴ relative
//! precision (≈2·10⁻⁵° on a 360° heading) is five orders of magnitude below the input
//! resolution, and the Cortex-M4F has a single-precision FPU only. Calibration fits use `f64`:
//! their normal equations JᵀJ square the condition number of the Jacobian (counts of order 256
//! next to offsets of order 1), which f32 would resolve to only a few digits.
#![cfg_attr(not(feature = "std"), no_std)]

#[cfg(feature = "alloc")]
extern crate alloc;

pub mod angles;
pub mod body;
pub mod calibration;
pub mod emulate;
pub mod estimator;
pub mod joint;
pub mod kalman;
pub mod kinematics;
pub mod metrics;
pub mod quaternion;
pub mod thesis;

pub use emulate::{CompassEmulator, CompassEmulatorConfig, WithCompassEmulation};
pub use estimator::{
    CompassReading, FramedAngles, ImuSample, OrientationEstimator, SampleError, MAX_DT, MAX_RATE,
};
pub use frames::compass;
pub use frames::compass::HeadingPitchRoll;
pub use kalman::KalmanConfig;
pub use kinematics::GyroMapping;
pub use quaternion::{InvalidQuaternionConfig, QuaternionConfig, QuaternionFilter};
pub use thesis::{InvalidConfig, ThesisConfig, ThesisFilter};
