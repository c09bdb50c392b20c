//! Readers of recordings, the tools around the live daemon: the thesis' calibration fits and
//! the body calibration ([`calibrate`]), export to BVH and CSV ([`export`]), the thesis-style
//! figures ([`plot`]), and progress on the terminal while they read ([`progress`]).

pub mod alignments;
pub mod calibrate;
pub mod export;
pub mod plot;
pub mod progress;
