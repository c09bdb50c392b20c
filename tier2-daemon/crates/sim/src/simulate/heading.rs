//! `tier2 simulate --body --heading MODE,...` and `--magnetic indoor` (issue 17): the garment in
//! an indoor magnetic field (sim-bus `indoor_field`: steel in the floor and furniture along the
//! walk, a phone in the right front pocket), and the figure's headings kept three ways
//! (`fusion::body::heading`): each board's own compass, the torso's compass with the limbs
//! carried through their joints, and no compass at all. All modes see the same simulated run
//! (same boards, same filters); each is scored against truth after the garment's calibration on
//! its wearer (`body::BodyRun::calibration`, its functional stage).

use anyhow::{Context, Result};
use fusion::body::heading::{
    twist_about_vertical, BoardSites, HeadingKeeper, HeadingMode, KEEPER_JOINTS,
};
use fusion::body::{BodyDimensions, JointAngles, Segment};
use fusion::body::{PerSegment, SEGMENT_COUNT};
use nalgebra::{UnitQuaternion, Vector3};
use serde::Serialize;
use sim_bus::indoor_field::IndoorField;
use sim_bus::wearer::Wearer;

use super::body::{BodyRun, BODY_SCORE_FROM_S};
use super::root_score::{RootScore, RootScorer, SHINS};
use super::{run_garment, to_quaternion};
use tier2_pipeline::headings::TickAssembler;
use tier2_pipeline::Pipeline;

/// The magnetic environment of the simulated garment (`--magnetic`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum MagneticChoice {
    /// The earth's field alone (50 µT, 65° dip).
    #[default]
    Clean,
    /// Indoors: steel in the floor and furniture along the walk, a phone in the right front
    /// pocket, drawn from the seed.
    Indoor,
}

impl MagneticChoice {
    /// The indoor sources for `seed`, if any.
    pub fn indoor(self, seed: u64) -> Option<IndoorField> {
        match self {
            MagneticChoice::Clean => None,
            MagneticChoice::Indoor => Some(IndoorField::drawn(seed)),
        }
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        match self {
            MagneticChoice::Clean => "clean",
            MagneticChoice::Indoor => "indoor",
        }
    }
}

/// Where the figure's headings come from (`--heading`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum HeadingChoice {
    /// Each board's own compass (the filters as they are).
    Compass,
    /// The torso's compass; each limb's heading carried from its parent through the joint.
    Joints,
    /// No compass: the torso's gyro and the joints (the absolute heading drifts).
    NoCompass,
}

impl HeadingChoice {
    /// The fusion mode.
    pub fn mode(self) -> HeadingMode {
        match self {
            HeadingChoice::Compass => HeadingMode::Compass,
            HeadingChoice::Joints => HeadingMode::Joints,
            HeadingChoice::NoCompass => HeadingMode::NoCompass,
        }
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        match self {
            HeadingChoice::Compass => "compass",
            HeadingChoice::Joints => "joints",
            HeadingChoice::NoCompass => "no-compass",
        }
    }
}

/// One mode's errors against truth, degrees (RMS from [`BODY_SCORE_FROM_S`] on).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct HeadingScore {
    /// The mode.
    pub heading: &'static str,
    /// Heading error (rotation about the vertical between estimated and true segment) per
    /// segment, by `Segment::index`.
    pub segment_heading_deg: Vec<(&'static str, f64)>,
    /// RMS of the limbs' heading errors relative to the torso's (how far the limbs turn away
    /// from the figure), over the eight limbs.
    pub limb_relative_heading_deg: f64,
    /// Knee flexion, both knees.
    pub knee_flexion_deg: f64,
    /// Hip flexion.
    pub hip_flexion_deg: f64,
    /// Hip internal/external rotation.
    pub hip_rotation_deg: f64,
    /// Elbow flexion.
    pub elbow_flexion_deg: f64,
    /// Shoulder elevation.
    pub shoulder_elevation_deg: f64,
    /// Shoulder plane of elevation (turning the arm about the vertical changes it).
    pub shoulder_plane_deg: f64,
    /// The motions with feet on the floor: the pelvis the legs of this mode's figure place,
    /// against the true pelvis (a heading error turns the steps: the root drifts).
    pub root: Option<RootScore>,
}

/// What `--heading` reports.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct HeadingReport {
    /// Magnetic environment.
    pub magnetic: &'static str,
    /// Per mode.
    pub modes: Vec<HeadingScore>,
}

const ANGLES: usize = 6;

#[derive(Clone)]
struct Sums {
    heading: PerSegment<f64>,
    relative: f64,
    angles: [f64; ANGLES],
    n: u64,
}

fn wrapped_deg(a: f32, b: f32) -> f64 {
    let d = f64::from((a - b).to_degrees());
    (d + 180.0).rem_euclid(360.0) - 180.0
}

/// Signed heading of `q` (its twist about the vertical), degrees.
fn heading_deg(q: &UnitQuaternion<f32>) -> f64 {
    let t = twist_about_vertical(q);
    let d = f64::from(2.0 * t.k.atan2(t.w)).to_degrees();
    (d + 180.0).rem_euclid(360.0) - 180.0
}

impl Sums {
    fn new() -> Sums {
        Sums {
            heading: [0.0; SEGMENT_COUNT],
            relative: 0.0,
            angles: [0.0; ANGLES],
            n: 0,
        }
    }

    fn add(
        &mut self,
        est: &PerSegment<UnitQuaternion<f32>>,
        truth: &PerSegment<UnitQuaternion<f32>>,
    ) {
        let h: PerSegment<f64> =
            core::array::from_fn(|i| heading_deg(&(est[i] * truth[i].inverse())));
        for (sum, v) in self.heading.iter_mut().zip(&h) {
            *sum += v * v;
        }
        for v in &h[1..] {
            let r = (v - h[0] + 180.0).rem_euclid(360.0) - 180.0;
            self.relative += r * r / 8.0;
        }
        let (e, t) = (
            JointAngles::from_segments(est),
            JointAngles::from_segments(truth),
        );
        for k in 0..2 {
            let d = [
                wrapped_deg(e.knees[k].flexion, t.knees[k].flexion),
                wrapped_deg(e.hips[k].flexion, t.hips[k].flexion),
                wrapped_deg(e.hips[k].rotation, t.hips[k].rotation),
                wrapped_deg(e.elbows[k].flexion, t.elbows[k].flexion),
                wrapped_deg(e.shoulders[k].elevation, t.shoulders[k].elevation),
                wrapped_deg(
                    e.shoulders[k].plane_of_elevation,
                    t.shoulders[k].plane_of_elevation,
                ),
            ];
            for (s, v) in self.angles.iter_mut().zip(d) {
                *s += v * v / 2.0;
            }
        }
        self.n += 1;
    }

    fn score(&self, heading: &'static str, root: Option<RootScore>) -> HeadingScore {
        let rms = |s: f64| (s / self.n.max(1) as f64).sqrt();
        HeadingScore {
            heading,
            segment_heading_deg: Segment::ALL
                .iter()
                .map(|s| (s.name(), rms(self.heading[s.index()])))
                .collect(),
            limb_relative_heading_deg: rms(self.relative),
            knee_flexion_deg: rms(self.angles[0]),
            hip_flexion_deg: rms(self.angles[1]),
            hip_rotation_deg: rms(self.angles[2]),
            elbow_flexion_deg: rms(self.angles[3]),
            shoulder_elevation_deg: rms(self.angles[4]),
            shoulder_plane_deg: rms(self.angles[5]),
            root,
        }
    }
}

/// The boards' filters settle this long before the keepers take samples.
const START_S: f64 = 0.5;
/// Then the wearer stands still this long (the motions start standing): the gyro offsets.
const STILL_START_S: f64 = 1.5;

/// Calibrate the garment of `run` on its wearer, run its motion on it in its garment's field,
/// and score the figure's headings in each of `modes`.
pub fn heading_report(run: &BodyRun, modes: &[HeadingChoice]) -> Result<HeadingReport> {
    let BodyRun {
        seed,
        duration_s,
        body,
        garment,
        config,
        ..
    } = run;
    let (seed, duration_s) = (*seed, *duration_s);
    let ((a, _), motion) = run.calibrated_motion("--heading")?;
    let b2s = a.functional;
    // Lever arms from the figure of the wearer's stature and where the garment's boards are
    // sewn (sim-bus `Skeleton::default_mount`: the torso board at 3/4 of the torso, limb boards
    // mid-segment, on the surface), through the calibration's alignment.
    let wearer = body.wearer(seed).unwrap_or_else(|| Wearer::mean(1.75));
    let surface = wearer.skeleton().surface_offset.map(|v| v as f32);
    let sites = BoardSites {
        torso_along: 0.75,
        limb_along: 0.5,
        surface,
    };
    let dims = BodyDimensions::from_height(wearer.height_m as f32);
    let levers = Some(sites.lever_arms(&dims, &b2s));
    let mut keepers = modes
        .iter()
        .map(|m| HeadingKeeper::new(m.mode(), KEEPER_JOINTS, STILL_START_S as f32, levers))
        .collect::<Result<Vec<_>, _>>()
        .context("the joint estimators' configuration")?;
    let mut sums = vec![Sums::new(); modes.len()];
    let mut roots: Vec<Option<RootScorer>> = modes
        .iter()
        .map(|_| RootScorer::new(run.choice, &wearer))
        .collect();
    let truth_body = body
        .truth(run.choice, seed)
        .context("`list` is not a motion")?;
    // The boards' own filters only: the keepers here are the modes scored.
    let mut filters = super::body::square_placements(config);
    filters.heading = HeadingMode::Compass;
    let mut pipeline = Pipeline::new(filters, 1);
    let mut ticks = TickAssembler::default();
    let mut last_tick: Option<f64> = None;
    let mut estimates = Vec::new();
    let mut failure = None;
    run_garment(&*motion, seed, duration_s, garment, &mut |chunk, _| {
        estimates.clear();
        pipeline.feed(
            chunk,
            &mut tier2_pipeline::OnEstimate(|e: &tier2_pipeline::tracker::Estimate| {
                estimates.push(*e)
            }),
        )?;
        for e in &estimates {
            let Some((times, boards)) = ticks.push(e) else {
                continue;
            };
            let t = times[0] as f64 * 1e-9;
            if t < START_S {
                continue;
            }
            let dt = last_tick.map_or(1.0 / 60.0, |l| t - l);
            last_tick = Some(t);
            if !(dt > 0.0 && dt < 0.5) {
                continue;
            }
            let truth: PerSegment<UnitQuaternion<f32>> = core::array::from_fn(|k| {
                to_quaternion(&motion.body(k, times[k] as f64 * 1e-9).rotation)
            });
            // The true pelvis only where a root is scored (motions without a walk have none).
            let pelvis = roots
                .iter()
                .any(Option::is_some)
                .then(|| truth_body.body(0, t).position);
            for ((keeper, sum), root) in keepers.iter_mut().zip(sums.iter_mut()).zip(&mut roots) {
                match keeper.update(dt as f32, &boards) {
                    Ok(q) => {
                        let seg = core::array::from_fn(|k| q[k] * b2s[k].inverse());
                        if t >= BODY_SCORE_FROM_S {
                            sum.add(&seg, &truth);
                        }
                        if let (Some(root), Some(pelvis)) = (root, pelvis) {
                            let shin = |s: Segment| (times[s.index()] as f64 * 1e-9, q[s.index()]);
                            root.add(
                                t,
                                &seg,
                                SHINS.map(shin),
                                Vector3::new(pelvis.x, pelvis.y, pelvis.z),
                            );
                        }
                    }
                    Err(err) => failure = Some((t, err)),
                }
            }
        }
        Ok(())
    })?;
    if let Some((t, err)) = failure {
        anyhow::bail!("a joint estimator refused the boards' samples at {t:.3} s: {err}");
    }
    Ok(HeadingReport {
        magnetic: if garment.indoor.is_some() {
            "indoor"
        } else {
            "clean"
        },
        modes: modes
            .iter()
            .zip(&sums)
            .zip(&roots)
            .map(|((m, s), r)| s.score(m.name(), r.as_ref().map(RootScorer::score)))
            .collect(),
    })
}

impl HeadingReport {
    /// The table `tier2 simulate --body --heading ...` prints.
    pub fn table(&self) -> String {
        use std::fmt::Write as _;
        let mut t = String::new();
        writeln!(
            t,
            "headings ({} field): rms error (°) against truth, functional alignment",
            self.magnetic
        )
        .ok();
        write!(t, "{:<11}", "heading").ok();
        for (name, _) in self
            .modes
            .first()
            .map_or(&[][..], |m| &m.segment_heading_deg[..])
        {
            write!(t, " {:>7}", short(name)).ok();
        }
        let with_root = self.modes.iter().any(|m| m.root.is_some());
        write!(
            t,
            " {:>7} | {:>5} {:>5} {:>5} {:>5} {:>5} {:>5}",
            "limb/T", "knee", "hipF", "hipR", "elbow", "shEl", "shPl"
        )
        .ok();
        writeln!(t, "{}", if with_root { " | drift %" } else { "" }).ok();
        for m in &self.modes {
            write!(t, "{:<11}", m.heading).ok();
            for (_, v) in &m.segment_heading_deg {
                write!(t, " {v:>7.2}").ok();
            }
            write!(
                t,
                " {:>7.2} | {:>5.2} {:>5.2} {:>5.2} {:>5.2} {:>5.2} {:>5.2}",
                m.limb_relative_heading_deg,
                m.knee_flexion_deg,
                m.hip_flexion_deg,
                m.hip_rotation_deg,
                m.elbow_flexion_deg,
                m.shoulder_elevation_deg,
                m.shoulder_plane_deg
            )
            .ok();
            match &m.root {
                Some(r) => writeln!(t, " | {:>7.2}", r.drift_percent),
                None => writeln!(t),
            }
            .ok();
        }
        writeln!(
            t,
            "(per segment: heading error; limb/T: limbs' heading relative to the torso's; \
             knee, hipF, elbow: flexion; hipR: hip rotation; shEl, shPl: shoulder elevation and its plane; \
             drift: the pelvis placed from the legs, its final error per distance walked)"
        )
        .ok();
        t
    }
}

/// A column name for a segment.
fn short(name: &str) -> String {
    let mut s: String = name
        .split(['_', '-', ' '])
        .filter(|w| !w.is_empty())
        .map(|w| {
            let mut c = w.chars();
            c.next()
                .map(|f| f.to_ascii_uppercase())
                .into_iter()
                .chain(c.take(2))
                .collect::<String>()
        })
        .collect();
    s.truncate(7);
    s
}
