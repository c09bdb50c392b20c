//! The trait every peer of the pipeline's output implements, and the stamped message they
//! share (serialised once by the [`crate::Fanout`]).

use tier2_pipeline::{Event, SinkError};
use tier2_recording::writer::RecordingSummary;

/// A channel of the fan-out: its index in the order channels were added (0, 1, …).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Channel(pub(crate) usize);

impl Channel {
    /// Its index, in the order channels were added.
    pub fn index(self) -> usize {
        self.0
    }
}

/// One recorded message, serialised once, with its times.
#[derive(Debug, Clone, Copy)]
pub struct Stamped<'a> {
    /// Pipeline time, ns (the chunk and rotation clocks of a file run on it).
    pub t_ns: u64,
    /// Log time, Unix ns: when it was written, never before the previous message's.
    pub log_ns: u64,
    /// Publish time, Unix ns: when it was acquired.
    pub publish_ns: u64,
    /// The message's JSON.
    pub json: &'a [u8],
}

/// A peer of the pipeline's output: the MCAP file, the live view, Zenoh, VMC. Each sees every
/// channel and message and, if it wants them, the pipeline's events themselves. Only the
/// recording may fail; network peers drop and count, never return an error.
pub trait Outlet: Send {
    /// A channel was added (before its first message).
    fn advertise(
        &mut self,
        _channel: Channel,
        _topic: &str,
        _schema_name: &'static str,
        _schema: &str,
    ) -> Result<(), SinkError> {
        Ok(())
    }

    /// A message on a channel.
    fn publish(&mut self, _channel: Channel, _message: &Stamped<'_>) -> Result<(), SinkError> {
        Ok(())
    }

    /// A metadata record (files only).
    fn metadata(
        &mut self,
        _name: &str,
        _metadata: &std::collections::BTreeMap<String, String>,
    ) -> Result<(), SinkError> {
        Ok(())
    }

    /// The pipeline's event itself, after its messages (VMC takes the placed body, the file
    /// its idle ticks).
    fn event(&mut self, _event: &Event<'_>) -> Result<(), SinkError> {
        Ok(())
    }

    /// The end: close what is open. The recording returns what it holds.
    fn finish(self: Box<Self>) -> Result<Option<RecordingSummary>, SinkError> {
        Ok(None)
    }
}
