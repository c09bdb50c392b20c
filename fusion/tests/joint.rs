//! The joint estimator on synthetic two-segment motion generated here: a hinge, a universal
//! (2-DoF) joint and a ball joint with known lever arms, gyro biases and noise. Truth is exact
//! (analytic orientations, accelerations by differentiating the sensor positions), so the
//! errors are the estimator's own. `cargo test -p fusion --release --test joint -- --nocapture`
//! prints the figures the bounds are set from (≈ 1.5× the measured value).
mod common;

use common::Gauss;
use fusion::joint::{JointConfig, JointDof, JointEstimator, LeverArms, SensorSample};
use nalgebra::{Rotation3, UnitQuaternion, Vector3};

const RATE: f64 = 50.0;
const SECONDS: f64 = 120.0;
const GRAVITY: f64 = 9.81;

type V = Vector3<f64>;
type R = Rotation3<f64>;

/// Lever arms (joint centre → sensor, each sensor's frame), as on a forearm/upper arm.
fn levers() -> (V, V) {
    (V::new(-0.12, 0.006, 0.02), V::new(0.15, -0.004, 0.025))
}

/// A rotation about `axis` (unit) by angle `a`.
fn rot(axis: &V, a: f64) -> R {
    R::from_axis_angle(&nalgebra::Unit::new_normalize(*axis), a)
}

/// Smooth, zero at t = 0, a few frequencies so every direction is excited over time.
fn wave(t: f64, amp: f64, f: [f64; 3]) -> f64 {
    amp * (0.6 * (f[0] * t).sin() + 0.3 * (f[1] * t).sin() + 0.1 * (f[2] * t).sin())
}

/// The scenario's orientations at time t: segment a in the world, b in a (truth output).
fn pose(dof: JointDof, t: f64) -> (R, R) {
    let a = rot(&V::z(), wave(t, 1.2, [0.31, 0.73, 1.9]))
        * rot(&V::y(), wave(t, 0.8, [0.47, 1.13, 2.3]))
        * rot(&V::x(), wave(t, 0.7, [0.59, 0.97, 2.9]));
    let flex = wave(t, 1.1, [1.7, 2.9, 4.1]);
    let ab = match dof {
        // Hinge axis not on a sensor axis.
        JointDof::Hinge => rot(&V::new(0.1, 0.97, 0.2), flex),
        JointDof::Universal => {
            let j1 = V::new(0.05, 0.1, 1.0).normalize();
            let j2 = V::new(0.1, 1.0, 0.0);
            let j2 = (j2 - j1 * j1.dot(&j2)).normalize();
            rot(&j1, wave(t, 0.7, [1.3, 2.3, 3.7])) * rot(&j2, flex)
        }
        JointDof::Ball => {
            rot(&V::x(), wave(t, 0.6, [1.1, 2.1, 3.1]))
                * rot(&V::y(), flex)
                * rot(&V::z(), wave(t, 0.7, [1.3, 2.3, 3.7]))
        }
    };
    (a, ab)
}

/// The joint centre's path in the world, m.
fn centre(t: f64) -> V {
    V::new(
        0.15 * (0.7 * t).sin(),
        0.10 * (1.1 * t).sin(),
        0.05 * (1.7 * t).sin(),
    )
}

/// World position of a sensor at `r` (centre → sensor, its frame) on a segment at `q`.
fn sensor_position(dof: JointDof, t: f64, side_b: bool, r: &V) -> V {
    let (a, ab) = pose(dof, t);
    let q = if side_b { a * ab } else { a };
    centre(t) + q * r
}

/// Specific force in the sensor's frame (second difference of its position, h = 1 ms).
fn specific_force(dof: JointDof, t: f64, side_b: bool, r: &V) -> V {
    let h = 1e-3;
    let p = |t| sensor_position(dof, t, side_b, r);
    let acc = (p(t + h) - 2.0 * p(t) + p(t - h)) / (h * h);
    let (a, ab) = pose(dof, t);
    let q = if side_b { a * ab } else { a };
    q.inverse() * (acc + V::new(0.0, 0.0, GRAVITY))
}

/// The gyro sample at step k: the mean body rate over (t_{k−1}, t_k] (the rotation increment).
fn body_rate(dof: JointDof, t: f64, side_b: bool) -> V {
    let dt = 1.0 / RATE;
    let q = |t| {
        let (a, ab) = pose(dof, t);
        if side_b {
            a * ab
        } else {
            a
        }
    };
    (q(t - dt).inverse() * q(t)).scaled_axis() / dt
}

struct Noise {
    gyro: f64,
    accel: f64,
    bias_a: V,
    bias_b: V,
}

const NOISE: Noise = Noise {
    gyro: 0.005,
    accel: 0.05,
    bias_a: V::new(0.006, -0.004, 0.008),
    bias_b: V::new(-0.007, 0.009, 0.003),
};

/// Run the estimator over the scenario; RMS error angle (°).
fn run(motion: JointDof, dof: JointDof, known_levers: bool, seed: u64) -> (f64, JointEstimator) {
    let zero = (V::zeros(), V::zeros());
    run_with(motion, dof, known_levers, seed, JointConfig::DEFAULT, zero)
}

/// As [`run`] with `config`, the accelerometers reading `offsets` (a, b; own frames) too.
fn run_with(
    motion: JointDof,
    dof: JointDof,
    known_levers: bool,
    seed: u64,
    config: JointConfig,
    offsets: (V, V),
) -> (f64, JointEstimator) {
    let (r_a, r_b) = levers();
    let f = |v: &V| [v.x as f32, v.y as f32, v.z as f32];
    let given = LeverArms {
        a: f(&r_a),
        b: f(&r_b),
    };
    let mut est = JointEstimator::new(config, dof, known_levers.then_some(given)).unwrap();
    let mut g = Gauss::new(seed);
    let dt = 1.0 / RATE;
    let n = (SECONDS * RATE) as usize;
    let mut sum = 0.0;
    for k in 0..n {
        let t = k as f64 * dt;
        let sample = |side_b: bool, r: &V, bias: &V, g: &mut Gauss| {
            let offset = if side_b { offsets.1 } else { offsets.0 };
            let w = if k == 0 {
                V::zeros()
            } else {
                body_rate(motion, t, side_b)
            } + bias;
            let a = specific_force(motion, t, side_b, r) + offset;
            let gn = g.vec3(NOISE.gyro);
            let an = g.vec3(NOISE.accel);
            SensorSample {
                gyro: [w.x as f32 + gn.x, w.y as f32 + gn.y, w.z as f32 + gn.z],
                accel: [a.x as f32 + an.x, a.y as f32 + an.y, a.z as f32 + an.z],
            }
        };
        let sa = sample(false, &r_a, &NOISE.bias_a, &mut g);
        let sb = sample(true, &r_b, &NOISE.bias_b, &mut g);
        let q = est.update(dt as f32, &sa, &sb).unwrap();
        let truth = UnitQuaternion::from_rotation_matrix(&pose(motion, t).1);
        let q64 = UnitQuaternion::new_normalize(q.quaternion().cast::<f64>());
        let e = (truth.inverse() * q64).angle().to_degrees();
        sum += e * e;
    }
    ((sum / n as f64).sqrt(), est)
}

fn check(name: &str, measured: f64, bound: f64) {
    println!("{name}: {measured:.3} (bound {bound})");
    assert!(measured < bound, "{name}: {measured:.3} ≥ {bound}");
}

// Measured (seeds as below, release build): hinge 2.51° (1-DoF) vs 2.96° (3-DoF); 2-DoF
// 2.24°; ball 2.86° with the lever arms given, 2.26° estimated (lever a off by 4.6 cm, b by
// 0.2 cm). Bounds ≈ 1.5× those.

#[test]
fn hinge_is_tracked_and_its_constraint_helps() {
    let (hinge, _) = run(JointDof::Hinge, JointDof::Hinge, true, 1);
    let (as_ball, _) = run(JointDof::Hinge, JointDof::Ball, true, 1);
    check("hinge, 1-DoF estimator, lever arms given (°)", hinge, 3.8);
    check("hinge, 3-DoF estimator, lever arms given (°)", as_ball, 4.5);
    assert!(
        hinge < 0.95 * as_ball,
        "the hinge constraint should help: {hinge} vs {as_ball}"
    );
}

#[test]
fn universal_joint_is_tracked() {
    let (universal, _) = run(JointDof::Universal, JointDof::Universal, true, 2);
    check(
        "2-DoF, 2-DoF estimator, lever arms given (°)",
        universal,
        3.4,
    );
}

#[test]
fn ball_joint_is_tracked_with_given_and_estimated_lever_arms() {
    let (given, _) = run(JointDof::Ball, JointDof::Ball, true, 3);
    let (estimated, est) = run(JointDof::Ball, JointDof::Ball, false, 3);
    check("ball, lever arms given (°)", given, 4.3);
    check("ball, lever arms estimated (°)", estimated, 3.4);
    let (r_a, r_b) = levers();
    let l = est.lever_arms();
    let err_a = (Vector3::from(l.a).cast::<f64>() - r_a).norm();
    let err_b = (Vector3::from(l.b).cast::<f64>() - r_b).norm();
    check("ball, estimated lever arm a error (cm)", err_a * 100.0, 7.0);
    check("ball, estimated lever arm b error (cm)", err_b * 100.0, 0.5);
}

// Accelerometer offsets of the ADXL345's datasheet size (40–60 mg 1σ, up to 0.6 m/s² here), lever
// arms given. Measured: 114.7° with the offsets not estimated (DEFAULT), 2.42° with them
// estimated (UNCALIBRATED_ACCEL; 2.86° without offsets); offsets found to 0.005 and 0.002 m/s².
#[test]
fn accelerometer_offsets_are_estimated_where_uncalibrated() {
    let offsets = (V::new(0.4, -0.3, 0.5), V::new(-0.35, 0.45, -0.6));
    let ball = |config| run_with(JointDof::Ball, JointDof::Ball, true, 3, config, offsets);
    let (ignored, _) = ball(JointConfig::DEFAULT);
    let (estimated, est) = ball(JointConfig::UNCALIBRATED_ACCEL);
    println!(
        "ball with accelerometer offsets: {ignored:.3}° not estimated, {estimated:.3}° estimated"
    );
    let (a, b) = est.accel_offsets();
    let err_a = (Vector3::from(a).cast::<f64>() - offsets.0).norm();
    let err_b = (Vector3::from(b).cast::<f64>() - offsets.1).norm();
    check("ball, offsets estimated (°)", estimated, 3.6);
    check("ball, estimated offset a error (m/s²)", err_a, 0.01);
    check("ball, estimated offset b error (m/s²)", err_b, 0.004);
    assert!(estimated < 0.1 * ignored, "{estimated} vs {ignored}");
}

#[test]
fn bad_samples_are_refused_without_changing_the_state() {
    use fusion::joint::{JointSampleError, Side};
    let mut est = JointEstimator::new(JointConfig::DEFAULT, JointDof::Hinge, None).unwrap();
    let ok = SensorSample {
        gyro: [0.1, 0.0, 0.0],
        accel: [0.0, 0.0, 9.81],
    };
    est.update(0.02, &ok, &ok).unwrap();
    est.update(0.02, &ok, &ok).unwrap();
    let before = est;
    let nan = SensorSample {
        gyro: [f32::NAN, 0.0, 0.0],
        ..ok
    };
    let huge = SensorSample {
        accel: [0.0, 1e6, 0.0],
        ..ok
    };
    assert_eq!(est.update(0.0, &ok, &ok), Err(JointSampleError::BadDt));
    assert_eq!(est.update(f32::NAN, &ok, &ok), Err(JointSampleError::BadDt));
    assert_eq!(
        est.update(0.02, &nan, &ok),
        Err(JointSampleError::BadGyro(Side::A))
    );
    assert_eq!(
        est.update(0.02, &ok, &huge),
        Err(JointSampleError::BadAccel(Side::B))
    );
    assert_eq!(est, before);
    assert!(JointEstimator::new(
        JointConfig::DEFAULT,
        JointDof::Ball,
        Some(LeverArms {
            a: [f32::INFINITY, 0.0, 0.0],
            b: [0.0; 3]
        })
    )
    .is_err());
    let mut bad = JointConfig::DEFAULT;
    bad.accel_sigma = -1.0;
    assert!(JointEstimator::new(bad, JointDof::Ball, None).is_err());
}
