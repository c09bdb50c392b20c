//! A small seeded truth-and-sensor simulator for the fusion crate's own tests (sim-bus, with its
//! register-level device models, is used by the workspace's reproduction tests instead).
#![allow(dead_code)]

use fusion::angles::hpr_to_quaternion;
use fusion::{
    metrics::error_angle, CompassEmulator, CompassEmulatorConfig, HeadingPitchRoll, ImuSample,
    OrientationEstimator,
};
use nalgebra::{UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Seeded Gaussian source (Box–Muller).
pub struct Gauss(pub ChaCha8Rng);

impl Gauss {
    pub fn new(seed: u64) -> Gauss {
        Gauss(ChaCha8Rng::seed_from_u64(seed))
    }
    pub fn sample(&mut self) -> f64 {
        let u1: f64 = self.0.gen_range(1e-12..1.0);
        let u2: f64 = self.0.gen_range(0.0..1.0);
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
    pub fn vec3(&mut self, sigma: f64) -> Vector3<f32> {
        Vector3::new(
            (self.sample() * sigma) as f32,
            (self.sample() * sigma) as f32,
            (self.sample() * sigma) as f32,
        )
    }
}

/// Sensor error model, loosely SENSORS.md's figures.
#[derive(Clone, Copy)]
pub struct Errors {
    /// Gyro white noise, rad/s rms.
    pub gyro_noise: f64,
    /// Gyro quantum, rad/s (10-bit ADC on a 4× output ≈ 0.97 °/s).
    pub gyro_lsb: f32,
    /// Residual gyro bias after calibration, rad/s.
    pub gyro_bias: [f32; 3],
    /// Accelerometer noise, m/s² rms (the HMC6343's own accelerometer).
    pub accel_noise: f64,
    /// Magnetometer noise, µT rms.
    pub mag_noise: f64,
}

impl Default for Errors {
    fn default() -> Self {
        Errors {
            gyro_noise: 0.25f64.to_radians(),
            gyro_lsb: 0.97f32.to_radians(),
            gyro_bias: [
                0.3f32.to_radians(),
                -0.2f32.to_radians(),
                0.4f32.to_radians(),
            ],
            accel_noise: 0.1,
            mag_noise: 0.4,
        }
    }
}

pub const INCLINATION_DEG: f32 = 65.0;
pub const FIELD_UT: f32 = 50.0;

pub fn earth_field() -> Vector3<f32> {
    let i = INCLINATION_DEG.to_radians();
    Vector3::new(0.0, FIELD_UT * i.cos(), -FIELD_UT * i.sin())
}

/// A sampled run: truth orientation per sample and the samples (gyro over the interval ending
/// at the sample, compass words from an emulated HMC6343 at `compass_hz`).
pub struct Run {
    pub truth: Vec<UnitQuaternion<f32>>,
    pub samples: Vec<ImuSample>,
}

pub fn simulate(
    motion: impl Fn(f32) -> HeadingPitchRoll,
    seconds: f32,
    rate_hz: f32,
    compass_hz: f32,
    errors: Errors,
    seed: u64,
) -> Run {
    let mut g = Gauss::new(seed);
    let dt = 1.0 / rate_hz;
    let n = (seconds * rate_hz) as usize;
    let mut compass = CompassEmulator::new(CompassEmulatorConfig {
        rate_hz: compass_hz,
        ..CompassEmulatorConfig::default()
    });
    let mut truth = Vec::with_capacity(n);
    let mut samples = Vec::with_capacity(n);
    let mut prev = hpr_to_quaternion(motion(0.0));
    for k in 0..n {
        let t = (k + 1) as f32 * dt;
        let q = hpr_to_quaternion(motion(t));
        // Mean body rate over the interval (exact for constant rate).
        let w = (prev.inverse() * q).scaled_axis() / dt;
        let noisy = w + g.vec3(errors.gyro_noise) + Vector3::from(errors.gyro_bias);
        let gyro = noisy.map(|v| (v / errors.gyro_lsb).round() * errors.gyro_lsb);
        let accel = q.inverse() * Vector3::new(0.0, 0.0, 9.81) + g.vec3(errors.accel_noise);
        let mag = q.inverse() * earth_field() + g.vec3(errors.mag_noise);
        let reading = compass.step(dt, accel.into(), mag.into());
        samples.push(ImuSample {
            dt,
            gyro: gyro.into(),
            accel: accel.into(),
            compass: reading,
            mag: Some(mag.into()),
        });
        truth.push(q);
        prev = q;
    }
    Run { truth, samples }
}

/// RMS angle between estimated and true orientations (board → ENU), degrees, skipping the first
/// `skip` samples.
pub fn rms_orientation_error_deg(
    est: &[UnitQuaternion<f32>],
    truth: &[UnitQuaternion<f32>],
    skip: usize,
) -> f32 {
    let (mut s, mut n) = (0.0f64, 0);
    for (e, t) in est.iter().zip(truth).skip(skip) {
        let a = (e * t.inverse()).angle() as f64;
        s += a * a;
        n += 1;
    }
    ((s / n as f64).sqrt() as f32).to_degrees()
}

/// RMS inclination error (angle between the estimated and true up directions in board axes),
/// degrees, skipping the first `skip` samples: the part of the error a heading error leaves out.
pub fn rms_inclination_error_deg(
    est: &[UnitQuaternion<f32>],
    truth: &[UnitQuaternion<f32>],
    skip: usize,
) -> f32 {
    let (mut s, mut n) = (0.0f64, 0);
    for (e, t) in est.iter().zip(truth).skip(skip) {
        let (ue, ut) = (e.inverse() * Vector3::z(), t.inverse() * Vector3::z());
        let a = ue.normalize().angle(&ut.normalize()) as f64;
        s += a * a;
        n += 1;
    }
    ((s / n as f64).sqrt() as f32).to_degrees()
}

/// RMS of the thesis' error angle between estimated and true limb vectors, degrees, skipping
/// the first `skip` samples.
pub fn rms_limb_error_deg(est: &mut dyn OrientationEstimator, run: &Run, skip: usize) -> f64 {
    let mut sum = 0.0;
    let mut n = 0;
    for (k, (s, q)) in run.samples.iter().zip(&run.truth).enumerate() {
        est.update(s).unwrap();
        if k < skip {
            continue;
        }
        let v = q * Vector3::x();
        let e = error_angle(est.limb_vector(), v.into()).unwrap() as f64;
        sum += e * e;
        n += 1;
    }
    (sum / n as f64).sqrt().to_degrees()
}

/// The yardstick-like motion of thesis sec. 5.2: heading swings (level), then pitch swings,
/// with an optional constant roll.
pub fn yardstick(roll_deg: f32) -> impl Fn(f32) -> HeadingPitchRoll {
    move |t: f32| {
        let (h, p) = if t < 15.0 {
            (0.6 + 1.0 * (std::f32::consts::TAU * 0.2 * t).sin(), 0.0)
        } else {
            let s = t - 15.0;
            (0.6, 1.0 * (std::f32::consts::TAU * 0.15 * s).sin().abs())
        };
        HeadingPitchRoll {
            heading: fusion::angles::wrap_2pi(h),
            pitch: p,
            roll: roll_deg.to_radians(),
        }
    }
}
