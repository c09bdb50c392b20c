//! Orientation estimation for the garment's Tier-2 board: the thesis' filter, calibration, the
//! body model and error metrics (issue 5 fills in most of it).
#![cfg_attr(not(feature = "std"), no_std)]

pub mod compass;
