//! `tier2 import`: a recording of any set of IMUs, one CSV per sensor, becomes a body — the
//! daemon's quaternion filter per sensor, calibration on the wearer, joint angles
//! (docs/body.md).
//!
//! 1. [`read`]: the files the map ([`map`]) names, plain or gzip, on one clock.
//! 2. Every sensor through the quaternion filter, smoothed over the whole recording
//!    ([`fusion::quaternion::smooth`]), **without its magnetometer**: a 6-axis filter's heading
//!    drifts slowly but no magnetic disturbance, unit or hard iron can turn it; headings come
//!    from the body instead.
//! 3. [`standing`]: the standing start, found from the gyros.
//! 4. [`calib`]: sensor-to-segment rotations from the standing window and the map's hints,
//!    knee and elbow axes and the sensors' relative headings from the motion ([`hinge`]).
//! 5. [`angles`]: knee, hip and elbow flexion in the scorer's columns, low-passed zero-phase.
//!
//! Nothing is tuned per recording: the constants are the modules' and the filter's defaults.

pub mod angles;
pub mod calib;
pub mod hinge;
pub mod magnet;
pub mod map;
pub mod read;
pub mod standing;

use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

use anyhow::{bail, Context, Result};
use fusion::{QuaternionConfig, QuaternionFilter};
use nalgebra::{Matrix3, UnitQuaternion, Vector3};

pub use map::{BodyPart, SensorMap};

use crate::fuse::timing;

/// Cut-off of the zero-phase low-pass on the angles, Hz: that of the optical truth (data
/// README); gait's joint angles have no content above ≈ 6 Hz (Winter, Biomechanics and Motor
/// Control of Human Movement, ch. 2), soft-tissue wobble after heel strike has.
pub const LOWPASS_HZ: f64 = 10.0;

/// A recording turned into segment frames and joint angles.
#[derive(Debug, Clone)]
pub struct Imported {
    /// Time of each sample, s.
    pub t: Vec<f64>,
    /// Each mapped segment's orientation (segment → the common frame) at every sample.
    pub segments: BTreeMap<BodyPart, Vec<UnitQuaternion<f64>>>,
    /// The six joint angles, degrees, in [`angles::COLUMNS`] order (NaN where a segment is
    /// missing).
    pub angles: [Vec<f64>; 6],
    /// The calibration used.
    pub calibration: calib::Calibration,
    /// The standing window.
    pub standing: standing::Standing,
    /// The sample period, s.
    pub period: f64,
}

fn v3(a: [f32; 3]) -> Vector3<f64> {
    Vector3::new(a[0] as f64, a[1] as f64, a[2] as f64)
}

/// Sensor → earth for every row of one sensor, 6-axis, smoothed (one stretch per gap).
fn orientations(log: &read::SensorLog) -> Result<Vec<Matrix3<f64>>> {
    let (rows, path) = (&log.rows, &log.path);
    let timing =
        timing(rows, None, log.time.as_ref()).with_context(|| format!("in {}", path.display()))?;
    let samples = timing.samples(rows, false);
    let mut q = vec![UnitQuaternion::identity(); rows.len()];
    for r in timing.stretches(rows.len()) {
        let mut f = QuaternionFilter::new(QuaternionConfig::default()).unwrap_or_default();
        fusion::quaternion::smooth(&mut f, &samples[r.clone()], &mut q[r]);
    }
    Ok(q.iter()
        .map(|q| q.cast::<f64>().to_rotation_matrix().into_inner())
        .collect())
}

/// Import the recording in `dir` as `map` describes it.
pub fn import(dir: &Path, map: &SensorMap) -> Result<Imported> {
    let logs = read::read_recording(dir, map)?;
    let first = &logs[0];
    if first.rows.iter().any(|r| r.t.is_none()) {
        bail!(
            "{}: no `t` column; tier2 import needs each row's time",
            first.path.display()
        );
    }
    let t: Vec<f64> = first.rows.iter().map(|r| r.t.unwrap_or(f64::NAN)).collect();
    let period = timing(&first.rows, None, first.time.as_ref())?.period;
    let mut tracks = BTreeMap::new();
    for l in &logs {
        let r = orientations(l)?;
        let gyro = l.rows.iter().map(|r| v3(r.gyro)).collect();
        let acc = l.rows.iter().map(|r| v3(r.accel)).collect();
        tracks.insert(l.entry.part, hinge::Track { r, gyro, acc });
    }
    let quiet: Vec<standing::Motion> = tracks
        .values()
        .map(|tr| (tr.gyro.as_slice(), tr.acc.as_slice()))
        .collect();
    let standing = standing::find_standing(&quiet, period);
    if !standing.quiet {
        tracing::warn!(
            start_s = standing.range.start as f64 * period,
            worst_rate = standing.worst_rate,
            "no window with every sensor quiet: the quietest is taken as the standing pose"
        );
    }
    let mags: BTreeMap<BodyPart, Vec<Option<Vector3<f64>>>> = logs
        .iter()
        .map(|l| (l.entry.part, l.rows.iter().map(|r| r.mag.map(v3)).collect()))
        .collect();
    let inputs: Vec<calib::Input> = logs
        .iter()
        .map(|l| calib::Input {
            entry: &l.entry,
            track: &tracks[&l.entry.part],
            mag: Some(mags[&l.entry.part].as_slice()),
        })
        .collect();
    let calibration = calib::calibrate(&inputs, standing.range.clone());
    let track_refs: BTreeMap<BodyPart, &hinge::Track> =
        tracks.iter().map(|(p, t)| (*p, t)).collect();
    let frames = angles::segment_frames(&track_refs, &calibration);
    let raw = angles::joint_angles(&frames, t.len());
    let angles = raw.map(|a| angles::lowpass_zero_phase(&a, LOWPASS_HZ, 1.0 / period));
    let segments = frames
        .into_iter()
        .map(|(p, f)| {
            let q = f
                .iter()
                .map(UnitQuaternion::from_matrix)
                .collect::<Vec<_>>();
            (p, q)
        })
        .collect();
    Ok(Imported {
        t,
        segments,
        angles,
        calibration,
        standing,
        period,
    })
}

/// Write the angles as CSV: `t` and the six columns, degrees (`nan` where unknown).
pub fn write_angles(im: &Imported, out: &mut dyn Write) -> Result<()> {
    writeln!(out, "t,{}", angles::COLUMNS.join(","))?;
    let mut line = String::with_capacity(128);
    for (i, t) in im.t.iter().enumerate() {
        use std::fmt::Write as _;
        line.clear();
        write!(line, "{t}")?;
        for a in &im.angles {
            if a[i].is_finite() {
                write!(line, ",{:.3}", a[i])?;
            } else {
                line.push_str(",nan");
            }
        }
        writeln!(out, "{line}")?;
    }
    Ok(())
}

/// `tier2 import DIR --map MAP [--angles CSV]`: returns the import for the caller's other
/// outputs (the recording).
pub fn import_command(dir: &Path, map: &Path, angles_out: Option<&Path>) -> Result<Imported> {
    let map = SensorMap::load(map)?;
    let im = import(dir, &map)?;
    for (part, h) in &im.calibration.hinges {
        tracing::info!(
            segment = part.name(),
            heading_deg = h.heading.to_degrees(),
            on_axis = h.on_axis,
            excursion_deg = h.excursion.to_degrees(),
            heading_from_field = h.from_field,
            "hinge fit"
        );
    }
    if let Some(p) = angles_out {
        // Through the safe-write path: a partial file never takes the name.
        let mut w = tier2_recording::atomic_file::Output::create(p)?;
        write_angles(&im, &mut w).with_context(|| format!("cannot write {}", p.display()))?;
        w.commit()?;
    }
    Ok(im)
}
