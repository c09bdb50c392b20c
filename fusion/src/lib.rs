//! Orientation estimation for the garment's Tier-2 board: the thesis' filter, calibration, the
//! body model and error metrics. Filled in by issue 5; nothing here works yet.
#![cfg_attr(not(feature = "std"), no_std)]
