//! The daemon's core: chunks from any source → one decoder per source → per-sensor trackers →
//! body → recording. It takes its input as values and its recording as an argument, so the
//! same code serves `run`, `replay`, `simulate` and the tests.

use std::collections::VecDeque;

use fusion::body::{Body, Segment};
use nalgebra::{UnitQuaternion, Vector3};
use protocol::{Decoder, DecoderStats, Packet, MAX_SENSORS};
use serde::Serialize;

use fusion::calibration::SensorCalibration;

use crate::config::{segment_name, SensorPlacement, SuitConfig};
use crate::figure::{foot_name, Figure};
use crate::messages::{
    frame_name, BodyCalibrationMsg, JointAnglesMsg, OrientationMsg, Quat, SegmentAlignmentMsg,
    Time, Vec3,
};
use crate::network::vmc::{VmcSink, VmcStats};
use crate::record::{topics, BodyFrame, Channel, Recorder, SegmentPose};
use crate::schemas;
use crate::source::Chunk;
use crate::tracker::{Estimate, Tracker};

/// The pipeline's only failures are the recording's: frames that do not decode are counted
/// and skipped, never raised.
type Result<T> = std::result::Result<T, crate::record::RecordError>;

/// Counters of the pipeline itself.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, schemars::JsonSchema)]
pub struct PipelineCounters {
    /// Chunks taken.
    pub chunks: u64,
    /// Packets decoded, all sources.
    pub packets: u64,
    /// Packets from sensor ids the configuration does not place.
    pub unplaced_packets: u64,
    /// Estimates produced.
    pub estimates: u64,
    /// Stick-figure frames produced.
    pub body_frames: u64,
    /// Decode errors, all sources.
    pub decode_errors: u64,
}

/// The pipeline.
pub struct Pipeline {
    config: SuitConfig,
    decoders: Vec<Decoder>,
    trackers: Vec<Option<Tracker>>,
    body: Body,
    segments: [Option<UnitQuaternion<f32>>; 9],
    recorder: Option<Recorder>,
    /// Per sensor id: its packet and orientation channels, once added.
    channels: [(Option<Channel>, Option<Channel>); MAX_SENSORS],
    /// Packets of the chunk being processed (kept to reuse its allocation).
    batch: Vec<Packet>,
    counters: PipelineCounters,
    last_t_ns: u64,
    last_diagnostics_ns: u64,
    /// Dropped-by-source bytes, refreshed by the caller (live sources only).
    pub source_bytes_dropped: u64,
    /// VMC out, if asked for.
    vmc: Option<VmcSink>,
    /// Joint angles and the pelvis over the floor.
    figure: Figure,
    /// Each segment's recent board orientations (for re-taking the N-pose).
    history: [VecDeque<(u64, UnitQuaternion<f32>)>; 9],
    /// Where the current alignment came from, its stages, when it took effect (`None`: at
    /// the first body frame) and when it was last recorded.
    alignment: (String, String, Option<u64>, Option<u64>),
    /// The figure's headings through the joints (`[body] heading`), unless each compass.
    headings: Option<crate::headings::LiveHeadings>,
}

/// The alignment in force is recorded again this often, ns, for viewers that join late.
pub const CALIBRATION_REPEAT_NS: u64 = 2_000_000_000;

/// Board orientations kept per segment for an N-pose re-take, ns.
pub const NPOSE_HISTORY_NS: u64 = 2_000_000_000;
/// A re-taken N-pose needs every board within this angle of its middle orientation over
/// [`NPOSE_HISTORY_NS`], degrees (a still board moved by up to 3.2° in the quaternion filter's first
/// seconds, `tests/npose_retake.rs`; walking moves them by tens).
pub const NPOSE_STILL_DEG: f32 = 5.0;

/// Recorded time between diagnostics messages.
const DIAGNOSTICS_INTERVAL_NS: u64 = 1_000_000_000;

impl Pipeline {
    /// A pipeline for `sources` byte streams, recording into `recorder` if given.
    pub fn new(config: SuitConfig, sources: usize, recorder: Option<Recorder>) -> Pipeline {
        let filter = config.filter;
        Pipeline::with_estimators(config, sources, recorder, &mut |_, c| filter.build_for(c))
    }

    /// As [`Pipeline::new`], each sensor's estimator made by `make` (`tier2 replay --offline`
    /// replays smoothed orientations through it).
    pub fn with_estimators(
        config: SuitConfig,
        sources: usize,
        recorder: Option<Recorder>,
        make: &mut dyn FnMut(
            &SensorPlacement,
            &SensorCalibration,
        ) -> Box<dyn fusion::OrientationEstimator + Send>,
    ) -> Pipeline {
        let mut trackers: Vec<Option<Tracker>> = (0..MAX_SENSORS).map(|_| None).collect();
        for placement in &config.sensors {
            let calibration = config.calibration.get_or_datasheet(placement.id);
            trackers[placement.id.index()] = Some(Tracker::new(
                *placement,
                calibration,
                make(placement, &calibration),
                config.sample_rate_hz,
            ));
        }
        let stage = if config.body_aligned() {
            config
                .calibration
                .segment
                .first()
                .map_or_else(String::new, |a| a.stage.clone())
        } else {
            "mountings as configured".to_string()
        };
        Pipeline {
            headings: crate::headings::LiveHeadings::new(&config),
            body: Body::new(config.body),
            figure: Figure::new(config.body),
            history: Default::default(),
            alignment: ("configuration".into(), stage, None, None),
            config,
            decoders: (0..sources.max(1)).map(|_| Decoder::new()).collect(),
            trackers,
            segments: [None; 9],
            recorder,
            channels: [(None, None); MAX_SENSORS],
            batch: Vec::with_capacity(64),
            counters: PipelineCounters::default(),
            last_t_ns: 0,
            last_diagnostics_ns: 0,
            source_bytes_dropped: 0,
            vmc: None,
        }
    }

    /// Send every body frame to this VMC sink too.
    pub fn set_vmc(&mut self, sink: VmcSink) {
        self.vmc = Some(sink);
    }

    /// What the VMC sink did, if there is one.
    pub fn vmc_stats(&self) -> Option<VmcStats> {
        self.vmc.as_ref().map(VmcSink::stats)
    }

    /// The configuration it runs.
    pub fn config(&self) -> &SuitConfig {
        &self.config
    }

    /// Its counters.
    pub fn counters(&self) -> &PipelineCounters {
        &self.counters
    }

    /// Decoder counters of one source.
    pub fn decoder_stats(&self, source: usize) -> Option<&DecoderStats> {
        self.decoders.get(source).map(|d| d.stats())
    }

    /// The trackers of the configured sensors.
    pub fn trackers(&self) -> impl Iterator<Item = &Tracker> {
        self.trackers.iter().flatten()
    }

    /// The recorder, to add channels of its own (simulation truth).
    pub fn recorder_mut(&mut self) -> Option<&mut Recorder> {
        self.recorder.as_mut()
    }

    /// Feed one chunk; `on_estimate` sees every estimate it produces, in order.
    pub fn feed(&mut self, chunk: &Chunk, on_estimate: &mut dyn FnMut(&Estimate)) -> Result<()> {
        self.counters.chunks += 1;
        let t = chunk.t_host_ns;
        self.last_t_ns = self.last_t_ns.max(t);
        if self.config.recording.raw {
            if let Some(r) = self.recorder.as_mut() {
                r.raw(t, chunk.source, &chunk.bytes)?;
            }
        }
        let source = chunk.source.min(self.decoders.len() - 1);
        // Collect first: the decoder borrows itself while yielding.
        let mut packets = std::mem::take(&mut self.batch);
        packets.clear();
        for item in self.decoders[source].feed(&chunk.bytes) {
            match item {
                Ok(p) => packets.push(p),
                Err(e) => {
                    self.counters.decode_errors += 1;
                    tracing::debug!(source, error = %e, "frame rejected");
                }
            }
        }
        let result = packets
            .iter()
            .try_for_each(|packet| self.on_packet(t, packet, on_estimate));
        self.batch = packets;
        result?;
        self.maybe_diagnostics(t)?;
        Ok(())
    }

    fn on_packet(
        &mut self,
        t: u64,
        packet: &Packet,
        on_estimate: &mut dyn FnMut(&Estimate),
    ) -> Result<()> {
        self.counters.packets += 1;
        let id = packet.header().sensor;
        if self.config.recording.packets {
            if let Some(r) = self.recorder.as_mut() {
                let slot = &mut self.channels[id.index()].0;
                let channel = match *slot {
                    Some(c) => c,
                    None => *slot.insert(r.channel(&topics::packet(id.get()), schemas::PACKET)?),
                };
                r.packet(channel, t, packet)?;
            }
        }
        let Some(tracker) = self.trackers[id.index()].as_mut() else {
            self.counters.unplaced_packets += 1;
            return Ok(());
        };
        let Some(est) = tracker.on_packet(t, packet) else {
            return Ok(());
        };
        let filter = tracker.filter_name();
        self.counters.estimates += 1;
        on_estimate(&est);
        if let Some(r) = self.recorder.as_mut() {
            let a = est.angles.angles;
            let msg = OrientationMsg {
                timestamp: Time::from_ns(est.t_ns),
                sensor: id.get(),
                segment: segment_name(est.segment),
                filter,
                orientation: Quat::from(est.board),
                heading_deg: a.heading.to_degrees(),
                pitch_deg: a.pitch.to_degrees(),
                roll_deg: a.roll.to_degrees(),
                frame: frame_name(est.angles.frame),
                limb: Vec3::from(est.limb),
            };
            let slot = &mut self.channels[id.index()].1;
            let channel = match *slot {
                Some(c) => c,
                None => {
                    *slot.insert(r.channel(&topics::orientation(id.get()), schemas::ORIENTATION)?)
                }
            };
            r.orientation(channel, &msg)?;
        }
        self.segments[est.segment.index()] = Some(est.segment_orientation);
        if let Some(h) = self.headings.as_mut() {
            h.on_estimate(&est);
        }
        let h = &mut self.history[est.segment.index()];
        h.push_back((est.t_ns, est.board));
        while h
            .front()
            .is_some_and(|f| est.t_ns.saturating_sub(f.0) > NPOSE_HISTORY_NS)
        {
            h.pop_front();
        }
        // One figure per garment tick: when the torso (or, without one, the first placed
        // sensor) reports.
        let driver = self
            .config
            .sensors
            .iter()
            .find(|s| s.segment == Segment::Torso)
            .or(self.config.sensors.first())
            .map(|s| s.id);
        if driver == Some(id) {
            let segments = self
                .headings
                .as_ref()
                .and_then(|h| h.segments(est.t_ns))
                .unwrap_or(self.segments);
            let placed = self.figure.update(est.t_ns, &segments);
            let frame = body_frame_at(&self.body, &segments, placed.torso_center);
            self.counters.body_frames += 1;
            let due = self
                .alignment
                .3
                .is_none_or(|last| est.t_ns.saturating_sub(last) >= CALIBRATION_REPEAT_NS);
            if due {
                self.alignment.2.get_or_insert(est.t_ns);
                self.alignment.3 = Some(est.t_ns);
                let msg = self.calibration_msg(est.t_ns, &[None; 9]);
                if let Some(r) = self.recorder.as_mut() {
                    r.body_calibration(est.t_ns, msg)?;
                }
            }
            if let Some(v) = self.vmc.as_mut() {
                v.send(est.t_ns as f64 * 1e-9, &segments, &self.body.dims);
            }
            if let Some(r) = self.recorder.as_mut() {
                r.body(
                    est.t_ns,
                    &frame,
                    topics::BODY_SCENE,
                    topics::BODY_TF,
                    "",
                    [0.1, 0.6, 1.0, 1.0],
                )?;
                if let (Some(a), Some(root)) = (placed.angles, placed.root) {
                    let p = root.pelvis;
                    let msg = JointAnglesMsg::new(
                        Time::from_ns(est.t_ns),
                        &a,
                        [p.x, p.y, p.z],
                        foot_name(root.stance),
                    );
                    r.joint_angles(topics::JOINT_ANGLES, est.t_ns, msg)?;
                }
            }
        }
        Ok(())
    }

    /// The alignment in use as a message; `before` (by segment) gives each board's change.
    fn calibration_msg(
        &self,
        t_ns: u64,
        before: &[Option<UnitQuaternion<f32>>; 9],
    ) -> BodyCalibrationMsg {
        BodyCalibrationMsg {
            timestamp: Time::from_ns(t_ns),
            taken_at: Time::from_ns(self.alignment.2.unwrap_or(t_ns)),
            source: self.alignment.0.clone(),
            stage: self.alignment.1.clone(),
            sensors: self
                .trackers()
                .map(|t| {
                    let p = t.placement();
                    let q = p.board_to_segment;
                    SegmentAlignmentMsg {
                        sensor: p.id.get(),
                        segment: segment_name(p.segment),
                        board_to_segment: Quat::from(q),
                        change_deg: before[p.segment.index()]
                            .map_or(0.0, |b| b.angle_to(&q).to_degrees()),
                    }
                })
                .collect(),
        }
    }

    /// Re-take the N-pose now from the last [`NPOSE_HISTORY_NS`] of estimates (the wearer
    /// standing straight, arms hanging, still): every board's alignment to its segment is
    /// found again (`fusion::body::alignment::npose`, headings from the torso's facing) and
    /// used from the next estimate on; the recording gets a `/body/calibration` message.
    /// `source` names who asked (`stdin`, `SIGUSR1`). Refused, with the reason, when a
    /// segment has no sensor or has been moving.
    pub fn retake_npose(&mut self, source: &str) -> std::result::Result<String, String> {
        let mut up = [Vector3::zeros(); 9];
        let mut boards = [UnitQuaternion::identity(); 9];
        for s in Segment::ALL {
            let h = &self.history[s.index()];
            let name = segment_name(s);
            let (Some(first), Some(last)) = (h.front(), h.back()) else {
                return Err(format!("no estimates of the {name} yet"));
            };
            if last.0 - first.0 < NPOSE_HISTORY_NS * 3 / 4 {
                return Err(format!(
                    "only {:.1} s of estimates of the {name}; stand still in the N-pose for {} s",
                    (last.0 - first.0) as f64 * 1e-9,
                    NPOSE_HISTORY_NS / 1_000_000_000
                ));
            }
            let mid = h[h.len() / 2].1;
            let moved = h
                .iter()
                .map(|(_, q)| q.angle_to(&mid).to_degrees())
                .fold(0.0f32, f32::max);
            if moved > NPOSE_STILL_DEG {
                return Err(format!(
                    "the {name} moved by {moved:.1}° in the last {} s: stand still in the N-pose",
                    NPOSE_HISTORY_NS / 1_000_000_000
                ));
            }
            up[s.index()] = h.iter().fold(Vector3::zeros(), |acc, (_, q)| {
                acc + q.inverse() * Vector3::z()
            });
            boards[s.index()] = mid;
        }
        let b2s = fusion::body::alignment::npose(&up, &boards).map_err(|e| e.to_string())?;
        let mut before = [None; 9];
        for t in self.trackers.iter_mut().flatten() {
            let i = t.placement().segment.index();
            before[i] = Some(t.placement().board_to_segment);
            t.set_board_to_segment(b2s[i]);
        }
        for p in &mut self.config.sensors {
            p.board_to_segment = b2s[p.segment.index()];
        }
        let t = self.last_t_ns;
        self.alignment = (
            source.to_string(),
            "N-pose (re-taken)".into(),
            Some(t),
            Some(t),
        );
        let msg = self.calibration_msg(t, &before);
        let changes: Vec<String> = msg
            .sensors
            .iter()
            .map(|s| format!("{} {:.1}°", s.segment, s.change_deg))
            .collect();
        if let Some(r) = self.recorder.as_mut() {
            r.body_calibration(t, msg).map_err(|e| e.to_string())?;
        }
        Ok(format!("N-pose re-taken; changes: {}", changes.join(", ")))
    }

    /// The stick figure for these segment orientations (a segment never seen hangs straight
    /// down; a missing torso stands upright facing north).
    pub fn body_frame(&self, segments: &[Option<UnitQuaternion<f32>>; 9]) -> BodyFrame {
        body_frame(&self.body, segments)
    }

    fn maybe_diagnostics(&mut self, t: u64) -> Result<()> {
        if t.saturating_sub(self.last_diagnostics_ns) < DIAGNOSTICS_INTERVAL_NS {
            return Ok(());
        }
        self.last_diagnostics_ns = t;
        let msg = self.diagnostics(t);
        if let Some(r) = self.recorder.as_mut() {
            r.diagnostics(t, msg)?;
        }
        Ok(())
    }

    /// A diagnostics snapshot.
    pub fn diagnostics(&self, t: u64) -> Diagnostics {
        let mut d = Diagnostics {
            timestamp: Time::from_ns(t),
            frames_accepted: 0,
            frames_rejected: 0,
            crc_errors: 0,
            bytes_discarded: 0,
            bytes_dropped: self.source_bytes_dropped,
            pipeline: self.counters,
            sensors: Vec::new(),
        };
        for dec in &self.decoders {
            let s = dec.stats();
            d.frames_accepted += s.frames_accepted;
            d.frames_rejected += s.frames_rejected();
            d.crc_errors += s.crc_errors;
            d.bytes_discarded += s.bytes_discarded;
        }
        for t in self.trackers() {
            let h = t.health();
            d.sensors.push(SensorDiagnostics {
                sensor: t.placement().id.get(),
                segment: segment_name(t.placement().segment),
                packets: h.packets,
                lost: h.lost,
                rate_hz: h.rate_hz,
                faults: fault_names(&h.faults),
                frame: frame_name(h.frame),
            });
        }
        d
    }

    /// Close the recording (if any) and return what it holds.
    pub fn finish(mut self) -> Result<Option<crate::record::RecordingSummary>> {
        let t = self.last_t_ns;
        let msg = self.diagnostics(t);
        match self.recorder.take() {
            Some(mut r) => {
                r.diagnostics(t, msg)?;
                Ok(Some(r.finish()?))
            }
            None => Ok(None),
        }
    }

    /// Close the open chunk if it is due (call when idle, so a quiet port still flushes).
    pub fn tick_idle(&mut self) -> Result<()> {
        if let Some(r) = self.recorder.as_mut() {
            r.maybe_flush(self.last_t_ns)?;
        }
        Ok(())
    }
}

/// The stick figure for these segment orientations (see [`Pipeline::body_frame`]), its torso
/// box centre at the origin.
pub fn body_frame(body: &Body, segments: &[Option<UnitQuaternion<f32>>; 9]) -> BodyFrame {
    body_frame_at(body, segments, Vector3::zeros())
}

/// The stick figure with its torso box centre at `center` (ENU, m; [`Figure`] places it).
pub fn body_frame_at(
    body: &Body,
    segments: &[Option<UnitQuaternion<f32>>; 9],
    center: Vector3<f32>,
) -> BodyFrame {
    // Standing, facing north: torso x up, y east (the wearer's right), z north.
    let standing = UnitQuaternion::from_rotation_matrix(
        &nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[
            nalgebra::Vector3::z(),
            nalgebra::Vector3::x(),
            nalgebra::Vector3::y(),
        ])),
    );
    let torso = segments[0].unwrap_or(standing);
    let mut limbs = [[0.0, 0.0, -1.0]; 8];
    for (i, q) in segments[1..].iter().enumerate() {
        if let Some(q) = q {
            let v = q * nalgebra::Vector3::x();
            limbs[i] = [v.x, v.y, v.z];
        }
    }
    let pose = body.pose_from_vectors(&torso, &limbs);
    let d = body.dims;
    let at = |j: fusion::body::Joint| {
        let p = pose.joint(j);
        [p[0] + center.x, p[1] + center.y, p[2] + center.z]
    };
    BodyFrame {
        torso_center: [center.x, center.y, center.z],
        torso_orientation: torso,
        torso_size: [d.torso_length, d.shoulder_width, d.torso_depth],
        limbs: Segment::ALL
            .iter()
            .filter_map(|&seg| {
                let (a, b) = seg.joints()?;
                Some(SegmentPose {
                    name: segment_name(seg),
                    start: at(a),
                    end: at(b),
                    orientation: segments[seg.index()].unwrap_or_else(UnitQuaternion::identity),
                })
            })
            .collect(),
    }
}

fn fault_names(f: &protocol::Faults) -> Vec<&'static str> {
    [
        (f.accel, "accel"),
        (f.gyro_a, "gyro_a"),
        (f.gyro_b, "gyro_b"),
        (f.compass, "compass"),
    ]
    .into_iter()
    .filter_map(|(on, n)| on.then_some(n))
    .collect()
}

/// `etextile.Diagnostics`.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct Diagnostics {
    /// When.
    pub timestamp: Time,
    /// Frames accepted, all sources.
    pub frames_accepted: u64,
    /// Frames rejected, all sources.
    pub frames_rejected: u64,
    /// CRC errors, all sources.
    pub crc_errors: u64,
    /// Bytes of rejected frames.
    pub bytes_discarded: u64,
    /// Bytes dropped before decoding (queue full).
    pub bytes_dropped: u64,
    /// Pipeline counters.
    pub pipeline: PipelineCounters,
    /// Per sensor.
    pub sensors: Vec<SensorDiagnostics>,
}

/// One sensor's line in [`Diagnostics`].
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct SensorDiagnostics {
    /// Id.
    pub sensor: u8,
    /// Segment.
    pub segment: &'static str,
    /// Data packets.
    pub packets: u64,
    /// Lost packets.
    pub lost: u64,
    /// Arrival rate, Hz.
    pub rate_hz: f64,
    /// Current faults.
    pub faults: Vec<&'static str>,
    /// Current compass frame.
    pub frame: &'static str,
}
