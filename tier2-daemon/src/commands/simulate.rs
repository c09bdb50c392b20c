//! `tier2 simulate`: the whole garment simulated — sim-bus boards running the real
//! `firmware-tier1` nodes on the shared link, the bridge's UART bytes through the same pipeline
//! as a live port (decoder → trackers → body → MCAP), the ground truth recorded beside the
//! estimates, and a per-segment accuracy table (RMS and worst error angle between estimated and
//! true limb vectors, as the thesis reports them in ch. 5).

use std::collections::BTreeMap;

use anyhow::{bail, Context, Result};
use fusion::body::{Body, Segment};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use serde::Serialize;
use sim_bus::motions::{
    FastSequence, FullBodySequence, OverTheTop, StillPose, Yardstick, YardstickTest,
};
use sim_bus::truth::Motion;
use sim_bus::{Garment, GarmentConfig, SimNode};

use crate::cli::SimulateArgs;
use crate::config::{segment_name, FilterChoice, SensorPlacement, SuitConfig};
use crate::messages::{frame_name, OrientationMsg, Quat, Time, Vec3};
use crate::pipeline::{body_frame, Pipeline, PipelineCounters};
use crate::record::{topics, Recorder};
use crate::source::Chunk;

/// Motions `--motion` accepts, with what they are.
pub const MOTIONS: [(&str, &str); 8] = [
    (
        "natural",
        "64 s whole body: stand, walk with arm swing, arm raises, squat (9 sensors)",
    ),
    (
        "fast",
        "12 s throws, twists and kicks, segment rates up to ~860 °/s (9 sensors)",
    ),
    ("still", "standing still (9 sensors)"),
    (
        "over-the-top",
        "one sensor swung through straight up, over and back (1 sensor)",
    ),
    (
        "yardstick",
        "thesis sec. 5.2.2 pitch test on a yardstick (1 sensor)",
    ),
    (
        "heading-sweeps",
        "thesis sec. 5.2.3 repeated heading sweeps, held level (1 sensor)",
    ),
    (
        "hard-iron-turns",
        "34 s: the HMC6343 user calibration's two steady turns on a jig, roll then level (9 sensors)",
    ),
    (
        "calibration-poses",
        "71 s: 18 still poses on a jig, axis extremes and slanted, for tier2 calibrate (9 sensors)",
    ),
];

/// Estimates before this time (boot plus the first compass readings) are not scored.
pub const SCORE_FROM_NS: u64 = sim_bus::tier1::BOOT_NS + 200_000_000;

/// Bytes closer together than this arrive as one read, as from a serial port.
const READ_GAP_NS: u64 = 1_000_000;

/// Simulated time per scheduler step.
const STEP_NS: u64 = 50_000_000;

/// One segment's accuracy.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct SegmentAccuracy {
    /// Sensor id.
    pub sensor: u8,
    /// Segment name.
    pub segment: &'static str,
    /// Estimates scored.
    pub samples: u64,
    /// RMS error angle between estimated and true limb vector, degrees.
    pub rms_deg: f64,
    /// Worst error angle, degrees.
    pub max_deg: f64,
    /// Estimates scored while the true limb was within 15° of vertical (board x straight up
    /// or down: pitch ±90°, the thesis' gimbal-lock case, sec. 4.2.3).
    pub vertical_samples: u64,
    /// RMS error angle over those, degrees (NaN, `null` in JSON, without any).
    pub vertical_rms_deg: f64,
    /// RMS error angle over the others, degrees (NaN without any).
    pub other_rms_deg: f64,
}

/// |limb z| above this counts as near vertical: sin 75°.
const NEAR_VERTICAL_Z: f32 = 0.965_925_8;

/// Running sums of one segment's error angles.
#[derive(Debug, Clone, Copy, Default)]
struct Score {
    sq: f64,
    max: f64,
    n: u64,
    vertical_sq: f64,
    vertical_n: u64,
}

fn rms(sq: f64, n: u64) -> f64 {
    if n > 0 {
        (sq / n as f64).sqrt()
    } else {
        f64::NAN
    }
}

/// Link and decoder counters of the run.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct SimPackets {
    /// Bytes out of the bridge's UART.
    pub bytes: u64,
    /// Frames decoded.
    pub frames_accepted: u64,
    /// Frames rejected.
    pub frames_rejected: u64,
    /// CRC errors.
    pub crc_errors: u64,
    /// Packets lost per sequence numbers.
    pub lost: u64,
    /// Data packets per sensor.
    pub per_sensor: BTreeMap<u8, u64>,
    /// Bytes the bridge's FIFO dropped.
    pub bridge_overflow_bytes: u64,
    /// Pipeline counters.
    pub pipeline: PipelineCounters,
}

/// What a simulation run reports (`--json` prints exactly this).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct SimSummary {
    /// Motion name.
    pub motion: String,
    /// Seed.
    pub seed: u64,
    /// Filter name.
    pub filter: &'static str,
    /// Simulated seconds.
    pub duration_s: f64,
    /// Sensors the configuration carries a calibration for (`--calibrated`: all of them);
    /// the others run on datasheet values.
    pub calibrated_sensors: Vec<u8>,
    /// Perfect sensors (`--ideal-sensors`).
    pub ideal_sensors: bool,
    /// Per segment.
    pub segments: Vec<SegmentAccuracy>,
    /// Counters.
    pub packets: SimPackets,
    /// The recording.
    pub out: String,
}

/// A motion chosen by name.
pub fn motion_by_name(name: &str) -> Option<Box<dyn Motion>> {
    Some(match name {
        "natural" => Box::new(FullBodySequence::default()),
        "fast" => Box::new(FastSequence::default()),
        "still" => Box::new(StillPose::default()),
        "over-the-top" => Box::new(OverTheTop::default()),
        "yardstick" => Box::new(Yardstick::new(YardstickTest::PitchSweep)),
        "heading-sweeps" => Box::new(Yardstick::new(YardstickTest::HeadingSweeps)),
        "calibration-poses" => Box::new(sim_bus::calibration_poses::CalibrationPoses::default()),
        "hard-iron-turns" => Box::new(sim_bus::hard_iron_turns::HardIronTurns::default()),
        _ => return None,
    })
}

fn to_quaternion(m: &sim_bus::math::Mat3) -> UnitQuaternion<f32> {
    let r = Matrix3::from_fn(|i, j| m.m[i][j] as f32);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r))
}

/// Sensor placements for a motion: the nine segments for a whole body, else the first limbs.
fn placements<M: Motion, const N: usize>(g: &Garment<M, N>, bodies: usize) -> Vec<SensorPlacement> {
    let nine = SuitConfig::default().sensors;
    let single = [Segment::LeftUpperArm, Segment::LeftForearm];
    (0..bodies)
        .map(|i| {
            let segment = if bodies == 9 {
                nine[i].segment
            } else {
                single[i.min(1)]
            };
            let mount = g.board(i).map(|b| b.mount.rotation).unwrap_or_default();
            SensorPlacement {
                id: protocol::SensorId::from_nibble(i as u8),
                segment,
                board_to_segment: to_quaternion(&mount),
            }
        })
        .collect()
}

/// Noise injected on the serial line between the bridge and the daemon (for tests of a damaged
/// link): each byte is flipped in one bit with probability `flip_fraction`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineNoise {
    /// Probability per byte, 0..=1.
    pub flip_fraction: f64,
    /// Seed of the noise.
    pub seed: u64,
}

/// The simulated nine-board garment on a chosen motion.
pub type SimGarment<'m> = Garment<&'m dyn Motion, 9>;

/// What the simulated garment run produced besides its bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GarmentRun {
    /// Bytes out of the bridge's UART.
    pub bytes: u64,
    /// Bytes the bridge's FIFO dropped.
    pub bridge_overflow_bytes: u64,
    /// Boards simulated.
    pub boards: usize,
    /// Every board's HMC6343 EEPROM at the end (hard-iron offsets after a calibration), to
    /// power a later run's parts up with, as the real part keeps it.
    pub compass_eeproms: CompassEeproms,
}

/// The nine boards' HMC6343 EEPROM images.
pub type CompassEeproms = [[u8; 0x20]; 9];

/// How the simulated garment is built and booted, beyond motion, seed and duration.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct GarmentOptions {
    /// Noise on the serial line.
    pub noise: Option<LineNoise>,
    /// Perfect chips (sim-bus `GarmentConfig::ideal`): an error budget of the filters
    /// themselves.
    pub ideal_sensors: bool,
    /// Each board's HMC6343 EEPROM at power-up (from an earlier run's [`GarmentRun`]); `None`:
    /// factory contents.
    pub compass_eeproms: Option<CompassEeproms>,
    /// The firmware's hard-iron user calibration at boot, ms (`NodeConfig`; 0: none).
    pub hard_iron_calibration_ms: u32,
}

/// The simulated garment as a byte source: boots one real firmware node per body of `motion`
/// (at most nine), runs `duration_s` of ticks after boot, and hands the bridge's UART output to
/// `on_chunk` as serial-port-sized reads, in time order, with the garment for truth queries.
pub fn run_garment(
    motion: &dyn Motion,
    seed: u64,
    duration_s: f64,
    options: &GarmentOptions,
    on_chunk: &mut dyn FnMut(&Chunk, &SimGarment) -> Result<()>,
) -> Result<GarmentRun> {
    if !(duration_s.is_finite() && duration_s > 0.0 && duration_s <= 24.0 * 3600.0) {
        bail!("--duration must be a positive number of seconds up to a day, got {duration_s}");
    }
    let bodies = motion.body_count().clamp(1, 9);
    let mut gc = sim_bus::tier1::after_boot(GarmentConfig::<9>::new(seed));
    if options.ideal_sensors {
        gc = gc.ideal();
    }
    for (i, b) in gc.boards.iter_mut().enumerate() {
        b.body = i.min(bodies - 1);
        b.compass_eeprom = options.compass_eeproms.map(|e| e[i]);
    }
    let g = Garment::new(motion, gc);
    let mut nodes = Vec::with_capacity(bodies);
    for i in 0..bodies {
        let mut node_config = sim_bus::tier1::garment_node_config(i);
        node_config.hard_iron_calibration_ms = options.hard_iron_calibration_ms;
        let node = sim_bus::tier1::boot_node(&g, i, node_config)
            .map_err(|e| anyhow::anyhow!("board {i} failed to boot: {e:?}"))?;
        nodes.push(node);
    }
    let mut ticking: Vec<_> = nodes
        .iter_mut()
        .map(|n| {
            move || {
                n.tick();
            }
        })
        .collect();
    let mut rng = options.noise.map(|n| (n, sim_bus::rng::Rng::new(n.seed)));
    let mut flip = |uart: &mut Vec<(u64, u8)>| {
        if let Some((n, rng)) = rng.as_mut() {
            for (_, b) in uart.iter_mut() {
                if rng.uniform() < n.flip_fraction {
                    *b ^= 1 << (rng.next_u64() % 8);
                }
            }
        }
    };
    let end_ns = (duration_s * 1e9) as u64 + sim_bus::tier1::BOOT_NS;
    let mut bytes = 0u64;
    let mut t = 0u64;
    // The last step lets the bridge drain what is still queued, with no board ticking.
    while t < end_ns + DRAIN_NS {
        let draining = t >= end_ns;
        t = if draining {
            end_ns + DRAIN_NS
        } else {
            (t + STEP_NS).min(end_ns)
        };
        let mut uart: Vec<(u64, u8)> = Vec::new();
        {
            let mut refs: Vec<&mut dyn SimNode> = if draining {
                Vec::new()
            } else {
                ticking.iter_mut().map(|n| n as &mut dyn SimNode).collect()
            };
            g.run_until(t, &mut refs, &mut |ts: u64, b: u8| uart.push((ts, b)));
        }
        bytes += uart.len() as u64;
        flip(&mut uart);
        for chunk in serial_reads(&uart) {
            on_chunk(&chunk, &g)?;
        }
    }
    let mut compass_eeproms = [[0u8; 0x20]; 9];
    for (i, e) in compass_eeproms.iter_mut().enumerate() {
        if let Some(b) = g.board(i) {
            *e = *b.compass.borrow().eeprom();
        }
    }
    Ok(GarmentRun {
        bytes,
        bridge_overflow_bytes: g.link().stats().fifo_overflow_bytes,
        boards: bodies,
        compass_eeproms,
    })
}

/// Simulated time given to the bridge to drain after the last tick.
const DRAIN_NS: u64 = 100_000_000;

/// Options of a simulation run.
#[derive(Debug, Clone, Default)]
pub struct SimOptions {
    /// Suit configuration (sensor placements are replaced by the simulated garment's).
    pub config: Option<SuitConfig>,
    /// Filter, overriding the configuration's.
    pub filter: Option<FilterChoice>,
    /// Pace the simulation in real time (for the live view).
    pub real_time: bool,
    /// How the garment is built: line noise, `--ideal-sensors`, the compasses' EEPROM at
    /// power-up (e.g. after [`calibrate_garment`]'s hard-iron calibration).
    pub garment: GarmentOptions,
}

/// Run a simulation through the pipeline into `recorder`.
pub fn simulate(
    motion_name: &str,
    seed: u64,
    duration_s: f64,
    options: SimOptions,
    recorder: Option<Recorder>,
) -> Result<SimSummary> {
    let motion = motion_by_name(motion_name).with_context(|| {
        let names: Vec<&str> = MOTIONS.iter().map(|(n, _)| *n).collect();
        format!(
            "unknown motion {motion_name:?}; expected one of {}",
            names.join(", ")
        )
    })?;
    let bodies = motion.body_count().clamp(1, 9);
    // Placements follow the simulated mounts exactly, so segment truth and estimate compare.
    let probe = Garment::new(&*motion, GarmentConfig::<9>::new(seed));
    let mut config = options.config.unwrap_or_default();
    config.sensors = placements(&probe, bodies);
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
    let out = recorder
        .as_ref()
        .map(|r| r.path().display().to_string())
        .unwrap_or_default();
    let body = Body::new(config.body);
    let placed = config.sensors.clone();
    let mut pipeline = Pipeline::new(config, 1, recorder);

    let mut scores: Vec<Score> = vec![Score::default(); bodies];
    let mut truth_segments: [Option<UnitQuaternion<f32>>; 9] = [None; 9];
    let mut estimates = Vec::new();
    let wall = std::time::Instant::now();
    // Simulated milliseconds; drawn only when stderr is a terminal.
    let progress = crate::commands::progress::Progress::bar((duration_s * 1e3) as u64, "simulate");
    let run = run_garment(
        &*motion,
        seed,
        duration_s,
        &options.garment,
        &mut |chunk, g| {
            progress
                .set_position(chunk.t_host_ns.saturating_sub(sim_bus::tier1::BOOT_NS) / 1_000_000);
            if options.real_time {
                let due = std::time::Duration::from_nanos(chunk.t_host_ns);
                if let Some(wait) = due.checked_sub(wall.elapsed()) {
                    std::thread::sleep(wait);
                }
            }
            estimates.clear();
            pipeline.feed(chunk, &mut |e| estimates.push(*e))?;
            for e in &estimates {
                let i = e.sensor.index();
                if i >= bodies {
                    continue;
                }
                let truth = g.motion().body(i, e.t_ns as f64 * 1e-9);
                let q = to_quaternion(&truth.rotation);
                let true_limb = q * Vector3::x();
                if e.t_ns >= SCORE_FROM_NS {
                    if let Some(err) = fusion::metrics::error_angle(
                        e.limb,
                        [true_limb.x, true_limb.y, true_limb.z],
                    ) {
                        let d = f64::from(err.to_degrees());
                        let s = &mut scores[i];
                        s.sq += d * d;
                        s.max = s.max.max(d);
                        s.n += 1;
                        if true_limb.z.abs() > NEAR_VERTICAL_Z {
                            s.vertical_sq += d * d;
                            s.vertical_n += 1;
                        }
                    }
                }
                record_truth(
                    &mut pipeline,
                    &placed[i],
                    e.t_ns,
                    q,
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
    pipeline.finish()?;
    let segments = placed
        .iter()
        .zip(&scores)
        .map(|(p, s)| SegmentAccuracy {
            sensor: p.id.get(),
            segment: segment_name(p.segment),
            samples: s.n,
            rms_deg: rms(s.sq, s.n),
            max_deg: s.max,
            vertical_samples: s.vertical_n,
            vertical_rms_deg: rms(s.vertical_sq, s.vertical_n),
            other_rms_deg: rms(s.sq - s.vertical_sq, s.n - s.vertical_n),
        })
        .collect();
    Ok(SimSummary {
        motion: motion_name.to_string(),
        seed,
        filter: filter_name,
        duration_s,
        calibrated_sensors,
        ideal_sensors: options.garment.ideal_sensors,
        segments,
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
        out,
    })
}

/// Group timestamped UART bytes into reads: a new read starts after a gap of
/// [`READ_GAP_NS`]; a read is stamped with its last byte's time.
fn serial_reads(bytes: &[(u64, u8)]) -> Vec<Chunk> {
    let mut out: Vec<Chunk> = Vec::new();
    let mut last_t = None;
    for &(t, b) in bytes {
        match (out.last_mut(), last_t) {
            (Some(c), Some(lt)) if t.saturating_sub(lt) < READ_GAP_NS && c.bytes.len() < 4096 => {
                c.bytes.push(b);
                c.t_host_ns = t;
            }
            _ => out.push(Chunk {
                source: 0,
                t_host_ns: t,
                bytes: vec![b],
            }),
        }
        last_t = Some(t);
    }
    out
}

fn record_truth(
    pipeline: &mut Pipeline,
    placement: &SensorPlacement,
    t_ns: u64,
    segment_q: UnitQuaternion<f32>,
    truth_segments: &mut [Option<UnitQuaternion<f32>>; 9],
    body: &Body,
) -> Result<()> {
    let Some(r) = pipeline.recorder_mut() else {
        return Ok(());
    };
    let board_q = segment_q * placement.board_to_segment;
    let hpr = fusion::angles::quaternion_to_hpr(&board_q);
    let limb = segment_q * Vector3::x();
    let id = placement.id.get();
    let channel = r.channel(&topics::truth_orientation(id), crate::schemas::ORIENTATION)?;
    r.orientation(
        channel,
        &OrientationMsg {
            timestamp: Time::from_ns(t_ns),
            sensor: id,
            segment: segment_name(placement.segment),
            filter: "truth",
            orientation: Quat::from(board_q),
            heading_deg: hpr.heading.to_degrees(),
            pitch_deg: hpr.pitch.to_degrees(),
            roll_deg: hpr.roll.to_degrees(),
            frame: frame_name(protocol::CompassFrame::Level),
            limb: Vec3::from([limb.x, limb.y, limb.z]),
        },
    )?;
    truth_segments[placement.segment.index()] = Some(segment_q);
    if placement.segment == Segment::Torso || placement.id.get() == 0 {
        let frame = body_frame(body, truth_segments);
        r.body(
            t_ns,
            &frame,
            topics::TRUTH_SCENE,
            topics::TRUTH_TF,
            "truth/",
            [0.2, 0.9, 0.3, 0.6],
        )?;
    }
    Ok(())
}

/// What [`calibrate_garment`] leaves: the calibration file's contents, and the boards'
/// HMC6343 EEPROMs holding their new hard-iron offsets (the parts keep them; a later run
/// powers its parts up with them through [`GarmentOptions::compass_eeproms`]).
#[derive(Debug, Clone, PartialEq)]
pub struct GarmentCalibration {
    /// Accelerometer, gyro and compass-misalignment fits per board.
    pub set: fusion::calibration::CalibrationSet,
    /// The compasses' EEPROMs after their hard-iron calibration.
    pub compass_eeproms: CompassEeproms,
}

/// Margin after the jig's last turn before the firmware ends the hard-iron calibration, s
/// (the jig is holding still then).
const HARD_IRON_EXIT_MARGIN_S: f64 = 1.0;

/// The simulated garment of `seed` calibrated as the thesis prescribes (sec. 3.4, 5.4):
/// 1. the HMC6343s' hard-iron user calibration (sec. 3.4.3): every node runs it from boot
///    (`NodeConfig::hard_iron_calibration_ms`) while sim-bus' `HardIronTurns` jig gives the
///    datasheet's two steady turns, and the parts store their offsets;
/// 2. with those EEPROMs, the calibration-poses jig recorded to `poses` (with `config`'s
///    placements and filter, which the fits do not use);
/// 3. every board's accelerometer (6 parameters), gyro zero rates and compass misalignment
///    fitted by `tier2 calibrate` with its defaults, in that order (the compass fit uses the
///    accelerometer's), into a fresh `file`.
///
/// `ideal_sensors` as for [`GarmentOptions`].
pub fn calibrate_garment(
    seed: u64,
    config: &SuitConfig,
    poses: &std::path::Path,
    file: &std::path::Path,
    ideal_sensors: bool,
) -> Result<GarmentCalibration> {
    use crate::commands::calibrate::{calibrate, CalibrateKind, CalibrateOptions};
    let turns = sim_bus::hard_iron_turns::HardIronTurns::default();
    // The nodes enter calibration at boot (after the compass' 500 ms reset), before the first
    // turn starts; they leave it in the still hold after the last.
    let (first, last) = turns.turns_window();
    if sim_bus::tier1::BOOT_NS as f64 * 1e-9 >= first {
        bail!("the hard-iron jig starts turning before the boards have booted");
    }
    let exit_s = last + HARD_IRON_EXIT_MARGIN_S;
    let hard_iron = GarmentOptions {
        ideal_sensors,
        hard_iron_calibration_ms: (exit_s * 1e3) as u32,
        ..GarmentOptions::default()
    };
    let run = run_garment(&turns, seed, turns.duration(), &hard_iron, &mut |_, _| {
        Ok(())
    })
    .context("the hard-iron calibration run")?;
    let compass_eeproms = run.compass_eeproms;

    let motion = sim_bus::calibration_poses::CalibrationPoses::default();
    let recorder = Recorder::create(poses)?;
    let options = SimOptions {
        config: Some(config.clone()),
        garment: GarmentOptions {
            ideal_sensors,
            compass_eeproms: Some(compass_eeproms),
            ..GarmentOptions::default()
        },
        ..SimOptions::default()
    };
    simulate(
        "calibration-poses",
        seed,
        motion.duration(),
        options,
        Some(recorder),
    )?;
    match std::fs::remove_file(file) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(e).with_context(|| format!("removing the old {}", file.display())),
    }
    for sensor in 0..motion.body_count().min(9) as u8 {
        for kind in [
            CalibrateKind::Accel,
            CalibrateKind::Gyro,
            CalibrateKind::Compass,
        ] {
            calibrate(&CalibrateOptions::new(
                kind,
                poses.to_path_buf(),
                sensor,
                file.to_path_buf(),
            ))
            .with_context(|| format!("calibrating sensor {sensor} ({kind:?}) for --calibrated"))?;
        }
    }
    let text = std::fs::read_to_string(file)
        .with_context(|| format!("reading back {}", file.display()))?;
    let set = toml::from_str(&text).with_context(|| format!("parsing {}", file.display()))?;
    Ok(GarmentCalibration {
        set,
        compass_eeproms,
    })
}

/// `tier2 simulate` from the command line: run, then print the table (or the JSON).
pub fn simulate_command(args: &SimulateArgs) -> Result<()> {
    if args.motion == "list" {
        for (name, what) in MOTIONS {
            crate::outln!("{name:<18} {what}")?;
        }
        return Ok(());
    }
    let mut config = match &args.config {
        Some(p) => Some(SuitConfig::load(p)?),
        None => None,
    };
    let mut calibration_note = None;
    let mut compass_eeproms = None;
    if args.calibrated {
        let poses = args.out.with_extension("poses.mcap");
        let file = args.out.with_extension("calib.toml");
        let mut c = config.unwrap_or_default();
        let calibration = calibrate_garment(args.seed, &c, &poses, &file, args.ideal_sensors)?;
        c.calibration = calibration.set;
        compass_eeproms = Some(calibration.compass_eeproms);
        calibration_note = Some(format!(
            "calibrated on {} (seed {}), calibration in {}",
            poses.display(),
            args.seed,
            file.display()
        ));
        config = Some(c);
    }
    let filter = match &args.filter {
        Some(name) => Some(FilterChoice::by_name(name).with_context(|| {
            format!(
                "unknown filter {name:?}; expected one of {}",
                FilterChoice::NAMES.join(", ")
            )
        })?),
        None => None,
    };
    let mut recorder = Recorder::create(&args.out)?;
    let live = crate::live::LiveServer::serve_recording(
        args.live.as_deref(),
        args.live_allow_remote,
        &mut recorder,
    )?;
    let options = SimOptions {
        config,
        filter,
        real_time: live.is_some(),
        garment: GarmentOptions {
            ideal_sensors: args.ideal_sensors,
            compass_eeproms,
            ..GarmentOptions::default()
        },
    };
    let s = simulate(
        &args.motion,
        args.seed,
        args.duration,
        options,
        Some(recorder),
    )?;
    if args.json {
        crate::outln!("{}", serde_json::to_string(&s)?)?;
        return Ok(());
    }
    crate::outln!(
        "{} s of `{}` (seed {}), filter `{}`, recorded to {}",
        s.duration_s,
        s.motion,
        s.seed,
        s.filter,
        s.out
    )?;
    if let Some(note) = calibration_note {
        crate::outln!("{note}")?;
    }
    crate::outln!(
        "{:<3} {:<16} {:>8} {:>9} {:>9}   {:>8} {:>6} {:>6}",
        "id",
        "segment",
        "samples",
        "rms (°)",
        "max (°)",
        "vert. n",
        "rms",
        "other"
    )?;
    for seg in &s.segments {
        let angle = |v: f64| {
            if v.is_finite() {
                format!("{v:>6.2}")
            } else {
                format!("{:>6}", "-")
            }
        };
        let vertical = format!(
            "{:>8} {} {}",
            seg.vertical_samples,
            angle(seg.vertical_rms_deg),
            angle(seg.other_rms_deg)
        );
        crate::outln!(
            "{:<3} {:<16} {:>8} {:>9.2} {:>9.2}   {vertical}",
            seg.sensor,
            seg.segment,
            seg.samples,
            seg.rms_deg,
            seg.max_deg
        )?;
    }
    crate::outln!(
        "vert.: estimates while the true limb was within 15° of straight up or down, rms over \
         them and over the others"
    )?;
    let p = &s.packets;
    crate::outln!(
        "link: {} bytes, {} frames decoded, {} rejected ({} CRC), {} lost, bridge overflow {} B",
        p.bytes,
        p.frames_accepted,
        p.frames_rejected,
        p.crc_errors,
        p.lost,
        p.bridge_overflow_bytes
    )?;
    Ok(())
}
