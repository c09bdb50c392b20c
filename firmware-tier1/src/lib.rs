//! Tier-1 sensor-board firmware (thesis sec. 3.1, 4.1, 4.2): drivers and the node loop, generic
//! over `embedded-hal` 1.0 so the same code runs on a real board, in QEMU and against `sim-bus`.
//!
//! The drivers and the `Node` are filled in by issue 4. The ADC trait below is shared now because
//! `sim-bus` implements it for its gyroscope models.
#![cfg_attr(not(feature = "std"), no_std)]

pub mod adc;
