//! What leaves the pipeline: typed events, in the order they happen, handed to a [`Sink`]
//! the caller passes in. The pipeline knows no file format or network; the outlets crate
//! turns events into recorded messages and sends them on.

use protocol::Packet;

use crate::diagnostics::Diagnostics;
use crate::figure::PlacedBody;
use crate::npose::Alignment;
use crate::tracker::Estimate;

/// One thing the pipeline produced, at pipeline time (ns from its zero).
#[derive(Debug, Clone, Copy)]
pub enum Event<'a> {
    /// Bytes exactly as a source's read returned them (`[recording] raw`).
    Raw {
        /// When they arrived.
        t_ns: u64,
        /// Which source.
        source: usize,
        /// The bytes.
        bytes: &'a [u8],
    },
    /// A decoded packet (`[recording] packets`).
    Packet {
        /// When its frame arrived.
        t_ns: u64,
        /// The packet, raw counts.
        packet: &'a Packet,
    },
    /// One sensor's orientation estimate.
    Estimate {
        /// The estimate.
        estimate: &'a Estimate,
        /// The filter that made it.
        filter: &'static str,
    },
    /// The boards' alignment to their segments: at the first body frame, at each re-take,
    /// and again every [`crate::CALIBRATION_REPEAT_NS`] for viewers that join late.
    Alignment(&'a Alignment),
    /// The placed body, once per garment tick.
    Body(&'a PlacedBody),
    /// Counters, once a second of pipeline time and at the end.
    Diagnostics(&'a Diagnostics),
    /// Nothing arrived for a while (a quiet port): a chance to close what is due.
    Idle {
        /// The latest pipeline time seen.
        t_ns: u64,
    },
}

/// Why a sink refused an event: the recording failed (a full disk, a removed device). Peers
/// that only count their losses never return one.
#[derive(Debug)]
pub struct SinkError(Box<dyn std::error::Error + Send + Sync + 'static>);

impl SinkError {
    /// Wrap a sink's own error.
    pub fn new(e: impl std::error::Error + Send + Sync + 'static) -> SinkError {
        SinkError(Box::new(e))
    }

    /// The sink's error, to look at its type.
    pub fn inner(&self) -> &(dyn std::error::Error + Send + Sync + 'static) {
        &*self.0
    }
}

impl std::fmt::Display for SinkError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

impl std::error::Error for SinkError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.0.source()
    }
}

/// Where the pipeline's events go.
pub trait Sink {
    /// Take one event.
    fn emit(&mut self, event: Event<'_>) -> Result<(), SinkError>;
}

/// Events dropped (a pipeline run only for its estimates).
impl Sink for () {
    fn emit(&mut self, _: Event<'_>) -> Result<(), SinkError> {
        Ok(())
    }
}

/// A sink that keeps the estimates and passes every event on to `inner`.
pub struct CollectEstimates<'s> {
    /// The estimates seen since the caller last cleared them.
    pub estimates: Vec<Estimate>,
    /// Where every event goes on to.
    pub inner: &'s mut dyn Sink,
}

impl Sink for CollectEstimates<'_> {
    fn emit(&mut self, event: Event<'_>) -> Result<(), SinkError> {
        if let Event::Estimate { estimate, .. } = event {
            self.estimates.push(*estimate);
        }
        self.inner.emit(event)
    }
}

/// A sink that hands each estimate to a function and drops the rest (a pipeline run for its
/// estimates alone: the reproductions, the body scores).
pub struct OnEstimate<F>(pub F);

impl<F: FnMut(&Estimate)> Sink for OnEstimate<F> {
    fn emit(&mut self, event: Event<'_>) -> Result<(), SinkError> {
        if let Event::Estimate { estimate, .. } = event {
            (self.0)(estimate);
        }
        Ok(())
    }
}
