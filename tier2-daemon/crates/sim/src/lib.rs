//! The simulated garment through the pipeline: `tier2 simulate` ([`simulate`]: the firmware
//! on sim-bus boards, the bridge's bytes through the same pipeline as a live port, the truth
//! recorded beside the estimates, the scores) and the thesis' chapter-5 tables
//! ([`reproduce`]).

pub mod reproduce;
pub mod simulate;
