//! The Tier-2 pipeline (thesis sec. 3.2, 4.2–4.8): bridge bytes → packets → calibrated samples
//! → per-sensor orientations → the placed body, as typed [`Event`]s for a [`Sink`]. It knows
//! no file format, network or command line: the recording and the outlets sit above it.
//!
//! In the order of the flow:
//! - [`config`] — the suit (`suit.toml`): placements, proportions, filter, calibration;
//! - [`source`] — byte sources (serial ports) and the chunks they give;
//! - [`tracker`] — one sensor's samples into its filter, its health;
//! - [`headings`] — limb headings carried through the joints (`[body] heading`);
//! - [`figure`] — the placed body, built in one place;
//! - [`npose`] — the boards' alignment and its re-take;
//! - [`control`] — requests from outside (the N-pose re-take), one queue for every source;
//! - [`diagnostics`] — counters;
//! - [`pipeline`] — the whole of it, chunk by chunk;
//! - [`sink`] — what leaves it.

pub mod config;
pub mod control;
pub mod diagnostics;
pub mod figure;
pub mod headings;
pub mod npose;
pub mod pipeline;
pub mod sink;
pub mod source;
pub mod tracker;

pub use diagnostics::{Diagnostics, PipelineCounters, SensorDiagnostics};
pub use npose::{Alignment, BoardAlignment, NPOSE_HISTORY_NS, NPOSE_SHAPE_DEG, NPOSE_STILL_DEG};
pub use pipeline::{Pipeline, CALIBRATION_REPEAT_NS};
pub use sink::{CollectEstimates, Event, OnEstimate, Sink, SinkError};
