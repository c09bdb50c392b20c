//! The joint angles `tier2 import` writes, from the calibrated segment frames (docs/body.md,
//! "Angles"): the flexion of Z-X-Y Cardan angles (Wu et al. 2002: Grood & Suntay's joint
//! coordinate system) for knees and hips, and the elbow's included angle.

use std::collections::BTreeMap;

use fusion::body::Segment;
use nalgebra::{Matrix3, Vector3};

use super::calib::{forward_angle, Calibration};
use super::hinge::{rz, wrap, Track};
use super::map::BodyPart;

/// The columns, in the scorer's order (`shared/bench/body_eval.py`).
pub const COLUMNS: [&str; 6] = [
    "knee_flex_l",
    "knee_flex_r",
    "hip_flex_l",
    "hip_flex_r",
    "elbow_flex_l",
    "elbow_flex_r",
];

/// Segment frames (columns X, Y, Z in the common frame) at every sample.
pub fn segment_frames(
    tracks: &BTreeMap<BodyPart, &Track>,
    cal: &Calibration,
) -> BTreeMap<BodyPart, Vec<Matrix3<f64>>> {
    let mut out = BTreeMap::new();
    for (part, c) in &cal.segments {
        let Some(t) = tracks.get(part) else { continue };
        let turn = rz(c.heading);
        out.insert(*part, t.r.iter().map(|r| turn * r * c.mount).collect());
    }
    out
}

fn col(m: &Matrix3<f64>, k: usize) -> Vector3<f64> {
    m.column(k).into()
}

/// The angle of the vertical in a segment's X-Y (sagittal) plane, from Y toward X, rad:
/// heading-free (the frame's z components are those of the sensor's inclination).
fn sagittal_up(m: &Matrix3<f64>) -> f64 {
    m[(2, 0)].atan2(m[(2, 1)])
}

/// The six series, degrees, NaN where a segment is missing (column order [`COLUMNS`]).
pub fn joint_angles(frames: &BTreeMap<BodyPart, Vec<Matrix3<f64>>>, n: usize) -> [Vec<f64>; 6] {
    let g = BodyPart::Garment;
    let series = |prox: BodyPart,
                  dist: BodyPart,
                  f: &dyn Fn(&Matrix3<f64>, &Matrix3<f64>) -> f64| {
        match (frames.get(&prox), frames.get(&dist)) {
            (Some(a), Some(b)) => a.iter().zip(b).map(|(a, b)| f(a, b).to_degrees()).collect(),
            _ => vec![f64::NAN; n],
        }
    };
    // Knee: the vertical's angle in the thigh's sagittal plane (normal to the knee axis) less
    // its angle in the shank's. For a hinge that is the shank's turn about the axis relative to
    // the thigh, + flexion — the truth's planar angle — and it needs no heading: only the
    // inclinations of a 6-axis filter, never the relative heading, which drifts (the
    // inclination-based hinge angle of Seel, Raisch & Schauer, Sensors 14(4), 2014, sec. 3.3,
    // with filtered inclinations in place of raw accelerations).
    let knee = |t: &Matrix3<f64>, s: &Matrix3<f64>| wrap(sagittal_up(t) - sagittal_up(s));
    // Hip: the thigh's long axis in the pelvis' sagittal plane, + forward (flexion).
    let hip =
        |p: &Matrix3<f64>, t: &Matrix3<f64>| forward_angle(&col(p, 0), &col(p, 1), &col(t, 1));
    // Elbow: the included angle of the two long axes, 0 straight.
    let elbow =
        |u: &Matrix3<f64>, f: &Matrix3<f64>| col(u, 1).dot(&col(f, 1)).clamp(-1.0, 1.0).acos();
    [
        series(g(Segment::LeftThigh), g(Segment::LeftShin), &knee),
        series(g(Segment::RightThigh), g(Segment::RightShin), &knee),
        series(BodyPart::Pelvis, g(Segment::LeftThigh), &hip),
        series(BodyPart::Pelvis, g(Segment::RightThigh), &hip),
        series(g(Segment::LeftUpperArm), g(Segment::LeftForearm), &elbow),
        series(g(Segment::RightUpperArm), g(Segment::RightForearm), &elbow),
    ]
}

/// Zero-phase low-pass: a second-order Butterworth section (bilinear transform with
/// pre-warping) run forward and backward, so its lag cancels (the marker truth is treated the
/// same way, data README: 10 Hz, zero phase). The ends are padded by odd reflection, which
/// keeps a trend going instead of pulling it to zero. Non-finite samples pass through as NaN.
pub fn lowpass_zero_phase(x: &[f64], cutoff_hz: f64, rate_hz: f64) -> Vec<f64> {
    if x.len() < 4
        || !(cutoff_hz > 0.0 && cutoff_hz < rate_hz / 2.0)
        || x.iter().any(|v| !v.is_finite())
    {
        return x.to_vec();
    }
    let k = (std::f64::consts::PI * cutoff_hz / rate_hz).tan();
    let q = std::f64::consts::FRAC_1_SQRT_2;
    let norm = 1.0 / (1.0 + k / q + k * k);
    let b0 = k * k * norm;
    let (b1, b2) = (2.0 * b0, b0);
    let a1 = 2.0 * (k * k - 1.0) * norm;
    let a2 = (1.0 - k / q + k * k) * norm;
    let pad = (3.0 * rate_hz / cutoff_hz).ceil().min((x.len() - 1) as f64) as usize;
    let n = x.len();
    let mut y: Vec<f64> = Vec::with_capacity(n + 2 * pad);
    y.extend((1..=pad).rev().map(|i| 2.0 * x[0] - x[i]));
    y.extend_from_slice(x);
    y.extend((1..=pad).map(|i| 2.0 * x[n - 1] - x[n - 1 - i]));
    let run = |v: &mut Vec<f64>| {
        // Start in the steady state of the first value (direct form II transposed).
        let (mut z1, mut z2) = (v[0] * (1.0 - b0), v[0] * (b2 - a2));
        for s in v.iter_mut() {
            let out = b0 * *s + z1;
            z1 = b1 * *s - a1 * out + z2;
            z2 = b2 * *s - a2 * out;
            *s = out;
        }
    };
    run(&mut y);
    y.reverse();
    run(&mut y);
    y.reverse();
    y[pad..pad + n].to_vec()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lowpass_keeps_slow_motion_and_removes_fast() {
        let rate = 200.0;
        let slow: Vec<f64> = (0..800)
            .map(|i| (i as f64 / rate * std::f64::consts::TAU).sin() * 30.0)
            .collect();
        let fast: Vec<f64> = (0..800)
            .map(|i| (i as f64 / rate * std::f64::consts::TAU * 40.0).sin())
            .collect();
        let mixed: Vec<f64> = slow.iter().zip(&fast).map(|(a, b)| a + b).collect();
        let y = lowpass_zero_phase(&mixed, 10.0, rate);
        // Inside; the end samples lean on the pivots of the odd reflection, which keep their
        // own (noisy) values, as with any reflected forward-backward filter (0.1 s each end).
        let err = y[20..780]
            .iter()
            .zip(&slow[20..780])
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(err < 0.1, "{err}");
        // A constant stays put, and NaN input is returned untouched.
        let c = lowpass_zero_phase(&[5.0; 50], 10.0, rate);
        assert!(c.iter().all(|v| (v - 5.0).abs() < 1e-9));
        assert!(lowpass_zero_phase(&[1.0, f64::NAN, 1.0, 1.0], 10.0, rate)[1].is_nan());
    }
}
