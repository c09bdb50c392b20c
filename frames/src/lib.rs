//! The conventions the simulated world (`sim-bus`) and the estimator (`fusion`) must agree on,
//! written once so neither depends on the other: which segment is which, and how the HMC6343
//! turns an accelerometer and a magnetometer reading into heading, pitch and roll words; and the
//! board wiring the world and the firmware share (the gyro's analog lines); and the wearer's
//! proportions from stature (Winter's table). The
//! frames and rotation orders are in `docs/frames.md`.
//!
//! ```
//! use frames::compass::{from_words, tilt_compensate, to_words};
//! use frames::segment::Segment;
//! use protocol::CompassFrame;
//!
//! // Level board, x pointing north: heading 0, pitch 0, roll 0.
//! let dip = 65f32.to_radians();
//! let field = [50.0 * dip.cos(), 0.0, -50.0 * dip.sin()];
//! let hpr = tilt_compensate([0.0, 0.0, 9.81], field, CompassFrame::Level).unwrap();
//! let words = to_words(hpr);
//! assert_eq!((words.heading, words.pitch, words.roll), (0, 0, 0));
//! assert_eq!(from_words(words).heading, 0.0);
//! assert_eq!(Segment::LeftShin.parent(), Some(Segment::LeftThigh));
//! ```
#![no_std]
#![warn(missing_docs)]

pub mod anthropometry;
pub mod board;
pub mod compass;
pub mod segment;
