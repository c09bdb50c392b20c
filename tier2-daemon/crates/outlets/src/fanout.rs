//! The one fan-out of the pipeline's output: each event becomes its recorded messages (the
//! types of `tier2_recording::messages`), each message is stamped with Unix times and
//! serialised once, and every [`Outlet`] — the MCAP file, the live view, Zenoh, VMC — gets the
//! same bytes. A live view or a Zenoh publisher needs no file: they are peers of it.
//!
//! Time: the pipeline counts nanoseconds from its own zero; the fan-out anchors that zero to
//! Unix time (`clock_zero_ns`, the recording's start), so publish time is the sample's
//! acquisition time and log time is when it was written, never before the previous message's.

use std::collections::HashMap;

use serde::Serialize;
use tier2_pipeline::figure::{foot_name, BodyFrame};
use tier2_pipeline::{Event, Sink, SinkError};
use tier2_recording::messages::{
    base64, BodyCalibrationMsg, DiagnosticsMsg, JointAnglesMsg, OrientationMsg, PacketMsg,
    RawChunkMsg, Time,
};
use tier2_recording::scene::foxglove_body;
use tier2_recording::writer::{Recorder, RecordingSummary};
use tier2_recording::{schemas, topics};

use crate::mcap_file::McapFile;
use crate::outlet::{Channel, Outlet, Stamped};

/// The colour of the estimated figure (RGBA).
pub const BODY_COLOR: [f32; 4] = [0.1, 0.6, 1.0, 1.0];

/// Why a message could not be serialised (a bug, never the data's fault).
#[derive(Debug, thiserror::Error)]
#[error("cannot serialise a message for {topic}: {source}")]
pub struct SerialiseError {
    topic: String,
    source: serde_json::Error,
}

/// The fan-out.
pub struct Fanout {
    clock_zero_ns: u64,
    last_log_ns: u64,
    channels: Vec<(String, &'static str)>,
    by_topic: HashMap<String, Channel>,
    /// Per sensor id: its packet and orientation channels, once added.
    sensor_channels: [(Option<Channel>, Option<Channel>); protocol::MAX_SENSORS],
    scratch: Vec<u8>,
    outlets: Vec<Box<dyn Outlet>>,
    /// The recording's first file, when it records.
    recording: Option<std::path::PathBuf>,
}

impl Fanout {
    /// A fan-out with no peers yet whose pipeline time 0 is Unix time `clock_zero_ns`.
    pub fn new(clock_zero_ns: u64) -> Fanout {
        Fanout {
            clock_zero_ns,
            last_log_ns: 0,
            channels: Vec::new(),
            by_topic: HashMap::new(),
            sensor_channels: [(None, None); protocol::MAX_SENSORS],
            scratch: Vec::with_capacity(4096),
            outlets: Vec::new(),
            recording: None,
        }
    }

    /// A fan-out recording into `recorder` (its clock: the recording's start).
    pub fn recording(recorder: Recorder) -> Fanout {
        let mut f = Fanout::new(recorder.clock_zero_ns());
        f.recording = Some(recorder.path().to_path_buf());
        f.add(Box::new(McapFile::new(recorder)));
        f
    }

    /// The recording's first file, if it records.
    pub fn recording_path(&self) -> Option<&std::path::Path> {
        self.recording.as_deref()
    }

    /// Add a peer; the channels added so far are advertised to it now.
    pub fn add(&mut self, mut outlet: Box<dyn Outlet>) {
        for (i, (topic, schema)) in self.channels.iter().enumerate() {
            let text = schemas::schema(schema).unwrap_or_default();
            // Only the recording fails, and it is added first.
            let _ = outlet.advertise(Channel(i), topic, schema, &text);
        }
        self.outlets.push(outlet);
    }

    /// Unix time of the pipeline's zero, ns.
    pub fn clock_zero_ns(&self) -> u64 {
        self.clock_zero_ns
    }

    /// The recorded time of pipeline time `t_ns`.
    pub fn time(&self, t_ns: u64) -> Time {
        Time::from_ns(self.clock_zero_ns.saturating_add(t_ns))
    }

    /// The channel for `topic`, added (and advertised to every peer) on first use.
    pub fn channel(&mut self, topic: &str, schema: &'static str) -> Result<Channel, SinkError> {
        if let Some(&c) = self.by_topic.get(topic) {
            return Ok(c);
        }
        let c = Channel(self.channels.len());
        self.channels.push((topic.to_string(), schema));
        self.by_topic.insert(topic.to_string(), c);
        let text = schemas::schema(schema).unwrap_or_default();
        for o in &mut self.outlets {
            o.advertise(c, topic, schema, &text)?;
        }
        Ok(c)
    }

    /// Serialise `msg` once onto `channel`, acquired at pipeline time `t_ns`, for every peer.
    pub fn write_to<T: Serialize>(
        &mut self,
        channel: Channel,
        t_ns: u64,
        msg: &T,
    ) -> Result<(), SinkError> {
        self.scratch.clear();
        serde_json::to_writer(&mut self.scratch, msg).map_err(|source| {
            SinkError::new(SerialiseError {
                topic: self.channels[channel.0].0.clone(),
                source,
            })
        })?;
        self.send_scratch(channel, t_ns)
    }

    /// A message that is JSON already (a studio's copy of a suit's sample), as it is.
    pub fn write_json(
        &mut self,
        channel: Channel,
        t_ns: u64,
        json: &[u8],
    ) -> Result<(), SinkError> {
        self.scratch.clear();
        self.scratch.extend_from_slice(json);
        self.send_scratch(channel, t_ns)
    }

    /// A metadata record (e.g. a studio's copy of a suit's configuration), for the peers that
    /// keep files.
    pub fn metadata(
        &mut self,
        name: &str,
        metadata: &std::collections::BTreeMap<String, String>,
    ) -> Result<(), SinkError> {
        for o in &mut self.outlets {
            o.metadata(name, metadata)?;
        }
        Ok(())
    }

    fn send_scratch(&mut self, channel: Channel, t_ns: u64) -> Result<(), SinkError> {
        let publish_ns = self.clock_zero_ns.saturating_add(t_ns);
        let log_ns = publish_ns.max(self.last_log_ns);
        self.last_log_ns = log_ns;
        let m = Stamped {
            t_ns,
            log_ns,
            publish_ns,
            json: &self.scratch,
        };
        for o in &mut self.outlets {
            o.publish(channel, &m)?;
        }
        Ok(())
    }

    /// Serialise `msg` onto `topic` (see [`Fanout::write_to`]).
    pub fn write<T: Serialize>(
        &mut self,
        topic: &str,
        schema: &'static str,
        t_ns: u64,
        msg: &T,
    ) -> Result<(), SinkError> {
        let c = self.channel(topic, schema)?;
        self.write_to(c, t_ns, msg)
    }

    /// A stick figure as a scene and a transform tree on `topics` (scene, tf), its frames
    /// named with `prefix` (the truth's `truth/`).
    pub fn figure(
        &mut self,
        t_ns: u64,
        frame: &BodyFrame,
        (scene_topic, tf_topic): (&str, &str),
        prefix: &str,
        color: [f32; 4],
    ) -> Result<(), SinkError> {
        let (scene, tf) = foxglove_body(self.time(t_ns), frame, prefix, color);
        self.write(scene_topic, schemas::SCENE_UPDATE, t_ns, &scene)?;
        self.write(tf_topic, schemas::FRAME_TRANSFORMS, t_ns, &tf)
    }

    fn sensor_channel(&mut self, sensor: u8, orientation: bool) -> Result<Channel, SinkError> {
        let slot = &self.sensor_channels[usize::from(sensor)];
        if let Some(c) = if orientation { slot.1 } else { slot.0 } {
            return Ok(c);
        }
        let c = if orientation {
            self.channel(&topics::orientation(sensor), schemas::ORIENTATION)?
        } else {
            self.channel(&topics::packet(sensor), schemas::PACKET)?
        };
        let slot = &mut self.sensor_channels[usize::from(sensor)];
        if orientation {
            slot.1 = Some(c);
        } else {
            slot.0 = Some(c);
        }
        Ok(c)
    }

    /// The recorded messages of one event.
    fn messages(&mut self, event: &Event<'_>) -> Result<(), SinkError> {
        match *event {
            Event::Raw {
                t_ns,
                source,
                bytes,
            } => {
                let msg = RawChunkMsg {
                    timestamp: self.time(t_ns),
                    source,
                    data: base64(bytes),
                };
                self.write(topics::RAW, schemas::RAW_CHUNK, t_ns, &msg)
            }
            Event::Packet { t_ns, packet } => {
                let mut msg = PacketMsg::new(t_ns, packet);
                msg.timestamp = self.time(t_ns);
                let c = self.sensor_channel(packet.header().sensor.get(), false)?;
                self.write_to(c, t_ns, &msg)
            }
            Event::Estimate { estimate, filter } => {
                let msg = OrientationMsg::of(estimate, filter, self.time(estimate.t_ns));
                let c = self.sensor_channel(estimate.sensor.get(), true)?;
                self.write_to(c, estimate.t_ns, &msg)
            }
            Event::Alignment(a) => {
                let msg = BodyCalibrationMsg::of(a, |t| self.time(t));
                self.write(
                    topics::BODY_CALIBRATION,
                    schemas::BODY_CALIBRATION,
                    a.t_ns,
                    &msg,
                )
            }
            Event::Body(b) => {
                let t = b.t_ns;
                self.figure(
                    t,
                    &b.frame,
                    (topics::BODY_SCENE, topics::BODY_TF),
                    "",
                    BODY_COLOR,
                )?;
                if let (Some(a), Some(root)) = (b.placed.angles, b.placed.root) {
                    let p = root.pelvis;
                    let msg = JointAnglesMsg::new(
                        self.time(t),
                        &a,
                        [p.x, p.y, p.z],
                        foot_name(root.stance),
                    );
                    self.write(topics::JOINT_ANGLES, schemas::JOINT_ANGLES, t, &msg)?;
                }
                Ok(())
            }
            Event::Diagnostics(d) => {
                let msg = DiagnosticsMsg {
                    timestamp: self.time(d.t_ns),
                    counters: std::borrow::Cow::Borrowed(d),
                };
                self.write(topics::DIAGNOSTICS, schemas::DIAGNOSTICS, d.t_ns, &msg)
            }
            Event::Idle { .. } => Ok(()),
        }
    }

    /// Close every peer; the recording's summary, if one of them is a recording.
    pub fn finish(self) -> Result<Option<RecordingSummary>, SinkError> {
        let mut summary = None;
        for o in self.outlets {
            if let Some(s) = o.finish()? {
                summary = Some(s);
            }
        }
        Ok(summary)
    }
}

impl Sink for Fanout {
    fn emit(&mut self, event: Event<'_>) -> Result<(), SinkError> {
        self.messages(&event)?;
        for o in &mut self.outlets {
            o.event(&event)?;
        }
        Ok(())
    }
}
