//! `tier2 simulate`: the whole garment simulated — sim-bus boards running the real
//! `firmware-tier1` nodes on the shared link (composed by `sim-garment`), the bridge's UART
//! bytes through the same pipeline as a live port (decoder → trackers → body → MCAP), the
//! ground truth recorded beside the estimates, and a per-segment accuracy table (RMS and worst
//! error angle between estimated and true limb vectors, as the thesis reports them in ch. 5).
//!
//! - [`motion`]: the motions by name;
//! - [`garment`]: the simulated garment as the daemon's byte source;
//! - [`summary`]: what a run reports, and its table;
//! - [`body`]: `--body`, `--mounting`, `--wearer-height`: the calibrated body scored;
//! - [`body_score`]: the recorded body of every worn motion scored;
//! - [`joint_errors`]: the joint-angle errors both body scores report;
//! - [`root_score`]: the pelvis placed from the legs against the true one (`--body`, `--heading`);
//! - [`heading`]: `--magnetic indoor`, `--heading`: limb headings through the joints;
//! - [`calibrated`]: `--calibrated`, the thesis' calibrations on simulated jigs first.

pub mod body;
pub mod body_score;
pub mod calibrated;
pub mod garment;
pub mod heading;
pub mod joint_errors;
pub mod motion;
pub mod root_score;
pub mod summary;
pub mod wobble;

use anyhow::{Context, Result};
use fusion::body::{Body, Segment};
use fusion::body::{PerSegment, SEGMENT_COUNT};
use nalgebra::{UnitQuaternion, Vector3};
use sim_bus::{Garment, GarmentConfig};

pub use garment::{placements, run_garment, to_quaternion};
pub use motion::MotionChoice;
pub use sim_garment::stream::{CompassEeproms, GarmentOptions, GarmentRun, LineNoise, SimGarment};
pub use summary::{SegmentAccuracy, SimPackets, SimSummary, SCORE_FROM_NS};

use summary::{rms, Score, NEAR_VERTICAL_Z};
use tier2_outlets::Fanout;
use tier2_pipeline::config::{FilterChoice, SensorPlacement, SuitConfig};
use tier2_pipeline::control::ControlQueue;
use tier2_pipeline::figure::stick_figure;
use tier2_pipeline::{CollectEstimates, Pipeline};
use tier2_recording::messages::{frame_name, JointAnglesMsg, OrientationMsg, Quat, Vec3};
use tier2_recording::{schemas, topics};

/// Options of a simulation run.
#[derive(Debug, Default)]
pub struct SimOptions {
    /// Suit configuration (sensor placements are replaced by the simulated garment's).
    pub config: Option<SuitConfig>,
    /// Filter, overriding the configuration's.
    pub filter: Option<FilterChoice>,
    /// Pace the simulated garment in real time (a source's pacing: `--real-time`); else it
    /// runs as fast as the pipeline and its peers take it.
    pub real_time: bool,
    /// How the garment is built: line noise, `--ideal-sensors`, the compasses' EEPROM at
    /// power-up (e.g. after [`calibrate_garment`]'s hard-iron calibration).
    pub garment: GarmentOptions,
    /// The wearer and how the boards sit on them.
    pub body: body::BodyOptions,
    /// Requests from outside (the live view's `npose` service), served between chunks.
    pub controls: Option<ControlQueue>,
}

/// Run a simulation through the pipeline into `out` (the recording and its peers).
pub fn simulate(
    choice: MotionChoice,
    seed: u64,
    duration_s: f64,
    options: SimOptions,
    mut out: Fanout,
) -> Result<SimSummary> {
    let motion = options
        .body
        .motion(choice, seed)
        .context("`list` is not a motion to simulate")?;
    let bodies = motion.body_count().clamp(1, 9);
    // Placements follow the simulated mounts exactly, so segment truth and estimate compare —
    // unless the configuration's calibration carries a body alignment (`tier2 calibrate
    // body`), which then replaces the simulated mounts as it replaces the configured ones.
    let probe = Garment::new(&*motion, GarmentConfig::<9>::new(seed));
    let mut config = options.config.unwrap_or_default();
    let truth_placed = placements(&probe, bodies);
    config.sensors = truth_placed.clone();
    tier2_pipeline::config::apply_alignment(&mut config.sensors, &config.calibration)
        .map_err(|e| anyhow::anyhow!("the calibration's body alignment: {e}"))?;
    if let Some(f) = options.filter {
        config.filter = f;
    }
    let filter_name = config.filter.name();
    let calibrated_sensors: Vec<u8> = config
        .sensors
        .iter()
        .filter(|p| config.calibration.get(p.id).is_some())
        .map(|p| p.id.get())
        .collect();
    let out_path = out
        .recording_path()
        .map(|p| p.display().to_string())
        .unwrap_or_default();
    let body = Body::new(config.body);
    // The worn motions: the figure the pipeline records, scored against the truth's.
    let mut body_score = (choice.worn() && bodies == 9).then(|| {
        let errors: Vec<f64> = truth_placed
            .iter()
            .filter_map(|t| {
                let used = config.placement(t.id)?;
                Some(f64::from(
                    used.board_to_segment
                        .angle_to(&t.board_to_segment)
                        .to_degrees(),
                ))
            })
            .collect();
        let alignment = match config.calibration.segment.first() {
            Some(a) if config.body_aligned() => a.stage.clone(),
            _ => "mountings as sewn".to_string(),
        };
        (body_score::BodyScorer::new(config.body), alignment, errors)
    });
    let placed = truth_placed;
    let mut pipeline = Pipeline::new(config, 1);
    let controls = options.controls;

    let mut scores: Vec<Score> = vec![Score::default(); bodies];
    let mut truth_segments: PerSegment<Option<UnitQuaternion<f32>>> = [None; SEGMENT_COUNT];
    let mut estimates = Vec::new();
    let wall = std::time::Instant::now();
    // Simulated milliseconds; drawn only when stderr is a terminal.
    let progress = tier2_tools::progress::Progress::bar((duration_s * 1e3) as u64, "simulate");
    let run = run_garment(
        &*motion,
        seed,
        duration_s,
        &options.garment,
        &mut |chunk, g| {
            progress.set_position(chunk.t_host_ns.saturating_sub(sim_garment::BOOT_NS) / 1_000_000);
            if options.real_time {
                let due = std::time::Duration::from_nanos(chunk.t_host_ns);
                if let Some(wait) = due.checked_sub(wall.elapsed()) {
                    std::thread::sleep(wait);
                }
            }
            if let Some(c) = &controls {
                c.serve(&mut pipeline, &mut out);
            }
            estimates.clear();
            let mut collect = CollectEstimates {
                estimates: std::mem::take(&mut estimates),
                inner: &mut out,
            };
            pipeline.feed(chunk, &mut collect)?;
            estimates = collect.estimates;
            for e in &estimates {
                let i = e.sensor.index();
                if i >= bodies {
                    continue;
                }
                let truth = g.motion().body(i, e.t_ns as f64 * 1e-9);
                let q = to_quaternion(&truth.rotation);
                let true_limb = q * Vector3::x();
                if e.t_ns >= SCORE_FROM_NS {
                    let board_q = q * placed[i].board_to_segment;
                    scores[i].add_orientation(f64::from(e.board.angle_to(&board_q).to_degrees()));
                    if let Some(err) = fusion::metrics::error_angle(
                        e.limb,
                        [true_limb.x, true_limb.y, true_limb.z],
                    ) {
                        scores[i].add(
                            f64::from(err.to_degrees()),
                            true_limb.z.abs() > NEAR_VERTICAL_Z,
                        );
                    }
                }
                let p = g.motion().body(0, e.t_ns as f64 * 1e-9).position;
                if let Some((scorer, _, _)) = body_score.as_mut() {
                    let true_pelvis = Vector3::new(p.x, p.y, p.z);
                    scorer.add(e.segment, e.t_ns, (e.segment_orientation, q), true_pelvis);
                }
                let pelvis = Vector3::new(p.x as f32, p.y as f32, p.z as f32);
                record_truth(
                    &mut out,
                    &placed[i],
                    (e.t_ns, q),
                    pelvis,
                    &mut truth_segments,
                    &body,
                )?;
            }
            Ok(())
        },
    )?;
    progress.finish();

    let stats = *pipeline
        .decoder_stats(0)
        .context("pipeline has one source")?;
    let counters = *pipeline.counters();
    pipeline.finish(&mut out)?;
    out.finish()?;
    let segments = placed
        .iter()
        .zip(&scores)
        .map(|(p, s)| SegmentAccuracy {
            sensor: p.id.get(),
            segment: p.segment.name(),
            samples: s.n,
            rms_deg: rms(s.sq, s.n),
            max_deg: s.max,
            vertical_samples: s.vertical_n,
            vertical_rms_deg: rms(s.vertical_sq, s.vertical_n),
            other_rms_deg: rms(s.sq - s.vertical_sq, s.n - s.vertical_n),
            orientation_rms_deg: rms(s.orientation_sq, s.orientation_n),
        })
        .collect();
    Ok(SimSummary {
        motion: choice.name().to_string(),
        seed,
        filter: filter_name,
        duration_s,
        calibrated_sensors,
        ideal_sensors: options.garment.ideal_sensors,
        segments,
        body: body_score.map(|(scorer, alignment, errors)| {
            let feet_on_floor = matches!(choice, MotionChoice::Walk | MotionChoice::Exercises);
            scorer.finish(alignment, &errors, feet_on_floor)
        }),
        packets: SimPackets {
            bytes: run.bytes,
            frames_accepted: stats.frames_accepted,
            frames_rejected: stats.frames_rejected(),
            crc_errors: stats.crc_errors,
            lost: stats.lost_packets(),
            per_sensor: (0..bodies)
                .map(|i| (i as u8, stats.sensors[i].packets))
                .collect(),
            bridge_overflow_bytes: run.bridge_overflow_bytes,
            pipeline: counters,
        },
        out: out_path,
    })
}

/// The truth of one estimate's instant: its segment's true orientation (at `t_ns`), and the
/// true pelvis (ENU m, floor z = 0) that places the true figure.
fn record_truth(
    r: &mut Fanout,
    placement: &SensorPlacement,
    (t_ns, segment_q): (u64, UnitQuaternion<f32>),
    pelvis: Vector3<f32>,
    truth_segments: &mut PerSegment<Option<UnitQuaternion<f32>>>,
    body: &Body,
) -> Result<()> {
    let board_q = segment_q * placement.board_to_segment;
    let hpr = fusion::angles::quaternion_to_hpr(&board_q);
    let limb = segment_q * Vector3::x();
    let id = placement.id.get();
    let channel = r.channel(&topics::truth_orientation(id), schemas::ORIENTATION)?;
    r.write_to(
        channel,
        t_ns,
        &OrientationMsg {
            timestamp: r.time(t_ns),
            sensor: id,
            segment: placement.segment.name().into(),
            filter: "truth".into(),
            orientation: Quat::from(board_q),
            heading_deg: hpr.heading.to_degrees(),
            pitch_deg: hpr.pitch.to_degrees(),
            roll_deg: hpr.roll.to_degrees(),
            frame: frame_name(protocol::CompassFrame::Level).into(),
            limb: Vec3::from([limb.x, limb.y, limb.z]),
        },
    )?;
    truth_segments[placement.segment.index()] = Some(segment_q);
    if placement.segment == Segment::Torso || placement.id.get() == 0 {
        let all: Option<Vec<UnitQuaternion<f32>>> = truth_segments.iter().copied().collect();
        let all = all.and_then(|v| <PerSegment<UnitQuaternion<f32>>>::try_from(v).ok());
        let center = match &all {
            Some(s) => pelvis - Vector3::from(body.pose(s).joint(fusion::body::Joint::Pelvis)),
            None => pelvis + Vector3::new(0.0, 0.0, body.dims.torso_length / 2.0),
        };
        if let Some(s) = &all {
            let msg = JointAnglesMsg::new(
                r.time(t_ns),
                &fusion::body::JointAngles::from_segments(s),
                [pelvis.x, pelvis.y, pelvis.z],
                "",
            );
            r.write(
                topics::TRUTH_JOINT_ANGLES,
                schemas::JOINT_ANGLES,
                t_ns,
                &msg,
            )?;
        }
        let frame = stick_figure(body, truth_segments, center);
        r.figure(
            t_ns,
            &frame,
            (topics::TRUTH_SCENE, topics::TRUTH_TF),
            "truth/",
            [0.2, 0.9, 0.3, 0.6],
        )?;
    }
    Ok(())
}
