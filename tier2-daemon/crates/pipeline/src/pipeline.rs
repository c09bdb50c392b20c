//! The daemon's core: chunks from any source → one decoder per source → per-sensor trackers →
//! the placed body, every step's result an [`Event`] for the [`Sink`] the caller passes. The
//! same code serves `run`, `replay`, `simulate`, `import` and the tests.

use fusion::body::Segment;
use fusion::body::{PerSegment, SEGMENT_COUNT};
use fusion::calibration::SensorCalibration;
use nalgebra::UnitQuaternion;
use protocol::{Decoder, DecoderStats, Packet, MAX_SENSORS};

use crate::config::{SensorPlacement, SuitConfig};
use crate::diagnostics::{
    fault_names, frame_name, Diagnostics, PipelineCounters, SensorDiagnostics,
};
use crate::figure::{Figure, Segments};
use crate::headings::LiveHeadings;
use crate::npose::{self, Alignment, AlignmentState, BoardAlignment, PoseHistory};
use crate::sink::{Event, Sink, SinkError};
use crate::source::Chunk;
use crate::tracker::Tracker;

/// The pipeline's only failures are its sink's: frames that do not decode are counted and
/// skipped, never raised.
type Result<T> = std::result::Result<T, SinkError>;

/// The alignment in force is recorded again this often, ns, for viewers that join late.
pub const CALIBRATION_REPEAT_NS: u64 = 2_000_000_000;

/// Pipeline time between diagnostics events.
const DIAGNOSTICS_INTERVAL_NS: u64 = 1_000_000_000;

/// The pipeline.
pub struct Pipeline {
    config: SuitConfig,
    decoders: Vec<Decoder>,
    trackers: Vec<Option<Tracker>>,
    segments: Segments,
    /// Packets of the chunk being processed (kept to reuse its allocation).
    batch: Vec<Packet>,
    counters: PipelineCounters,
    last_t_ns: u64,
    last_diagnostics_ns: u64,
    /// Dropped-by-source bytes, refreshed by the caller (live sources only).
    pub source_bytes_dropped: u64,
    /// Joint angles and the pelvis over the floor.
    figure: Figure,
    history: PoseHistory,
    alignment: AlignmentState,
    /// The figure's headings through the joints (`[body] heading`), unless each compass.
    headings: Option<LiveHeadings>,
}

impl Pipeline {
    /// A pipeline for `sources` byte streams.
    pub fn new(config: SuitConfig, sources: usize) -> Pipeline {
        let filter = config.filter;
        Pipeline::with_estimators(config, sources, &mut |_, c| filter.build_for(c))
    }

    /// As [`Pipeline::new`], each sensor's estimator made by `make` (`tier2 replay --offline`
    /// replays smoothed orientations through it).
    pub fn with_estimators(
        config: SuitConfig,
        sources: usize,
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
            headings: LiveHeadings::new(&config),
            figure: Figure::new(config.body),
            history: PoseHistory::default(),
            alignment: AlignmentState {
                source: "configuration".into(),
                stage,
                taken_ns: None,
                recorded_ns: None,
            },
            config,
            decoders: (0..sources.max(1)).map(|_| Decoder::new()).collect(),
            trackers,
            segments: [None; SEGMENT_COUNT],
            batch: Vec::with_capacity(64),
            counters: PipelineCounters::default(),
            last_t_ns: 0,
            last_diagnostics_ns: 0,
            source_bytes_dropped: 0,
        }
    }

    /// The configuration it runs.
    pub fn config(&self) -> &SuitConfig {
        &self.config
    }

    /// Its counters.
    pub fn counters(&self) -> &PipelineCounters {
        &self.counters
    }

    /// The latest pipeline time seen, ns.
    pub fn last_t_ns(&self) -> u64 {
        self.last_t_ns
    }

    /// Decoder counters of one source.
    pub fn decoder_stats(&self, source: usize) -> Option<&DecoderStats> {
        self.decoders.get(source).map(|d| d.stats())
    }

    /// The trackers of the configured sensors.
    pub fn trackers(&self) -> impl Iterator<Item = &Tracker> {
        self.trackers.iter().flatten()
    }

    /// Feed one chunk; every event it gives rise to goes to `out`, in order.
    pub fn feed(&mut self, chunk: &Chunk, out: &mut dyn Sink) -> Result<()> {
        self.counters.chunks += 1;
        let t = chunk.t_host_ns;
        self.last_t_ns = self.last_t_ns.max(t);
        if self.config.recording.raw {
            out.emit(Event::Raw {
                t_ns: t,
                source: chunk.source,
                bytes: &chunk.bytes,
            })?;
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
            .try_for_each(|packet| self.on_packet(t, packet, out));
        self.batch = packets;
        result?;
        self.maybe_diagnostics(t, out)
    }

    /// One packet through its tracker; a body frame when it is the garment tick's driver.
    fn on_packet(&mut self, t: u64, packet: &Packet, out: &mut dyn Sink) -> Result<()> {
        self.counters.packets += 1;
        if self.config.recording.packets {
            out.emit(Event::Packet { t_ns: t, packet })?;
        }
        let id = packet.header().sensor;
        let Some(tracker) = self.trackers[id.index()].as_mut() else {
            self.counters.unplaced_packets += 1;
            return Ok(());
        };
        let Some(est) = tracker.on_packet(t, packet) else {
            return Ok(());
        };
        let filter = tracker.filter_name();
        self.counters.estimates += 1;
        out.emit(Event::Estimate {
            estimate: &est,
            filter,
        })?;
        self.segments[est.segment.index()] = Some(est.segment_orientation);
        if let Some(h) = self.headings.as_mut() {
            h.on_estimate(&est);
        }
        self.history.push(est.segment, est.t_ns, est.board);
        if self.drives_the_tick(id) {
            self.body_frame(est.t_ns, out)?;
        }
        Ok(())
    }

    /// One figure per garment tick: when the torso (or, without one, the first placed sensor)
    /// reports.
    fn drives_the_tick(&self, id: protocol::SensorId) -> bool {
        let driver = self
            .config
            .sensors
            .iter()
            .find(|s| s.segment == Segment::Torso)
            .or(self.config.sensors.first());
        driver.is_some_and(|s| s.id == id)
    }

    fn body_frame(&mut self, t_ns: u64, out: &mut dyn Sink) -> Result<()> {
        let segments = self
            .headings
            .as_ref()
            .and_then(|h| h.segments(t_ns))
            .unwrap_or(self.segments);
        let body = self.figure.place(t_ns, &segments);
        self.counters.body_frames += 1;
        let due = self
            .alignment
            .recorded_ns
            .is_none_or(|last| t_ns.saturating_sub(last) >= CALIBRATION_REPEAT_NS);
        if due {
            self.alignment.taken_ns.get_or_insert(t_ns);
            self.alignment.recorded_ns = Some(t_ns);
            let a = self.alignment_at(t_ns, &[None; SEGMENT_COUNT]);
            out.emit(Event::Alignment(&a))?;
        }
        out.emit(Event::Body(&body))
    }

    /// The alignment in use; `before` (by segment) gives each board's change.
    fn alignment_at(
        &self,
        t_ns: u64,
        before: &PerSegment<Option<UnitQuaternion<f32>>>,
    ) -> Alignment {
        Alignment {
            t_ns,
            taken_at_ns: self.alignment.taken_ns.unwrap_or(t_ns),
            source: self.alignment.source.clone(),
            stage: self.alignment.stage.clone(),
            boards: self
                .trackers()
                .map(|t| {
                    let p = t.placement();
                    let q = p.board_to_segment;
                    BoardAlignment {
                        sensor: p.id,
                        segment: p.segment,
                        board_to_segment: q,
                        change_deg: before[p.segment.index()]
                            .map_or(0.0, |b| b.angle_to(&q).to_degrees()),
                    }
                })
                .collect(),
        }
    }

    /// How far the last [`crate::NPOSE_HISTORY_NS`] of estimates are from the N-pose, per
    /// segment (degrees, [`npose::npose_offsets`] under the alignment in force); why they cannot
    /// say, if a segment has too few estimates or moved.
    pub fn npose_offsets(&self) -> std::result::Result<PerSegment<f32>, String> {
        let pose = self.history.still()?;
        Ok(npose::npose_offsets(&pose, &self.alignment_by_segment()))
    }

    /// Each segment's `board_to_segment` in force (identity for a segment without a board).
    fn alignment_by_segment(&self) -> PerSegment<UnitQuaternion<f32>> {
        let mut b2s = [UnitQuaternion::identity(); SEGMENT_COUNT];
        for t in self.trackers() {
            b2s[t.placement().segment.index()] = t.placement().board_to_segment;
        }
        b2s
    }

    /// Re-take the N-pose now from the last [`crate::NPOSE_HISTORY_NS`] of estimates (the
    /// wearer standing straight, arms hanging, still): every board's alignment to its segment
    /// is found again and used from the next estimate on; `out` gets the new alignment.
    /// `source` names who asked (`stdin`, `SIGUSR1`, `live view`). Refused, with the reason,
    /// when a segment has no sensor or has been moving, and — unless `force` — when the pose is
    /// no N-pose ([`npose::check_npose_shape`]: each segment's offset and the threshold). A
    /// forced re-take records the stage `N-pose (re-taken, forced)`.
    pub fn retake_npose(
        &mut self,
        source: &str,
        force: bool,
        out: &mut dyn Sink,
    ) -> std::result::Result<String, String> {
        let pose = self.history.still()?;
        let offsets = npose::npose_offsets(&pose, &self.alignment_by_segment());
        let shape = npose::check_npose_shape(&offsets);
        if !force {
            shape.clone()?;
        }
        let b2s = pose.npose()?;
        let mut before = [None; SEGMENT_COUNT];
        for t in self.trackers.iter_mut().flatten() {
            let i = t.placement().segment.index();
            before[i] = Some(t.placement().board_to_segment);
            t.set_board_to_segment(b2s[i]);
        }
        for p in &mut self.config.sensors {
            p.board_to_segment = b2s[p.segment.index()];
        }
        let t = self.last_t_ns;
        self.alignment = AlignmentState {
            source: source.to_string(),
            stage: if force {
                "N-pose (re-taken, forced)".into()
            } else {
                "N-pose (re-taken)".into()
            },
            taken_ns: Some(t),
            recorded_ns: Some(t),
        };
        let a = self.alignment_at(t, &before);
        let changes: Vec<String> = a
            .boards
            .iter()
            .map(|b| format!("{} {:.1}°", b.segment.name(), b.change_deg))
            .collect();
        out.emit(Event::Alignment(&a)).map_err(|e| e.to_string())?;
        let forced = match shape {
            Err(_) if force => format!(
                " (forced: the pose is no N-pose, {})",
                npose::describe_offsets(&offsets)
            ),
            _ if force => " (forced)".to_string(),
            _ => String::new(),
        };
        Ok(format!(
            "N-pose re-taken{forced}; changes: {}",
            changes.join(", ")
        ))
    }

    fn maybe_diagnostics(&mut self, t: u64, out: &mut dyn Sink) -> Result<()> {
        if t.saturating_sub(self.last_diagnostics_ns) < DIAGNOSTICS_INTERVAL_NS {
            return Ok(());
        }
        self.last_diagnostics_ns = t;
        out.emit(Event::Diagnostics(&self.diagnostics(t)))
    }

    /// A diagnostics snapshot at pipeline time `t`.
    pub fn diagnostics(&self, t: u64) -> Diagnostics {
        let mut d = Diagnostics {
            t_ns: t,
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
                segment: t.placement().segment.name().to_string(),
                packets: h.packets,
                lost: h.lost,
                rate_hz: h.rate_hz,
                faults: fault_names(&h.faults),
                frame: frame_name(h.frame).to_string(),
            });
        }
        d
    }

    /// The end of the input: the last diagnostics to `out`.
    pub fn finish(self, out: &mut dyn Sink) -> Result<()> {
        out.emit(Event::Diagnostics(&self.diagnostics(self.last_t_ns)))
    }

    /// Nothing arrived for a while: `out` may close what is due (a quiet port still flushes).
    pub fn tick_idle(&mut self, out: &mut dyn Sink) -> Result<()> {
        out.emit(Event::Idle {
            t_ns: self.last_t_ns,
        })
    }
}
