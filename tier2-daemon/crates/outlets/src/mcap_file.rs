//! The MCAP recording as a peer of the fan-out: every channel and message into a
//! [`Recorder`] (chunked, rotated, finished before the disk is full).

use tier2_pipeline::{Event, SinkError};
use tier2_recording::writer::{self, Recorder, RecordingSummary};

use crate::outlet::{Channel, Outlet, Stamped};

/// The recording outlet.
pub struct McapFile {
    recorder: Recorder,
    /// The recorder's channel of each fan-out channel.
    channels: Vec<Option<writer::Channel>>,
}

impl McapFile {
    /// Record into `recorder`.
    pub fn new(recorder: Recorder) -> McapFile {
        McapFile {
            recorder,
            channels: Vec::new(),
        }
    }
}

impl Outlet for McapFile {
    fn advertise(
        &mut self,
        channel: Channel,
        topic: &str,
        schema_name: &'static str,
        _schema: &str,
    ) -> Result<(), SinkError> {
        let c = self
            .recorder
            .channel(topic, schema_name)
            .map_err(SinkError::new)?;
        let i = channel.index();
        if self.channels.len() <= i {
            self.channels.resize(i + 1, None);
        }
        self.channels[i] = Some(c);
        Ok(())
    }

    fn publish(&mut self, channel: Channel, m: &Stamped<'_>) -> Result<(), SinkError> {
        let Some(Some(c)) = self.channels.get(channel.index()) else {
            return Ok(());
        };
        self.recorder
            .write_stamped(*c, m.t_ns, (m.log_ns, m.publish_ns), m.json)
            .map_err(SinkError::new)
    }

    fn metadata(
        &mut self,
        name: &str,
        metadata: &std::collections::BTreeMap<String, String>,
    ) -> Result<(), SinkError> {
        self.recorder
            .metadata(name, metadata.clone())
            .map_err(SinkError::new)
    }

    fn event(&mut self, event: &Event<'_>) -> Result<(), SinkError> {
        if let Event::Idle { t_ns } = event {
            self.recorder.maybe_flush(*t_ns).map_err(SinkError::new)?;
        }
        Ok(())
    }

    fn finish(self: Box<Self>) -> Result<Option<RecordingSummary>, SinkError> {
        self.recorder.finish().map(Some).map_err(SinkError::new)
    }
}
