//! The thesis' ch. 5 results, each measured on its rig through the real firmware, the wire and
//! the daemon ([`RigRun`]) with the thesis filter, and returned as values (the tests assert on
//! them; [`super::Reproduction::render`] prints them).

use anyhow::{Context, Result};
use fusion::angles::{convert_frame, limb_vector};
use fusion::calibration::{AccelCalibration, MagnitudeStats};
use fusion::metrics::{error_angle, orientation_error};
use fusion::{HeadingPitchRoll, KalmanConfig, ThesisConfig};
use nalgebra::{Quaternion, UnitQuaternion};
use protocol::CompassFrame;
use sim_bus::math::{Hpr, Mat3};
use sim_bus::motions::{
    BikeWheelRig, HingedJointRig, OverTheTop, RigStep, Yardstick, YardstickTest,
};
use sim_bus::truth::Motion;

use super::poses::StillPoses;
use super::rig::RigRun;
use tier2_pipeline::config::FilterChoice;
use tier2_pipeline::tracker::Estimate;

/// Seeds of the rigs (one per table, as the thesis used one session per table).
const SEED_5_1: u64 = 51;
const SEED_5_2: u64 = 52;
const SEED_5_3: u64 = 53;
const SEED_5_4: u64 = 54;
const SEED_OVER_THE_TOP: u64 = 55;

/// One rig hold: the estimate at its end against the thesis' expectation and the truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoldError {
    /// Measured heading, pitch, roll in the level frame, degrees.
    pub measured_hpr_deg: [f64; 3],
    /// Measured limb vector (ENU).
    pub limb: [f32; 3],
    /// The thesis' expected vector: the start reading plus the nominal change.
    pub expected: [f32; 3],
    /// Error angle against that expectation, degrees.
    pub err_thesis_deg: f64,
    /// Error angle against the exact truth, degrees.
    pub err_truth_deg: f64,
}

/// Table 5.1: one sensor on the bike wheel pitched 0, ±30, ±60, ±90°.
#[derive(Debug, Clone, PartialEq)]
pub struct BikeWheel {
    /// Per hold: its nominal Δpitch (degrees) and errors.
    pub rows: Vec<(f64, HoldError)>,
    /// Worst error against the expectation over the pitched holds, degrees.
    pub worst_thesis_deg: f64,
    /// Worst error against truth, degrees.
    pub worst_truth_deg: f64,
}

/// Table 5.2: upper limb turned in heading, lower limb pitched on top of it.
#[derive(Debug, Clone, PartialEq)]
pub struct HingedJoint {
    /// Per hold: nominal Δheading, Δpitch (degrees), upper and lower errors.
    pub rows: Vec<(f64, f64, [HoldError; 2])>,
    /// Worst [against expectation, against truth] for the upper and the lower limb, degrees.
    pub worst: [[f64; 2]; 2],
}

/// Error statistics of one filter run against truth, degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorStats {
    /// RMS limb error angle.
    pub rms_deg: f64,
    /// Mean limb error angle.
    pub mean_deg: f64,
    /// Largest limb error angle.
    pub max_deg: f64,
    /// RMS total orientation error (BROAD's metric).
    pub total_rms_deg: f64,
    /// Estimates scored.
    pub samples: usize,
}

/// Sec. 5.3: the Kalman filter on and off on one yardstick test.
#[derive(Debug, Clone, PartialEq)]
pub struct KalmanEffect {
    /// The test.
    pub test: &'static str,
    /// With the Kalman filter.
    pub with_kalman: ErrorStats,
    /// Without it.
    pub without_kalman: ErrorStats,
}

impl KalmanEffect {
    /// How much the Kalman filter changes the limb RMS, %.
    pub fn change_pct(&self) -> f64 {
        100.0 * (self.with_kalman.rms_deg / self.without_kalman.rms_deg - 1.0)
    }
}

/// One accelerometer calibration method of Table 5.4 on the test poses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AccelMethod {
    /// A (datasheet), B (axis extremes), C (slanted poses), D (both).
    pub name: &'static str,
    /// The calibration.
    pub calibration: AccelCalibration,
    /// |a| over every still test sample, g.
    pub magnitude: MagnitudeStats,
}

/// Table 5.4: calibration methods A–D on a separate set of still poses.
#[derive(Debug, Clone, PartialEq)]
pub struct AccelMethods {
    /// Methods in order A, B, C, D.
    pub methods: Vec<AccelMethod>,
    /// Test samples.
    pub test_samples: usize,
}

/// A board swung over the top, the compass switching to upright front above |pitch| 60°.
#[derive(Debug, Clone, PartialEq)]
pub struct OverTheTopRun {
    /// Errors against truth.
    pub errors: ErrorStats,
    /// Full packets whose words were in the upright-front frame.
    pub upright_readings: usize,
    /// Full packets in all.
    pub compass_readings: usize,
}

fn level(e: &Estimate) -> HeadingPitchRoll {
    convert_frame(e.angles.angles, e.angles.frame, CompassFrame::Level)
}

fn deg(e: Option<f32>) -> f64 {
    e.map_or(f64::NAN, |r| f64::from(r.to_degrees()))
}

fn hpr_limb(h: Hpr) -> [f32; 3] {
    limb_vector(h.heading as f32, h.pitch as f32)
}

fn quat(m: &Mat3) -> UnitQuaternion<f32> {
    let q = m.to_quat();
    UnitQuaternion::from_quaternion(Quaternion::new(
        q.w as f32, q.x as f32, q.y as f32, q.z as f32,
    ))
}

/// The estimate at the end of a rig hold (the last sample inside it).
fn at_end_of_hold<'e>(est: &'e [Estimate], step: &RigStep) -> Result<&'e Estimate> {
    est.iter()
        .rev()
        .find(|e| (e.t_ns as f64 * 1e-9) <= step.end_s)
        .with_context(|| format!("no estimate before {} s", step.end_s))
}

fn hold_error(e: &Estimate, expected: [f32; 3], truth: Hpr) -> HoldError {
    let l = level(e);
    HoldError {
        measured_hpr_deg: [l.heading, l.pitch, l.roll].map(|a| f64::from(a.to_degrees())),
        limb: e.limb,
        expected,
        err_thesis_deg: deg(error_angle(e.limb, expected)),
        err_truth_deg: deg(error_angle(e.limb, hpr_limb(truth))),
    }
}

/// Table 5.1 (thesis: worst case under 10°).
pub fn table_5_1() -> Result<BikeWheel> {
    let rig = BikeWheelRig::default();
    let steps = rig.steps().to_vec();
    let run = RigRun::record(&rig, SEED_5_1)?;
    let gyro = run.gyro_zero_rate(0, 1.0, steps[0].end_s)?;
    let est = run
        .estimates(&rig, FilterChoice::Thesis(ThesisConfig::default()), &[gyro])?
        .remove(0);
    let start = level(at_end_of_hold(&est, &steps[0])?);
    let mut out = BikeWheel {
        rows: Vec::new(),
        worst_thesis_deg: 0.0,
        worst_truth_deg: 0.0,
    };
    for s in &steps {
        let expected = limb_vector(
            start.heading,
            start.pitch + (s.delta_pitch_deg as f32).to_radians(),
        );
        let h = hold_error(at_end_of_hold(&est, s)?, expected, s.expected[0]);
        if s.delta_pitch_deg != 0.0 {
            out.worst_thesis_deg = out.worst_thesis_deg.max(h.err_thesis_deg);
        }
        out.worst_truth_deg = out.worst_truth_deg.max(h.err_truth_deg);
        out.rows.push((s.delta_pitch_deg, h));
    }
    Ok(out)
}

/// Table 5.2 (thesis: upper < 3°, lower worst 11.4°, typically < 6°).
pub fn table_5_2() -> Result<HingedJoint> {
    let rig = HingedJointRig::default();
    let steps = rig.steps().to_vec();
    let dir = rig.heading_direction as f32;
    let run = RigRun::record(&rig, SEED_5_2)?;
    let gyro = [
        run.gyro_zero_rate(0, 1.0, steps[0].end_s)?,
        run.gyro_zero_rate(1, 1.0, steps[0].end_s)?,
    ];
    let est = run.estimates(&rig, FilterChoice::Thesis(ThesisConfig::default()), &gyro)?;
    let start = [
        level(at_end_of_hold(&est[0], &steps[0])?),
        level(at_end_of_hold(&est[1], &steps[0])?),
    ];
    let mut out = HingedJoint {
        rows: Vec::new(),
        worst: [[0.0; 2]; 2],
    };
    for s in &steps {
        // heading_direction −1 turns the block counter-clockwise: heading falls by Δ.
        let dh = dir * (s.delta_heading_deg as f32).to_radians();
        let dp = (s.delta_pitch_deg as f32).to_radians();
        let mut cells = [None; 2];
        for b in 0..2 {
            let expected = limb_vector(
                start[b].heading + dh,
                start[b].pitch + if b == 1 { dp } else { 0.0 },
            );
            let h = hold_error(at_end_of_hold(&est[b], s)?, expected, s.expected[b]);
            if s.delta_heading_deg != 0.0 || s.delta_pitch_deg != 0.0 {
                out.worst[b][0] = out.worst[b][0].max(h.err_thesis_deg);
            }
            out.worst[b][1] = out.worst[b][1].max(h.err_truth_deg);
            cells[b] = Some(h);
        }
        let [Some(upper), Some(lower)] = cells else {
            unreachable!("both limbs filled above")
        };
        out.rows
            .push((s.delta_heading_deg, s.delta_pitch_deg, [upper, lower]));
    }
    Ok(out)
}

/// Errors of `est` (board 0 of `run`) against truth after `from_s`.
fn error_stats(run: &RigRun, motion: &dyn Motion, est: &[Estimate], from_s: f64) -> ErrorStats {
    let truth = run.truth(motion);
    let (mut sq, mut sum, mut max, mut tot, mut n) = (0.0, 0.0, 0.0f64, 0.0, 0usize);
    for e in est.iter().filter(|e| e.t_ns as f64 * 1e-9 > from_s) {
        let Some(t) = truth.truth(0, e.t_ns) else {
            continue;
        };
        let x = t.rotation.col(0);
        let err = deg(error_angle(e.limb, [x.x as f32, x.y as f32, x.z as f32]));
        let total = orientation_error(&e.board, &quat(&t.rotation))
            .map_or(f64::NAN, |o| o.total.to_degrees());
        sq += err * err;
        sum += err;
        max = max.max(err);
        tot += total * total;
        n += 1;
    }
    let n_f = n.max(1) as f64;
    ErrorStats {
        rms_deg: (sq / n_f).sqrt(),
        mean_deg: sum / n_f,
        max_deg: max,
        total_rms_deg: (tot / n_f).sqrt(),
        samples: n,
    }
}

/// Sec. 5.3: the Kalman filter on and off on the three yardstick tests.
pub fn sec_5_3() -> Result<Vec<KalmanEffect>> {
    let mut out = Vec::new();
    for (i, (test, name)) in [
        (YardstickTest::PitchSweep, "pitch sweep"),
        (YardstickTest::HeadingSweeps, "heading sweeps"),
        (YardstickTest::HeadingThenPitch, "heading then pitch"),
    ]
    .into_iter()
    .enumerate()
    {
        let motion = Yardstick::new(test);
        let run = RigRun::record(&motion, SEED_5_3 + i as u64)?;
        let gyro = run.gyro_zero_rate(0, 0.7, 1.9)?;
        let stats = |kalman| -> Result<ErrorStats> {
            let filter = FilterChoice::Thesis(ThesisConfig {
                kalman,
                ..ThesisConfig::default()
            });
            let est = run.estimates(&motion, filter, &[gyro])?.remove(0);
            Ok(error_stats(&run, &motion, &est, 1.0))
        };
        out.push(KalmanEffect {
            test: name,
            with_kalman: stats(Some(KalmanConfig::DEFAULT))?,
            without_kalman: stats(None)?,
        });
    }
    Ok(out)
}

fn pose(h: f64, p: f64, r: f64) -> Mat3 {
    Mat3::from_hpr(h.to_radians(), p.to_radians(), r.to_radians())
}

/// Table 5.4: accelerometer calibration methods A (datasheet), B (the six axis extremes),
/// C (twelve slanted poses), D (B twice and C: equal numbers), judged on twenty other poses.
pub fn table_5_4() -> Result<AccelMethods> {
    let b = vec![
        pose(0.0, 0.0, 0.0),
        pose(0.0, 0.0, 180.0),
        pose(0.0, 89.0, 0.0),
        pose(0.0, -89.0, 0.0),
        pose(0.0, 0.0, 90.0),
        pose(0.0, 0.0, -90.0),
    ];
    let mut c = Vec::new();
    for (k, (p, r)) in [
        (30.0, 20.0),
        (45.0, -40.0),
        (-30.0, 60.0),
        (-50.0, -25.0),
        (20.0, 135.0),
        (-35.0, -150.0),
    ]
    .into_iter()
    .enumerate()
    {
        c.push(pose(40.0 * k as f64, p, r));
        c.push(pose(40.0 * k as f64 + 17.0, -p * 0.8, r + 70.0));
    }
    let test: Vec<Mat3> = (0..20)
        .map(|k| {
            let k = f64::from(k);
            pose(k * 37.0, -75.0 + k * 7.9, -170.0 + k * 23.0)
        })
        .collect();
    let (n_b, n_c) = (b.len(), c.len());
    let mut all = b;
    all.extend(c);
    all.extend(test);
    // The first pose is held through the boards' boot as well.
    let poses = StillPoses::new(all, 1.0, sim_garment::BOOT_NS as f64 * 1e-9);
    let run = RigRun::record(&poses, SEED_5_4)?;
    let samples: Vec<(f64, [f64; 3])> = run
        .accel(0)
        .map(|(t, a)| (t, [a.x, a.y, a.z].map(f64::from)))
        .collect();
    // Inside a hold, clear of the moves between poses (arrival lags the sample by ~ms).
    let inside = |i: usize, t: f64| {
        let (t0, t1) = poses.hold(i);
        t > t0 + 0.3 && t < t1 - 0.1
    };
    let mean_counts = |i: usize| -> Result<[f64; 3]> {
        let v: Vec<[f64; 3]> = samples
            .iter()
            .filter(|(t, _)| inside(i, *t))
            .map(|(_, a)| *a)
            .collect();
        if v.len() < 20 {
            anyhow::bail!("pose {i}: only {} samples", v.len());
        }
        let s = v
            .iter()
            .fold([0.0; 3], |a, x| [a[0] + x[0], a[1] + x[1], a[2] + x[2]]);
        Ok(s.map(|x| x / v.len() as f64))
    };
    let set_b = (0..n_b).map(mean_counts).collect::<Result<Vec<_>>>()?;
    let set_c = (n_b..n_b + n_c)
        .map(mean_counts)
        .collect::<Result<Vec<_>>>()?;
    let mut set_d = set_b.clone();
    set_d.extend(set_b.iter().copied());
    set_d.extend(set_c.iter().copied());
    // The test set: every individual still sample (not means), as the thesis' plots.
    let test_samples: Vec<[f64; 3]> = samples
        .iter()
        .filter(|(t, _)| (n_b + n_c..poses.len()).any(|i| inside(i, *t)))
        .map(|(_, a)| *a)
        .collect();
    let fit = |set: &[[f64; 3]]| AccelCalibration::fit_6(set).context("6-parameter fit");
    let mut methods = Vec::new();
    for (name, calibration) in [
        ("A", AccelCalibration::DATASHEET),
        ("B", fit(&set_b)?),
        ("C", fit(&set_c)?),
        ("D", fit(&set_d)?),
    ] {
        let magnitude = calibration
            .magnitude_stats(&test_samples)
            .context("no test samples")?;
        methods.push(AccelMethod {
            name,
            calibration,
            magnitude,
        });
    }
    Ok(AccelMethods {
        methods,
        test_samples: test_samples.len(),
    })
}

/// Beyond the thesis' tables: a board swung through pitch +90° and −90° (sec. 4.4's frame
/// switching at work).
pub fn over_the_top() -> Result<OverTheTopRun> {
    let motion = OverTheTop::default();
    let run = RigRun::record(&motion, SEED_OVER_THE_TOP)?;
    let gyro = run.gyro_zero_rate(0, 0.7, 1.0)?;
    let est = run
        .estimates(
            &motion,
            FilterChoice::Thesis(ThesisConfig::default()),
            &[gyro],
        )?
        .remove(0);
    let frames: Vec<CompassFrame> = run.compass_frames(0).collect();
    Ok(OverTheTopRun {
        errors: error_stats(&run, &motion, &est, 1.0),
        upright_readings: frames
            .iter()
            .filter(|f| **f == CompassFrame::UprightFront)
            .count(),
        compass_readings: frames.len(),
    })
}
