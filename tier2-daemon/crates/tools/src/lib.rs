//! The offline tools around the live daemon. Readers of recordings: the thesis' calibration
//! fits and the body calibration ([`calibrate`]), export to BVH and CSV ([`export`]), the
//! thesis-style figures ([`plot`]), the boards' alignment over a recording ([`alignments`]).
//! Readers of other logs: any IMU's CSV through a filter ([`fuse`]), two IMUs across a joint
//! ([`joint`]), a capture of bridge bytes as text ([`decode`]). And progress on the terminal
//! while they read ([`progress`]).

pub mod alignments;
pub mod calibrate;
pub mod decode;
pub mod export;
pub mod fuse;
pub mod import;
pub mod joint;
pub mod plot;
pub mod progress;
