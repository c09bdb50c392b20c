//! `tier2 simulate --body`: the body a mocap user gets, scored against truth. The garment of
//! the seed (its boards, its crooked mounts with `--mounting random`, its wearer with
//! `--wearer-height`) first performs the body calibration script (sim-bus `body_poses`: N-pose,
//! T-pose, bow, arm and leg movements); the boards' rotations to their segments are found from
//! it by `fusion::body::alignment` in three stages; then the motion runs on the same boards and
//! the ISB joint angles of each stage's segments are scored against the truth's, and (on the
//! walk) the pelvis placed from the legs (`fusion::body::root`) against the true pelvis.

use anyhow::{Context, Result};
use fusion::body::alignment::{self, segment_axes};
use fusion::body::{JointAngles, Segment};
use fusion::body::{PerSegment, SEGMENT_COUNT};
use nalgebra::{UnitQuaternion, Vector3};
use serde::Serialize;
use sim_bus::body_poses::{BodyCalibrationPoses, WINDOWS};
use sim_bus::exercises::Exercises;
use sim_bus::mounting::{MountingSpec, SlipSpec, Slipping};
use sim_bus::truth::{BodyState, Motion, Mount};
use sim_bus::walk::Walk;
use sim_bus::wearer::Wearer;
use sim_bus::{Garment, GarmentConfig};

use super::joint_errors::{JointAngleErrors, Sums};
use super::root_score::{RootScore, RootScorer, SHINS};
use super::wobble::{heel_strikes, Wobble};
use super::{run_garment, to_quaternion, GarmentOptions, MotionChoice};
use tier2_pipeline::config::{SensorPlacement, SuitConfig};
use tier2_pipeline::Pipeline;
use tier2_tools::calibrate::body::{rate_at, rates, Track};

/// How boards sit on their segments (`--mounting`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum MountingChoice {
    /// Square on the segment, as sewn by the book (the thesis' garment; also `square`).
    #[default]
    #[value(alias = "square")]
    Nominal,
    /// Turned by up to 30° about a random axis and shifted by up to 4 cm, drawn from the seed.
    Random,
    /// As `random`, and slipping on the segments after the body calibration, each board at a
    /// rate up to 3°/min about a random axis (sim-bus `Slipping`).
    RandomSlipping,
    /// As `random`, and each board ringing on its soft tissue after every heel strike of the
    /// walk (damped 15 Hz turns of 0.3–1.8°, [`super::wobble`]); other motions as `random`.
    RandomWobbling,
}

/// The wearer and the mounts (`--wearer-height`, `--mounting`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BodyOptions {
    /// How the boards sit.
    pub mounting: MountingChoice,
    /// A wearer of this stature with proportions drawn from the seed; `None`: the default
    /// skeleton (1.75 m, the motions' own).
    pub wearer_height_m: Option<f64>,
}

/// A boxed motion with crooked mounts (sim-bus [`MountingSpec::draw`]), slipping if asked
/// ([`Slipping`]'s carrier: the segment turned by the slip).
struct MountedBox {
    inner: Box<dyn Motion>,
    seed: u64,
    spec: MountingSpec,
    slip: Option<SlipSpec>,
    wobble: Option<Wobble>,
}

impl Motion for MountedBox {
    fn body_count(&self) -> usize {
        self.inner.body_count()
    }
    fn body(&self, body: usize, t: f64) -> BodyState {
        let s = match self.slip {
            Some(spec) => Slipping {
                motion: &*self.inner,
                seed: self.seed,
                spec,
            }
            .body(body, t),
            None => self.inner.body(body, t),
        };
        match &self.wobble {
            Some(w) => w.apply(body, t, s),
            None => s,
        }
    }
    fn default_mount(&self, body: usize) -> Mount {
        self.spec
            .draw(self.seed, body, self.inner.default_mount(body))
    }
    fn duration(&self) -> f64 {
        self.inner.duration()
    }
}

impl BodyOptions {
    /// The wearer, if one is asked for.
    pub fn wearer(&self, seed: u64) -> Option<Wearer> {
        self.wearer_height_m.map(|h| Wearer::drawn(seed, h))
    }

    /// The motion of `choice` on this wearer with these mounts (`None` for `list`).
    pub fn motion(&self, choice: MotionChoice, seed: u64) -> Option<Box<dyn Motion>> {
        let wearer = self.wearer(seed);
        let w = wearer.unwrap_or_else(|| Wearer::mean(1.75));
        let mut strikes = Vec::new();
        let inner: Box<dyn Motion> = match (choice, wearer) {
            (MotionChoice::Walk, _) => {
                let walk = Walk::for_wearer(&w);
                if self.mounting == MountingChoice::RandomWobbling {
                    strikes = heel_strikes(&walk, walk.duration());
                }
                Box::new(walk)
            }
            (MotionChoice::BodyCalibration, _) => Box::new(BodyCalibrationPoses::for_wearer(&w)),
            (MotionChoice::Exercises, _) => Box::new(Exercises::for_wearer(&w)),
            (MotionChoice::Natural, Some(w)) => Box::new(sim_bus::motions::FullBodySequence {
                skeleton: w.skeleton(),
                ..Default::default()
            }),
            (MotionChoice::Still, Some(w)) => Box::new(sim_bus::motions::StillPose {
                skeleton: w.skeleton(),
                ..Default::default()
            }),
            (MotionChoice::Fast, Some(w)) => Box::new(sim_bus::motions::FastSequence {
                skeleton: w.skeleton(),
                ..Default::default()
            }),
            _ => choice.motion()?,
        };
        let slip = (self.mounting == MountingChoice::RandomSlipping
            && choice != MotionChoice::BodyCalibration)
            .then(SlipSpec::default);
        Some(match self.mounting {
            MountingChoice::Nominal => inner,
            MountingChoice::Random
            | MountingChoice::RandomSlipping
            | MountingChoice::RandomWobbling => Box::new(MountedBox {
                inner,
                seed,
                spec: MountingSpec::default(),
                slip,
                wobble: (!strikes.is_empty()).then_some(Wobble { strikes, seed }),
            }),
        })
    }

    /// The true segments of `choice` (the boards' slip taken out).
    pub fn truth(&self, choice: MotionChoice, seed: u64) -> Option<Box<dyn Motion>> {
        BodyOptions {
            mounting: match self.mounting {
                MountingChoice::RandomSlipping | MountingChoice::RandomWobbling => {
                    MountingChoice::Random
                }
                m => m,
            },
            ..*self
        }
        .motion(choice, seed)
    }
}

/// One board's estimates over a run: time (s) and board orientation.
/// `config` with sensor `i` on segment `i` and every board assumed square on it: the
/// simulations read the boards' own orientations and align them themselves.
pub fn square_placements(config: &SuitConfig) -> SuitConfig {
    let mut cfg = config.clone();
    cfg.sensors = (0..9)
        .map(|i| SensorPlacement {
            id: protocol::SensorId::from_nibble(i as u8),
            segment: Segment::ALL[i],
            board_to_segment: UnitQuaternion::identity(),
        })
        .collect();
    cfg
}

/// Run `motion` through the pipeline with square placements; every sensor's estimates.
fn track(
    motion: &dyn Motion,
    seed: u64,
    duration_s: f64,
    garment: &GarmentOptions,
    config: &SuitConfig,
    mut on_tick: impl FnMut(&PerSegment<Option<(f64, UnitQuaternion<f32>)>>, &dyn Motion),
) -> Result<PerSegment<Track>> {
    let mut pipeline = Pipeline::new(square_placements(config), 1);
    let mut tracks: PerSegment<Track> = Default::default();
    let mut latest: PerSegment<Option<(f64, UnitQuaternion<f32>)>> = [None; SEGMENT_COUNT];
    let mut estimates = Vec::new();
    run_garment(motion, seed, duration_s, garment, &mut |chunk, _| {
        estimates.clear();
        pipeline.feed(
            chunk,
            &mut tier2_pipeline::OnEstimate(|e: &tier2_pipeline::tracker::Estimate| {
                estimates.push(*e)
            }),
        )?;
        for e in &estimates {
            let i = e.sensor.index();
            if i < 9 {
                let s = (e.t_ns as f64 * 1e-9, e.board);
                tracks[i].push(s);
                latest[i] = Some(s);
                if i == 0 {
                    on_tick(&latest, motion);
                }
            }
        }
        Ok(())
    })?;
    Ok(tracks)
}

/// Motion time (s) of a pipeline time: both count from the garment's power-up.
fn motion_time(t: f64) -> f64 {
    t
}

fn in_window(t: f64, w: (f64, f64)) -> bool {
    let m = motion_time(t);
    m >= w.0 && m <= w.1
}

/// Mean gravity direction (up, board axes) and the middle orientation over a still window.
fn still(track: &Track, w: (f64, f64), seg: usize) -> Result<(Vector3<f32>, UnitQuaternion<f32>)> {
    let inside: Vec<UnitQuaternion<f32>> = track
        .iter()
        .filter(|s| in_window(s.0, w))
        .map(|s| s.1)
        .collect();
    let pose = fusion::body::alignment::still_pose(&inside)
        .with_context(|| format!("sensor {seg} reported nothing in the still window {w:?} s"))?;
    Ok((pose.up, pose.middle))
}

/// The alignments of each stage, `board_to_segment` by segment.
#[derive(Debug, Clone)]
pub struct Alignments {
    /// N-pose alone.
    pub npose: PerSegment<UnitQuaternion<f32>>,
    /// N-pose and T-pose.
    pub tpose: PerSegment<UnitQuaternion<f32>>,
    /// Plus the functional step (bow, elbow and knee hinge axes).
    pub functional: PerSegment<UnitQuaternion<f32>>,
}

/// Calibrate the garment on its wearer from its estimates over the body calibration script.
pub fn align(tracks: &PerSegment<Track>) -> Result<Alignments> {
    let mut up = [Vector3::zeros(); SEGMENT_COUNT];
    let mut boards = [UnitQuaternion::identity(); SEGMENT_COUNT];
    let mut up_t = [Vector3::zeros(); SEGMENT_COUNT];
    for i in 0..9 {
        (up[i], boards[i]) = still(&tracks[i], WINDOWS.npose, i)?;
        up_t[i] = still(&tracks[i], WINDOWS.tpose, i)?.0;
    }
    let npose = alignment::npose(&up, &boards)?;
    let tpose = alignment::tpose_arms(&npose, &up_t)?;
    let mut functional = tpose;
    let r: Vec<_> = tracks.iter().map(rates).collect();
    let bow: Vec<Vector3<f32>> = r[0]
        .iter()
        .filter(|s| in_window(s.0, WINDOWS.bow))
        .map(|s| s.1)
        .collect();
    let axis = alignment::principal_axis(&bow).context("the torso did not turn in the bow")?;
    functional[0] = alignment::with_y_axis(&tpose[0], axis, 0)?;
    let hinges = [
        (Segment::LeftUpperArm, Segment::LeftForearm, WINDOWS.arms),
        (Segment::RightUpperArm, Segment::RightForearm, WINDOWS.arms),
        (Segment::LeftThigh, Segment::LeftShin, WINDOWS.legs[0]),
        (Segment::RightThigh, Segment::RightShin, WINDOWS.legs[1]),
    ];
    for (p, d, w) in hinges {
        let (pi, di) = (p.index(), d.index());
        let pairs: Vec<[Vector3<f32>; 2]> = r[pi]
            .iter()
            .filter(|s| in_window(s.0, w))
            .filter_map(|s| Some([s.1, rate_at(&r[di], s.0)?]))
            .collect();
        let y = |q: &UnitQuaternion<f32>| segment_axes(q).column(1).into_owned();
        let (j1, j2, _rms) = alignment::hinge_axes(&pairs, y(&tpose[pi]), y(&tpose[di]))
            .with_context(|| format!("the hinge between {p:?} and {d:?}"))?;
        functional[pi] = alignment::with_y_axis(&tpose[pi], j1, pi)?;
        functional[di] = alignment::with_y_axis(&tpose[di], j2, di)?;
    }
    Ok(Alignments {
        npose,
        tpose,
        functional,
    })
}

/// The garment of `seed` calibrated on its wearer: each stage's alignment and the true
/// board-to-segment rotations of the simulated mounts, by segment.
pub fn calibrate_on_wearer(
    seed: u64,
    body: &BodyOptions,
    garment: &GarmentOptions,
    config: &SuitConfig,
) -> Result<(Alignments, PerSegment<UnitQuaternion<f32>>)> {
    let cal_motion = body
        .motion(MotionChoice::BodyCalibration, seed)
        .context("the calibration motion")?;
    let tracks = track(
        &*cal_motion,
        seed,
        cal_motion.duration(),
        garment,
        config,
        |_, _| {},
    )?;
    let a = align(&tracks).context("calibrating the garment on its wearer")?;
    let probe = Garment::new(&*cal_motion, GarmentConfig::<9>::new(seed));
    let mounts = core::array::from_fn(|i| {
        to_quaternion(&probe.board(i).map(|b| b.mount.rotation).unwrap_or_default())
    });
    Ok((a, mounts))
}

/// RMS errors of one stage's joint angles, degrees.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct StageScore {
    /// Stage name.
    pub stage: &'static str,
    /// Rotation between estimated and true `board_to_segment`, rms over the nine boards, °.
    pub mount_error_deg: f64,
    /// Largest of those, °.
    pub mount_error_max_deg: f64,
    /// The stage's joint angles against truth.
    #[serde(flatten)]
    pub joints: JointAngleErrors,
}

/// What `--body` reports.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct BodyReport {
    /// Wearer stature, m.
    pub wearer_height_m: f64,
    /// Mounting.
    pub mounting: &'static str,
    /// Per stage: uncalibrated, N-pose, N-pose + T-pose, + functional; then the functional
    /// figure split into "filters only" (estimated boards, true mounts) and "calibration only"
    /// (true boards, the functional alignment).
    pub stages: Vec<StageScore>,
    /// The pelvis from the legs with the functional alignment and proportions from stature.
    pub root: Option<RootScore>,
}

/// Joint angles are scored from this motion time on (the filters settle in the first second).
pub const BODY_SCORE_FROM_S: f64 = 2.0;

/// A body run: the motion, the garment and its wearer, and the garment's calibration on its
/// wearer, found once ([`BodyRun::calibration`]) for everything that scores the run.
pub struct BodyRun {
    /// The motion.
    pub choice: MotionChoice,
    /// Seed of the garment, the wearer and the mounts.
    pub seed: u64,
    /// Simulated seconds.
    pub duration_s: f64,
    /// The wearer and the mounts.
    pub body: BodyOptions,
    /// How the garment is built.
    pub garment: GarmentOptions,
    /// The suit configuration (filter, sensor calibrations).
    pub config: SuitConfig,
    calibrated: std::cell::OnceCell<Calibrated>,
}

/// A garment calibrated on its wearer: each stage's alignment and the true mounts, by segment.
pub type Calibrated = (Alignments, PerSegment<UnitQuaternion<f32>>);

impl BodyRun {
    /// A run of `choice` on the garment of `seed`.
    pub fn new(
        choice: MotionChoice,
        seed: u64,
        duration_s: f64,
        body: BodyOptions,
        garment: GarmentOptions,
        config: SuitConfig,
    ) -> BodyRun {
        BodyRun {
            choice,
            seed,
            duration_s,
            body,
            garment,
            config,
            calibrated: std::cell::OnceCell::new(),
        }
    }

    /// [`calibrate_on_wearer`] for this garment, run once.
    pub fn calibration(&self) -> Result<&Calibrated> {
        if let Some(c) = self.calibrated.get() {
            return Ok(c);
        }
        let c = calibrate_on_wearer(self.seed, &self.body, &self.garment, &self.config)?;
        Ok(self.calibrated.get_or_init(|| c))
    }

    /// The calibration and the motion, which `what` needs whole-body (nine segments).
    pub fn calibrated_motion(&self, what: &str) -> Result<(&Calibrated, Box<dyn Motion>)> {
        let calibration = self.calibration()?;
        let motion = self
            .body
            .motion(self.choice, self.seed)
            .context("`list` is not a motion")?;
        if motion.body_count() < 9 {
            anyhow::bail!("{what} needs a whole-body motion (nine segments)");
        }
        Ok((calibration, motion))
    }
}

/// Calibrate the garment of `run` on its wearer, run its motion on it, score the body.
pub fn body_report(run: &BodyRun) -> Result<BodyReport> {
    let BodyRun {
        choice,
        seed,
        duration_s,
        body,
        garment,
        config,
        ..
    } = run;
    let (choice, seed, duration_s) = (*choice, *seed, *duration_s);
    let wearer = body.wearer(seed).unwrap_or_else(|| Wearer::mean(1.75));
    let ((a, true_mounts), motion) = run.calibrated_motion("--body")?;
    let (a, true_mounts) = (a.clone(), *true_mounts);
    let segments_truth = body.truth(choice, seed).context("`list` is not a motion")?;
    let stages: [(&'static str, PerSegment<UnitQuaternion<f32>>); 4] = [
        ("uncalibrated", [UnitQuaternion::identity(); SEGMENT_COUNT]),
        ("N-pose", a.npose),
        ("N-pose + T-pose", a.tpose),
        ("+ functional", a.functional),
    ];
    let mut root = RootScorer::new(choice, &wearer);
    let mut sums = [Sums::default(); 4];
    // The split of the calibrated figure: the filters' boards with the true mounts (what the
    // orientation filters leave), and the true boards with the functional alignment (what the
    // calibration and the joint-angle code leave).
    let mut split = [Sums::default(); 2];
    track(&*motion, seed, duration_s, garment, config, |latest, m| {
        let Some(all) = latest.iter().copied().collect::<Option<Vec<_>>>() else {
            return;
        };
        let t_torso = motion_time(all[0].0);
        let truth: PerSegment<UnitQuaternion<f32>> = core::array::from_fn(|i| {
            to_quaternion(&segments_truth.body(i, motion_time(all[i].0)).rotation)
        });
        // The bodies the boards sit on: the segments, turned by any slip.
        let carriers: PerSegment<UnitQuaternion<f32>> =
            core::array::from_fn(|i| to_quaternion(&m.body(i, motion_time(all[i].0)).rotation));
        let true_angles = JointAngles::from_segments(&truth);
        let seg = |b2s: &PerSegment<UnitQuaternion<f32>>| -> PerSegment<UnitQuaternion<f32>> {
            core::array::from_fn(|i| all[i].1 * b2s[i].inverse())
        };
        if t_torso >= BODY_SCORE_FROM_S {
            for (k, (_, b2s)) in stages.iter().enumerate() {
                sums[k].add(&JointAngles::from_segments(&seg(b2s)), &true_angles);
            }
            split[0].add(
                &JointAngles::from_segments(&seg(&true_mounts)),
                &true_angles,
            );
            let true_boards: PerSegment<UnitQuaternion<f32>> =
                core::array::from_fn(|i| carriers[i] * true_mounts[i] * a.functional[i].inverse());
            split[1].add(&JointAngles::from_segments(&true_boards), &true_angles);
        }
        let Some(root) = &mut root else { return };
        let p = segments_truth.body(0, t_torso).position;
        root.add(
            t_torso,
            &seg(&a.functional),
            SHINS.map(|s| all[s.index()]),
            Vector3::new(p.x, p.y, p.z),
        );
    })?;
    let mount_error = |b2s: &PerSegment<UnitQuaternion<f32>>| {
        let e: Vec<f64> = (0..9)
            .map(|i| f64::from(b2s[i].angle_to(&true_mounts[i]).to_degrees()))
            .collect();
        (
            (e.iter().map(|v| v * v).sum::<f64>() / 9.0).sqrt(),
            e.iter().cloned().fold(0.0, f64::max),
        )
    };
    let split_rows = [
        ("filters only", true_mounts, split[0]),
        ("calibration only", a.functional, split[1]),
    ];
    let stages = stages
        .iter()
        .zip(sums)
        .map(|((name, b2s), s)| (*name, *b2s, s))
        .chain(split_rows)
        .map(|(name, b2s, s)| {
            let (rms, max) = mount_error(&b2s);
            StageScore {
                stage: name,
                mount_error_deg: rms,
                mount_error_max_deg: max,
                joints: s.errors(),
            }
        })
        .collect();
    Ok(BodyReport {
        wearer_height_m: wearer.height_m,
        mounting: match body.mounting {
            MountingChoice::Nominal => "nominal",
            MountingChoice::Random => "random (up to 30°)",
            MountingChoice::RandomSlipping => "random (up to 30°), slipping (up to 3°/min)",
            MountingChoice::RandomWobbling => {
                "random (up to 30°), soft-tissue wobble after heel strikes"
            }
        },
        stages,
        root: root.map(|r| r.score()),
    })
}

impl BodyReport {
    /// The table `tier2 simulate --body` prints.
    pub fn table(&self) -> String {
        use std::fmt::Write as _;
        let mut t = String::new();
        writeln!(
            t,
            "body: wearer {:.2} m, mounting {}; joint-angle rms error (°) against truth, ISB",
            self.wearer_height_m, self.mounting
        )
        .ok();
        writeln!(
            t,
            "{:<16} {:>10} {:>8} {:>6} {:>6} {:>6} {:>9} {:>7}",
            "alignment", "mount rms", "max", "knee", "hip", "elbow", "shoulder", "torso"
        )
        .ok();
        for s in &self.stages {
            let j = &s.joints;
            writeln!(
                t,
                "{:<16} {:>10.2} {:>8.2} {:>6.2} {:>6.2} {:>6.2} {:>9.2} {:>7.2}",
                s.stage,
                s.mount_error_deg,
                s.mount_error_max_deg,
                j.knee_flexion_deg,
                j.hip_flexion_deg,
                j.elbow_flexion_deg,
                j.shoulder_elevation_deg,
                j.torso_inclination_deg
            )
            .ok();
        }
        writeln!(
            t,
            "(knee, hip, elbow: flexion; shoulder: elevation; torso: inclination; mount: board-to-segment rotation error)"
        )
        .ok();
        if let Some(r) = &self.root {
            writeln!(
                t,
                "root: {:.1} m walked, pelvis off by {:.3} m at the end ({:.2} % of the distance), {:.3} m at most; \
                 stance ankles {:.3} m rms off the floor ({:.3} max); pelvis height {:.3} m rms; {} steps",
                r.distance_m,
                r.final_error_m,
                r.drift_percent,
                r.max_error_m,
                r.stance_floor_rms_m,
                r.stance_floor_max_m,
                r.pelvis_height_rms_m,
                r.steps
            )
            .ok();
        }
        t
    }
}
