//! The relative orientation of two IMUs across a joint (issue 17), from gyros and
//! accelerometers only: a magnetometer-free way to keep adjacent segments' headings together.
//!
//! ```
//! use fusion::joint::{JointConfig, JointDof, JointEstimator, LeverArms, SensorSample};
//!
//! let levers = LeverArms { a: [-0.12, 0.0, 0.02], b: [0.15, 0.0, 0.02] };
//! let mut est = JointEstimator::new(JointConfig::DEFAULT, JointDof::Hinge, Some(levers)).unwrap();
//! let still = SensorSample { gyro: [0.0; 3], accel: [0.0, 0.0, 9.81] };
//! for _ in 0..100 {
//!     est.update(0.02, &still, &still).unwrap();
//! }
//! assert!(est.relative_orientation().angle() < 1e-3); // b's frame in a's: still aligned
//! ```
//!
//! # Design (published ideas, our own code)
//! - One error-state Kalman filter ([`filter`]) on the *relative* orientation (3 states), the
//!   two lever arms (6 states, frozen when given), both gyro biases (6) and, for uncalibrated
//!   accelerometers, both accelerometer offsets (6). Prediction from
//!   both gyros (the rate of sample k over the step k−1 → k).
//! - Joint-centre measurement ([`centre`]): both accelerometers, moved to the joint centre
//!   through their lever arms, see the same specific force (Weygers & Kok 2020, MEKF-acc). It
//!   fixes the relative orientation about every axis but the current acceleration's, so the
//!   relative heading stays observable as long as the segments tilt; it is linear in the lever
//!   arms, which makes them observable when the joint turns (Seel et al. 2012's idea of
//!   identifying the joint position from the same equality).
//! - Joint-axis measurements ([`hinge`], [`universal`]): a hinge's relative rate stays on one
//!   axis, a universal joint's in the plane of its two axes; the axes are learned online. These
//!   fix the relative heading also when the joint centre's acceleration says little.
//! - The filter runs one sample behind the newest, so the angular acceleration in the lever
//!   terms is a central difference; the output is then predicted to the newest sample.

pub mod centre;
pub mod config;
pub mod error;
pub mod estimator;
pub mod exp_map;
pub mod filter;
pub mod hinge;
pub mod universal;

pub use config::{JointConfig, JointDof};
pub use error::{InvalidJointConfig, JointSampleError, Side};
pub use estimator::{JointEstimator, LeverArms, SensorSample};
