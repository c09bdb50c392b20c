//! A quaternion orientation filter (the thesis' future work, sec. 6.1): gyro strapdown
//! integration, inclination from the accelerometer low-pass filtered in an almost-inertial frame,
//! heading from the magnetometer (or the HMC6343's heading words) with magnetic-disturbance
//! rejection, and gyro bias estimation at rest and in motion. `no_std`, `f32`, no allocation.
//!
//! ```
//! use fusion::{ImuSample, OrientationEstimator, QuaternionFilter};
//!
//! let mut f = QuaternionFilter::default();
//! // A board lying still, face up, board x east and y (left) north: the field is +y and down.
//! let mut s = ImuSample::gyro_only(0.01, [0.0; 3]);
//! s.mag = Some([0.0, 20.0, -40.0]);
//! for _ in 0..100 {
//!     f.update(&s).unwrap();
//! }
//! let x = f.orientation() * nalgebra::Vector3::x();
//! assert!(x.x > 0.999); // board x in ENU: east
//! ```
//!
//! # Design (ideas from the literature, our own code)
//! The estimate is a product of three rotations, board → ENU:
//! `q = q_δ ⊗ q_inc ⊗ q_gyr`.
//! - `q_gyr`, board → an *almost-inertial* frame I: strapdown integration of the bias-corrected
//!   gyro rate (quaternion kinematics `q̇ = ½ q ⊗ ω`, second-order exact step).
//! - `q_inc`, I → a frame E' that is ENU up to heading: the accelerometer, rotated into I, is
//!   low-pass filtered there (two first-order stages); `q_inc` is turned each sample by the
//!   shortest arc that makes the filtered specific force point up. Linear acceleration of a body
//!   that does not travel far integrates to a bounded velocity change, so it averages out in I
//!   while gravity does not: the filter rejects strong linear acceleration without thresholds
//!   (Laidig & Seel, "VQF: Highly accurate IMU orientation estimation with bias estimation and
//!   magnetic disturbance rejection", Information Fusion 91, 2023, 187–204 — the idea, not the
//!   code).
//! - `q_δ`, a rotation about the vertical: the heading offset, a first-order complementary filter
//!   (Mahony et al., IEEE TAC 53(5), 2008) towards the horizontal magnetic field seen in E', so a
//!   magnetic error can only ever move heading, never inclination (the decoupling of the VQF
//!   paper). Magnetic disturbances are detected by comparing the field norm and dip
//!   angle with learned reference values; disturbed samples are not used; a disturbance lasting
//!   longer than [`QuaternionConfig::mag_max_rejection_time`] is used again at a slower rate, and
//!   a new field that is homogeneous (norm and dip constant while the board turns) for
//!   [`QuaternionConfig::mag_new_time`] becomes the new reference.
//! - Gyro bias `b` (board axes): a three-state Kalman filter. In motion its measurement is the
//!   rate at which the accelerometer has to turn `q_inc`: a residual bias `e` turns I against the
//!   earth at `−R e`, of which the two horizontal components are observed (`C` = the first two
//!   rows of the rotation board → E'); the heading corrections observe the vertical one the same
//!   way ([`QuaternionConfig::heading_bias`]); at rest (gyro and accelerometer close to their low-pass
//!   values for [`QuaternionConfig::rest_min_time`], Fusion's/VQF's rest detection idea) the
//!   low-pass filtered gyro measures all three components directly. Updates are accumulated over
//!   [`QuaternionConfig::bias_update_period`] and applied together, which keeps the per-sample
//!   cost low.
//! - Start-up: the first sample sets the filtered acceleration (inclination exact at once), and
//!   the heading gain starts at `1/n` (the mean of the first n heading errors) until it falls to
//!   the time constant's gain, so any initial pose converges within a second or two.
//!
//! Without a magnetometer and without compass words the filter runs in 6-axis mode: `q_δ`
//! stays where it is and heading drifts only with the unobservable vertical bias.
//!
//! Compass words (the garment's HMC6343): readings whose tilt disagrees with ours by more than
//! [`QuaternionConfig::compass_max_tilt_deg`] were tilt-compensated with a corrupted
//! (accelerated) gravity vector and are skipped. Norm and dip are not available from words.
//! With [`QuaternionConfig::compass_inclination`] (default) the reading's up direction, not the
//! accelerometer, is the inclination reference (same almost-inertial low-pass, time constant
//! [`QuaternionConfig::tau_acc_compass`]; for an ADXL345 with datasheet values only, whose 0 g
//! offsets are off by up to ≈ 2.3°), and the reading's north axis is the heading reference.
//! Without it (a calibrated accelerometer: the daemon switches it off per sensor) the compass'
//! tilt errors, which turn its heading by tilt error · tan(dip), are undone: its east axis is
//! perpendicular to the field whatever tilt it assumed, so with our tilt and the site's dip
//! ([`QuaternionConfig::compass_dip_deg`]) the true north follows from it.

// Index loops over the 3-vectors and 3×3 matrices read like the maths they implement.
#![allow(clippy::needless_range_loop)]

use core::f32::consts::PI;

use nalgebra::{Quaternion, UnitQuaternion};

use crate::angles::board_orientation;
use crate::compass::from_words;
use crate::estimator::{CompassReading, ImuSample, OrientationEstimator, SampleError};

type Quat = [f32; 4];
type Vec3 = [f32; 3];

const IDENTITY: Quat = [1.0, 0.0, 0.0, 0.0];
const DEG: f32 = PI / 180.0;
/// Larger specific forces (≈ 1000 g) or fields (200 × the earth's) are no measurement of the
/// vertical or of north; such samples only advance the gyro state (and squaring them stays
/// finite).
const ACCEL_LIMIT: f32 = 1.0e4;
const MAG_LIMIT: f32 = 1.0e4;

/// Parameters of [`QuaternionFilter`]. Defaults are one set tuned on the six BROAD trials
/// (fusion/README.md) and used for every sensor.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "std", serde(default, deny_unknown_fields))]
pub struct QuaternionConfig {
    /// Time constant of the accelerometer low-pass filter in the almost-inertial frame, s
    /// (each of the two first-order stages has half of it). Longer rejects more linear
    /// acceleration; shorter corrects gyro drift faster. Default 4 s.
    pub tau_acc: f32,
    /// Time constant of the heading correction from the magnetometer, s. Default 9 s.
    pub tau_mag: f32,
    /// Time constant of the heading correction from compass words when the inclination comes
    /// from the accelerometer, s: the north direction is then recovered from the compass' east
    /// axis with our own tilt (see `compass_dip_deg`), and the vertical gyro bias is estimated
    /// from the corrections, so a long time constant averages the compass' noise and its
    /// heading errors under acceleration. Default 5 s (chosen on `tier2 simulate --calibrated`
    /// seeds 1 and 2, checked on seed 3).
    pub tau_compass: f32,
    /// Time constant of the heading correction from compass words when the inclination comes
    /// from the compass' own tilt (`compass_inclination`), s: heading and tilt are then one
    /// self-consistent reading, our tilt is only its lagged copy, and a short time constant
    /// keeps the heading lag behind datasheet-calibrated gyros (biases of a few °/s) small.
    /// Default 0.5 s (tuned on `tier2 simulate`).
    pub tau_compass_own_tilt: f32,
    /// With compass words and no magnetometer (the garment): take the inclination from the
    /// HMC6343's pitch and roll, low-pass filtered in the almost-inertial frame like the
    /// accelerometer, instead of from the accelerometer. The compass' tilt is factory
    /// calibrated; the ADXL345's 0 g offsets (40 mg, ≈ 2.3°, 1σ per axis) are not removed by
    /// datasheet calibration. The accelerometer still drives rest detection. Default true; the
    /// daemon turns it off for a sensor whose accelerometer has a fitted calibration.
    pub compass_inclination: bool,
    /// Time constant of that low-pass filter, s (the garment's 10-bit gyros drift faster than
    /// a raw-magnetometer IMU's, so it is shorter than `tau_acc`). Default 1 s (tuned on
    /// `tier2 simulate`).
    pub tau_acc_compass: f32,
    /// Estimate the gyro bias while moving (from the inclination corrections). Default true.
    pub motion_bias: bool,
    /// Estimate the gyro bias at rest. Default true.
    pub rest_bias: bool,
    /// Initial (and largest) standard deviation of the bias estimate, °/s. Default 0.5.
    pub bias_sigma_init_dps: f32,
    /// Time in which the bias variance grows back from 0 to its initial value without
    /// measurements, s (the bias random walk). Default 100 s.
    pub bias_forgetting_time: f32,
    /// Standard deviation of the in-motion bias measurement (the mean inclination correction
    /// rate over one update period, at rest-like rates), °/s. Default 1.
    pub bias_sigma_motion_dps: f32,
    /// Turn rate at which the in-motion measurement's standard deviation has doubled, °/s:
    /// fast turns excite gyro scale-factor and misalignment errors that look like bias.
    /// Default 30.
    pub bias_motion_rate_ref_dps: f32,
    /// Estimate the vertical bias component from the heading corrections while moving.
    /// Default true.
    pub heading_bias: bool,
    /// Standard deviation of that measurement (the mean heading correction rate over one
    /// update period, at rest-like rates; scaled with the turn rate like the inclination's),
    /// °/s. Default 1.
    pub bias_sigma_heading_dps: f32,
    /// Standard deviation of the at-rest bias measurement (the mean low-passed rate over one
    /// update period), °/s. Default 0.1.
    pub bias_sigma_rest_dps: f32,
    /// Bias estimates are clipped to ±this per axis, °/s; rest is only detected while the
    /// low-pass filtered rate is below it. Default 5 (the garment's gyros, datasheet-calibrated,
    /// are off by up to ≈ 3 °/s; a larger clip lets slow turns pass for rest more easily).
    pub bias_max_dps: f32,
    /// Bias measurements are averaged over this period and applied together, s. Default 0.05.
    pub bias_update_period: f32,
    /// Rest: largest deviation of the gyro from its low-pass value, °/s. Default 3 (the
    /// garment's gyros have ≈ 1 °/s steps).
    pub rest_th_gyro_dps: f32,
    /// Rest: largest deviation of the accelerometer from its low-pass value, m/s². Default 0.5.
    pub rest_th_acc: f32,
    /// Rest: largest turn of the field direction (magnetometer, or compass north) in board axes
    /// while the thresholds hold, °. A slow turn about the vertical leaves gyro deviation and
    /// accelerometer unchanged and would pass for rest with a bias; the field shows it.
    /// Default 0.5.
    pub rest_th_field_deg: f32,
    /// Rest: how long the thresholds must hold, s. Default 1.5.
    pub rest_min_time: f32,
    /// Time constant of the rest detector's low-pass filters, s. Default 0.5.
    pub rest_tau: f32,
    /// Disturbance: largest relative deviation of the field norm from the reference. Default 0.03
    /// (tight: in fast turns the heading then rests on the bias-corrected gyro).
    pub mag_th_norm: f32,
    /// Disturbance: largest deviation of the dip angle from the reference, °. Default 5.
    pub mag_th_dip_deg: f32,
    /// Time constant of the low-pass filter on norm and dip before the checks, s. Default 0.05.
    pub mag_tau_detect: f32,
    /// Time constant with which the reference norm and dip follow an undisturbed field, s.
    /// Default 30.
    pub mag_tau_ref: f32,
    /// A different field that keeps its norm and dip this long, while the board turns, becomes
    /// the new reference, s. Default 20.
    pub mag_new_time: f32,
    /// Mean turn rate required while a new field is watched, °/s. Default 20.
    pub mag_new_min_gyro_dps: f32,
    /// After this long disturbed, the field is used again (at `tau_mag · mag_rejection_factor`),
    /// s. Default 120.
    pub mag_max_rejection_time: f32,
    /// Slow-down of the heading correction with a field used after the rejection time. Default 2.
    pub mag_rejection_factor: f32,
    /// Compass readings whose up vector differs from ours by more than this are skipped, °.
    /// Must exceed the accelerometer's calibration error (the ADXL345's 0 g offsets are
    /// 40 mg, ≈ 2.3°, 1σ per axis with datasheet calibration). Default 10.
    pub compass_max_tilt_deg: f32,
    /// Inclination (dip) of the earth's field at the site, degrees below the horizon, for
    /// compass words (the NOAA/BGS World Magnetic Model gives it for any place). The compass'
    /// own tilt errors (acceleration taken for gravity, its accelerometer's bias, its mounting
    /// tilt) turn its heading by about tilt error · tan(dip); with the dip known, the north
    /// direction is recovered from the compass' east axis, which stays perpendicular to the
    /// field whatever tilt the compass assumed, and those errors cancel. A dip off by ε leaves
    /// tilt error · (tan(dip + ε) − tan(dip)). Default 65 (frames.md; the simulated field).
    pub compass_dip_deg: f32,
    /// Recover north from the compass' east axis and the site dip (above) instead of taking
    /// the compass' north axis as it is. Default true.
    pub compass_dip_correction: bool,
}

impl QuaternionConfig {
    /// The defaults, as a constant.
    pub const DEFAULT: QuaternionConfig = QuaternionConfig {
        tau_acc: 4.0,
        tau_mag: 9.0,
        tau_compass: 5.0,
        tau_compass_own_tilt: 0.5,
        compass_inclination: true,
        tau_acc_compass: 1.0,
        motion_bias: true,
        rest_bias: true,
        bias_sigma_init_dps: 0.5,
        bias_forgetting_time: 100.0,
        bias_sigma_motion_dps: 1.0,
        bias_motion_rate_ref_dps: 30.0,
        heading_bias: true,
        bias_sigma_heading_dps: 1.0,
        bias_sigma_rest_dps: 0.1,
        bias_max_dps: 5.0,
        bias_update_period: 0.05,
        rest_th_gyro_dps: 3.0,
        rest_th_acc: 0.5,
        rest_th_field_deg: 0.5,
        rest_min_time: 1.5,
        rest_tau: 0.5,
        mag_th_norm: 0.03,
        mag_th_dip_deg: 5.0,
        mag_tau_detect: 0.05,
        mag_tau_ref: 30.0,
        mag_new_time: 20.0,
        mag_new_min_gyro_dps: 20.0,
        mag_max_rejection_time: 120.0,
        mag_rejection_factor: 2.0,
        compass_max_tilt_deg: 10.0,
        compass_dip_deg: 65.0,
        compass_dip_correction: true,
    };

    /// Whether every parameter is usable: time constants, thresholds and standard deviations
    /// finite and positive (the rejection factor ≥ 1).
    pub fn is_valid(&self) -> bool {
        let pos = |v: f32| v.is_finite() && v > 0.0;
        [
            self.tau_acc,
            self.tau_mag,
            self.tau_compass,
            self.tau_compass_own_tilt,
            self.tau_acc_compass,
            self.bias_sigma_init_dps,
            self.bias_forgetting_time,
            self.bias_sigma_motion_dps,
            self.bias_motion_rate_ref_dps,
            self.bias_sigma_heading_dps,
            self.bias_sigma_rest_dps,
            self.bias_max_dps,
            self.bias_update_period,
            self.rest_th_gyro_dps,
            self.rest_th_acc,
            self.rest_th_field_deg,
            self.rest_min_time,
            self.rest_tau,
            self.mag_th_norm,
            self.mag_th_dip_deg,
            self.mag_tau_detect,
            self.mag_tau_ref,
            self.mag_new_time,
            self.mag_new_min_gyro_dps,
            self.mag_max_rejection_time,
            self.compass_max_tilt_deg,
        ]
        .iter()
        .all(|v| pos(*v))
            && self.compass_dip_deg.is_finite()
            && self.compass_dip_deg.abs() < 85.0
            && self.mag_rejection_factor.is_finite()
            && self.mag_rejection_factor >= 1.0
    }
}

impl Default for QuaternionConfig {
    fn default() -> Self {
        QuaternionConfig::DEFAULT
    }
}

/// A [`QuaternionConfig`] with an unusable parameter (see [`QuaternionConfig::is_valid`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InvalidQuaternionConfig;

impl core::fmt::Display for InvalidQuaternionConfig {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(
            "quaternion filter: time constants, thresholds and sigmas must be finite and > 0, \
             the rejection factor >= 1",
        )
    }
}

#[cfg(feature = "std")]
impl std::error::Error for InvalidQuaternionConfig {}

/// Per-dt filter coefficients (recomputed only when dt changes).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Gains {
    dt: f32,
    acc: f32,
    rest: f32,
    mag: f32,
    mag_detect: f32,
    mag_ref: f32,
    rest_field_cos: f32,
    tan_dip: f32,
}

impl Gains {
    fn new(c: &QuaternionConfig, dt: f32) -> Gains {
        let k = |tau: f32| 1.0 - libm::expf(-dt / tau);
        Gains {
            dt,
            acc: k(0.5 * c.tau_acc),
            rest: k(c.rest_tau),
            mag: k(c.tau_mag),
            mag_detect: k(c.mag_tau_detect),
            mag_ref: k(c.mag_tau_ref),
            rest_field_cos: libm::cosf(c.rest_th_field_deg * DEG),
            tan_dip: libm::tanf(c.compass_dip_deg * DEG),
        }
    }
}

/// State of the magnetic-disturbance detector.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct MagState {
    /// A reference norm and dip exist.
    have_ref: bool,
    ref_norm: f32,
    ref_dip: f32,
    /// Low-pass filtered norm and dip of the current field.
    norm_lp: f32,
    dip_lp: f32,
    /// Heading updates since the last (re)start of the heading estimate (for the 1/n gain).
    count: u32,
    /// How long the field has been disturbed, s.
    disturbed_time: f32,
    /// Candidate for a new reference: norm, dip, how long it held, rotation seen meanwhile.
    cand_norm: f32,
    cand_dip: f32,
    cand_time: f32,
    cand_rotation: f32,
    /// The latest sample was judged disturbed.
    disturbed: bool,
}

/// Accumulated bias measurements of one update period.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct BiasAccumulator {
    /// Time accumulated, s.
    time: f32,
    /// Motion: Σ C (rows 0 and 1 of board → E'), Σ z (= −correction rate, E' x and y), count.
    c: [Vec3; 2],
    z: [f32; 2],
    /// Σ |ω| over the motion samples, rad/s.
    rate: f32,
    motion_n: u32,
    /// Rest: Σ low-pass gyro, count.
    gyro: Vec3,
    rest_n: u32,
    /// Heading: Σ low-passed vertical row of board → E', Σ z (as for `z`), Σ |ω|, count.
    c3: Vec3,
    z3: f32,
    head_rate: f32,
    head_n: u32,
}

/// The quaternion filter. See the module documentation for the design.
#[derive(Debug, Clone)]
pub struct QuaternionFilter {
    config: QuaternionConfig,
    gains: Gains,
    /// Board → almost-inertial frame I.
    q_gyr: Quat,
    /// I → E' (ENU up to heading).
    q_inc: Quat,
    /// Heading offset about the vertical, E' → ENU.
    q_delta: Quat,
    /// The estimate `q_δ ⊗ q_inc ⊗ q_gyr` after the latest sample (a product of unit
    /// quaternions: unit to rounding, ≈1e-7).
    q_out: Quat,
    /// The two low-pass stages of the specific force in I.
    acc_lp: [Vec3; 2],
    initialised: bool,
    /// Gyro bias estimate (board axes, rad/s) and its covariance ((rad/s)²).
    bias: Vec3,
    bias_p: [[f32; 3]; 3],
    acc_bias: BiasAccumulator,
    /// Two low-pass stages of the rows x, y of board → E'.
    c_lp: [[Vec3; 2]; 2],
    /// Two low-pass stages of R·b̂ (rows x, y): what the correction rate would show of the
    /// bias estimate alone.
    cb_lp: [[f32; 2]; 2],
    c_started: bool,
    /// Rest detector: low-pass gyro and accel (board), time the thresholds have held.
    rest_gyro_lp: Vec3,
    rest_acc_lp: Vec3,
    rest_time: f32,
    rest: bool,
    rest_started: bool,
    /// Rest detector: low-pass field direction (board axes), its value when the current rest
    /// candidate began, whether a field has been seen.
    rest_field_lp: Vec3,
    rest_field_anchor: Vec3,
    rest_field_valid: bool,
    /// Time since the first sample, s (saturates; only compared with `tau_acc`).
    run_time: f32,
    mag: MagState,
    /// Time since the last compass heading update, s.
    compass_dt: f32,
    /// Compass words have been seen (the garment): inclination from their tilt if configured.
    compass_seen: bool,
    /// Time since the last compass-tilt inclination update, s.
    compass_tilt_dt: f32,
    /// Time since the last heading correction, s.
    head_dt: f32,
    /// Low-pass (the heading correction's own first-order filter) of the vertical row of
    /// board → E' and of its product with b̂: the heading bias measurement model.
    h_lp: Vec3,
    hb_lp: f32,
    h_started: bool,
    /// |ω| of the current sample, rad/s.
    rate_now: f32,
}

impl Default for QuaternionFilter {
    fn default() -> Self {
        QuaternionFilter::with_valid_config(QuaternionConfig::DEFAULT)
    }
}

#[inline]
fn qmul(a: Quat, b: Quat) -> Quat {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

#[inline]
fn cross(a: Vec3, b: Vec3) -> Vec3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline]
fn dot(a: Vec3, b: Vec3) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// `q v q⁻¹` for a unit quaternion.
#[inline]
fn qrot(q: Quat, v: Vec3) -> Vec3 {
    let u = [q[1], q[2], q[3]];
    let t = cross(u, v);
    let t = [2.0 * t[0], 2.0 * t[1], 2.0 * t[2]];
    let ut = cross(u, t);
    [
        v[0] + q[0] * t[0] + ut[0],
        v[1] + q[0] * t[1] + ut[1],
        v[2] + q[0] * t[2] + ut[2],
    ]
}

#[inline]
fn conj(q: Quat) -> Quat {
    [q[0], -q[1], -q[2], -q[3]]
}

/// Normalise; a degenerate quaternion (cannot happen with checked inputs) becomes the identity.
#[inline]
fn qnormalise(q: Quat) -> Quat {
    let n2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
    if !(n2 > 1e-20 && n2.is_finite()) {
        return IDENTITY;
    }
    let s = 1.0 / libm::sqrtf(n2);
    [q[0] * s, q[1] * s, q[2] * s, q[3] * s]
}

/// The unit quaternion of rotation vector `r` (rad); exact to fourth order for small angles.
#[inline]
fn rotvec_quat(r: Vec3) -> Quat {
    let a2 = dot(r, r);
    if a2 < 0.25 {
        // cos(a/2) and sin(a/2)/a by their series: no trigonometry per sample.
        let c = 1.0 - a2 / 8.0 + a2 * a2 / 384.0;
        let s = 0.5 - a2 / 48.0;
        [c, r[0] * s, r[1] * s, r[2] * s]
    } else {
        let a = libm::sqrtf(a2);
        let s = libm::sinf(0.5 * a) / a;
        [libm::cosf(0.5 * a), r[0] * s, r[1] * s, r[2] * s]
    }
}

/// A rotation about the vertical by `angle`.
#[inline]
fn z_rotation(angle: f32) -> Quat {
    rotvec_quat([0.0, 0.0, angle])
}

impl QuaternionFilter {
    /// A filter at the identity orientation; the first sample sets its inclination, the first
    /// field sample its heading.
    pub fn new(config: QuaternionConfig) -> Result<QuaternionFilter, InvalidQuaternionConfig> {
        if config.is_valid() {
            Ok(QuaternionFilter::with_valid_config(config))
        } else {
            Err(InvalidQuaternionConfig)
        }
    }

    fn with_valid_config(config: QuaternionConfig) -> QuaternionFilter {
        let var0 = (config.bias_sigma_init_dps * DEG) * (config.bias_sigma_init_dps * DEG);
        QuaternionFilter {
            config,
            gains: Gains::new(&config, 0.01),
            q_gyr: IDENTITY,
            q_inc: IDENTITY,
            q_delta: IDENTITY,
            q_out: IDENTITY,
            acc_lp: [[0.0; 3]; 2],
            initialised: false,
            bias: [0.0; 3],
            bias_p: [[var0, 0.0, 0.0], [0.0, var0, 0.0], [0.0, 0.0, var0]],
            acc_bias: BiasAccumulator::default(),
            c_lp: [[[0.0; 3]; 2]; 2],
            cb_lp: [[0.0; 2]; 2],
            c_started: false,
            rest_gyro_lp: [0.0; 3],
            rest_acc_lp: [0.0; 3],
            rest_time: 0.0,
            rest: false,
            rest_started: false,
            rest_field_lp: [0.0; 3],
            rest_field_anchor: [0.0; 3],
            rest_field_valid: false,
            run_time: 0.0,
            mag: MagState::default(),
            compass_dt: 0.0,
            compass_seen: false,
            compass_tilt_dt: 0.0,
            head_dt: 0.0,
            h_lp: [0.0; 3],
            hb_lp: 0.0,
            h_started: false,
            rate_now: 0.0,
        }
    }

    /// The configuration.
    pub fn config(&self) -> QuaternionConfig {
        self.config
    }

    /// The gyro bias estimate, rad/s, board axes.
    pub fn bias(&self) -> [f32; 3] {
        self.bias
    }

    /// Standard deviation of the bias estimate per axis, rad/s.
    pub fn bias_sigma(&self) -> [f32; 3] {
        let p = &self.bias_p;
        [
            libm::sqrtf(p[0][0].max(0.0)),
            libm::sqrtf(p[1][1].max(0.0)),
            libm::sqrtf(p[2][2].max(0.0)),
        ]
    }

    /// Whether the rest detector currently sees the board at rest.
    pub fn at_rest(&self) -> bool {
        self.rest
    }

    /// Whether the latest field sample was judged magnetically disturbed (and not used).
    pub fn mag_disturbed(&self) -> bool {
        self.mag.disturbed
    }

    /// The 6-axis estimate (heading arbitrary but continuous), board → E'.
    pub fn orientation_six_axis(&self) -> UnitQuaternion<f32> {
        to_unit(qmul(self.q_inc, self.q_gyr))
    }

    fn check(sample: &ImuSample) -> Result<(), SampleError> {
        sample.check_common()?;
        if !sample.accel.iter().all(|a| a.is_finite()) {
            return Err(SampleError::NonFiniteAccel);
        }
        if let Some(m) = sample.mag {
            if !m.iter().all(|v| v.is_finite()) {
                return Err(SampleError::NonFiniteMag);
            }
        }
        Ok(())
    }

    fn gyro_step(&mut self, gyro: Vec3, dt: f32) {
        let w = [
            gyro[0] - self.bias[0],
            gyro[1] - self.bias[1],
            gyro[2] - self.bias[2],
        ];
        let d = rotvec_quat([w[0] * dt, w[1] * dt, w[2] * dt]);
        self.q_gyr = qnormalise(qmul(self.q_gyr, d));
    }

    /// Low-pass the specific force in I and turn `q_inc` so that it points up. Returns the
    /// correction as a rotation vector in E' (x, y), rad.
    fn accel_step(&mut self, accel: Vec3, k: f32) -> Option<[f32; 2]> {
        if dot(accel, accel) < 1e-6 {
            return None;
        }
        let a_i = qrot(self.q_gyr, accel);
        let first = !self.initialised;
        if first {
            self.acc_lp = [a_i, a_i];
            self.initialised = true;
        } else {
            for j in 0..3 {
                self.acc_lp[0][j] += k * (a_i[j] - self.acc_lp[0][j]);
                self.acc_lp[1][j] += k * (self.acc_lp[0][j] - self.acc_lp[1][j]);
            }
        }
        let a_e = qrot(self.q_inc, self.acc_lp[1]);
        let n2 = dot(a_e, a_e);
        if n2 < 1e-6 {
            return None;
        }
        let inv = 1.0 / libm::sqrtf(n2);
        let (ax, ay, az) = (a_e[0] * inv, a_e[1] * inv, a_e[2] * inv);
        // Shortest arc from a to +z: q ∝ [1 + a·z, a × z] (a × z = (a_y, −a_x, 0)).
        let w = 1.0 + az;
        if w < 1e-6 {
            // Filtered gravity exactly down (only possible at start-up): turn about x by π.
            self.q_inc = qnormalise(qmul([0.0, 1.0, 0.0, 0.0], self.q_inc));
            return None;
        }
        let corr = qnormalise([w, ay, -ax, 0.0]);
        self.q_inc = qnormalise(qmul(corr, self.q_inc));
        if first {
            // The initial alignment is no drift measurement.
            return None;
        }
        // Rotation vector ≈ 2·(x, y)/w for the small corrections of steady operation.
        Some([2.0 * corr[1] / corr[0], 2.0 * corr[2] / corr[0]])
    }

    /// Low-pass the rows x and y of the rotation board → E' (the bias measurement model).
    fn model_step(&mut self, q: Quat, k: f32) {
        let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
        let rows = [
            [
                1.0 - 2.0 * (y * y + z * z),
                2.0 * (x * y - w * z),
                2.0 * (x * z + w * y),
            ],
            [
                2.0 * (x * y + w * z),
                1.0 - 2.0 * (x * x + z * z),
                2.0 * (y * z - w * x),
            ],
        ];
        // The bias the gyro was corrected with, as the drift it removes: R·b̂ (rows x, y).
        let cb = [dot(rows[0], self.bias), dot(rows[1], self.bias)];
        if !self.c_started {
            self.c_started = true;
            self.c_lp = [rows, rows];
            self.cb_lp = [cb, cb];
            return;
        }
        for i in 0..2 {
            for j in 0..3 {
                self.c_lp[0][i][j] += k * (rows[i][j] - self.c_lp[0][i][j]);
                self.c_lp[1][i][j] += k * (self.c_lp[0][i][j] - self.c_lp[1][i][j]);
            }
            self.cb_lp[0][i] += k * (cb[i] - self.cb_lp[0][i]);
            self.cb_lp[1][i] += k * (self.cb_lp[0][i] - self.cb_lp[1][i]);
        }
    }

    fn rest_step(&mut self, gyro: Vec3, accel: Vec3, dt: f32) {
        let c = &self.config;
        let k = self.gains.rest;
        if !self.rest_started {
            self.rest_started = true;
            self.rest_gyro_lp = gyro;
            self.rest_acc_lp = accel;
        }
        let mut dg = 0.0;
        let mut da = 0.0;
        let mut glp = 0.0;
        for j in 0..3 {
            self.rest_gyro_lp[j] += k * (gyro[j] - self.rest_gyro_lp[j]);
            self.rest_acc_lp[j] += k * (accel[j] - self.rest_acc_lp[j]);
            dg += (gyro[j] - self.rest_gyro_lp[j]) * (gyro[j] - self.rest_gyro_lp[j]);
            da += (accel[j] - self.rest_acc_lp[j]) * (accel[j] - self.rest_acc_lp[j]);
            glp += self.rest_gyro_lp[j] * self.rest_gyro_lp[j];
        }
        let thg = c.rest_th_gyro_dps * DEG;
        let bmax = c.bias_max_dps * DEG;
        let still = dg < thg * thg && da < c.rest_th_acc * c.rest_th_acc && glp < bmax * bmax;
        if still && self.rest_time == 0.0 {
            self.rest_field_anchor = self.rest_field_lp;
        }
        let (f, a) = (self.rest_field_lp, self.rest_field_anchor);
        // cos ∠(f, a) ≥ cos th, squared to avoid the root (th < 90°, so the dot must be > 0).
        let fa = dot(f, a);
        let cth = self.gains.rest_field_cos;
        let field_still =
            !self.rest_field_valid || (fa > 0.0 && fa * fa >= cth * cth * dot(f, f) * dot(a, a));
        if still && field_still {
            self.rest_time += dt;
            self.rest = self.rest_time >= c.rest_min_time;
        } else {
            self.rest_time = 0.0;
            self.rest = false;
        }
    }

    /// Low-pass the field direction (unit, board axes) for the rest detector.
    fn rest_field_step(&mut self, dir: Vec3, k: f32) {
        if !self.rest_field_valid {
            self.rest_field_valid = true;
            self.rest_field_lp = dir;
            self.rest_field_anchor = dir;
            return;
        }
        for j in 0..3 {
            self.rest_field_lp[j] += k * (dir[j] - self.rest_field_lp[j]);
        }
    }

    /// Collect this sample's bias measurement; apply the period's when it is complete.
    /// `correction`: the inclination correction (rad, E' x and y) and the time it covers, s.
    fn bias_collect(&mut self, correction: Option<([f32; 2], f32)>, gyro: Vec3, dt: f32) {
        let acc = &mut self.acc_bias;
        acc.time += dt;
        if self.rest && self.config.rest_bias {
            for j in 0..3 {
                acc.gyro[j] += self.rest_gyro_lp[j];
            }
            acc.rest_n += 1;
        } else if let (Some((r, span)), true) = (
            correction,
            // The low-pass filters' start-up transient is no drift measurement either.
            self.config.motion_bias && self.run_time > self.config.tau_acc,
        ) {
            // The correction rate is the low-passed drift −R e: model it with R through the same
            // low-pass filter, so measurement and model share the filter's delay.
            let c = &self.c_lp[1];
            for j in 0..3 {
                acc.c[0][j] += c[0][j];
                acc.c[1][j] += c[1][j];
            }
            // A residual bias e = b − b̂ turns I at −R e, which the low-pass filter delays: the
            // correction rate is −LP(R b) + LP(R b̂). So z = −rate + LP(R b̂) measures LP(R)·b,
            // consistent however b̂ changed within the filter's memory.
            acc.z[0] += self.cb_lp[1][0] - r[0] / span;
            acc.z[1] += self.cb_lp[1][1] - r[1] / span;
            acc.rate += libm::sqrtf(dot(gyro, gyro));
            acc.motion_n += 1;
        }
        if acc.time >= self.config.bias_update_period {
            let a = *acc;
            self.acc_bias = BiasAccumulator::default();
            self.bias_apply(&a);
        }
    }

    fn bias_apply(&mut self, a: &BiasAccumulator) {
        let c = self.config;
        let var0 = (c.bias_sigma_init_dps * DEG) * (c.bias_sigma_init_dps * DEG);
        // Prediction: random walk, variance bounded by the initial one.
        let grow = var0 * a.time / c.bias_forgetting_time;
        for j in 0..3 {
            self.bias_p[j][j] = (self.bias_p[j][j] + grow).min(var0);
        }
        if a.rest_n > 0 {
            let n = a.rest_n as f32;
            let r = (c.bias_sigma_rest_dps * DEG) * (c.bias_sigma_rest_dps * DEG);
            // Direct measurement of b: K = P (P + R I)⁻¹.
            let m = [a.gyro[0] / n, a.gyro[1] / n, a.gyro[2] / n];
            let innov = [
                m[0] - self.bias[0],
                m[1] - self.bias[1],
                m[2] - self.bias[2],
            ];
            let mut s = self.bias_p;
            for (j, row) in s.iter_mut().enumerate() {
                row[j] += r;
            }
            if let Some(si) = inv3(&s) {
                let k = mat3_mul(&self.bias_p, &si);
                let db = mat3_vec(&k, innov);
                let kp = mat3_mul(&k, &self.bias_p);
                for j in 0..3 {
                    self.bias[j] += db[j];
                    for l in 0..3 {
                        self.bias_p[j][l] -= kp[j][l];
                    }
                }
            }
        }
        if a.motion_n > 0 {
            let n = a.motion_n as f32;
            let cm = [
                [a.c[0][0] / n, a.c[0][1] / n, a.c[0][2] / n],
                [a.c[1][0] / n, a.c[1][1] / n, a.c[1][2] / n],
            ];
            let bmax = c.bias_max_dps * DEG;
            // Innovation: measured minus predicted LP(R)·b̂.
            let z = [
                a.z[0] / n - dot(cm[0], self.bias),
                a.z[1] / n - dot(cm[1], self.bias),
            ];
            if z[0].abs() < 4.0 * bmax && z[1].abs() < 4.0 * bmax {
                let sigma = c.bias_sigma_motion_dps
                    * DEG
                    * (1.0 + a.rate / n / (c.bias_motion_rate_ref_dps * DEG));
                let r = sigma * sigma;
                // PCᵀ (3×2), S = C P Cᵀ + R (2×2).
                let p = &self.bias_p;
                let mut pct = [[0.0f32; 2]; 3];
                for (j, row) in pct.iter_mut().enumerate() {
                    for (i, v) in row.iter_mut().enumerate() {
                        *v = dot(p[j], cm[i]);
                    }
                }
                let s00 = dot(cm[0], [pct[0][0], pct[1][0], pct[2][0]]) + r;
                let s01 = dot(cm[0], [pct[0][1], pct[1][1], pct[2][1]]);
                let s10 = dot(cm[1], [pct[0][0], pct[1][0], pct[2][0]]);
                let s11 = dot(cm[1], [pct[0][1], pct[1][1], pct[2][1]]) + r;
                let det = s00 * s11 - s01 * s10;
                if det.is_finite() && det.abs() > 1e-30 {
                    let si = [[s11 / det, -s01 / det], [-s10 / det, s00 / det]];
                    let mut k = [[0.0f32; 2]; 3];
                    for j in 0..3 {
                        for i in 0..2 {
                            k[j][i] = pct[j][0] * si[0][i] + pct[j][1] * si[1][i];
                        }
                    }
                    let mut newp = self.bias_p;
                    for j in 0..3 {
                        self.bias[j] += k[j][0] * z[0] + k[j][1] * z[1];
                        for l in 0..3 {
                            // P −= K C P = K (P Cᵀ)ᵀ.
                            newp[j][l] -= k[j][0] * pct[l][0] + k[j][1] * pct[l][1];
                        }
                    }
                    self.bias_p = newp;
                }
            }
        }
        if a.head_n > 0 && a.rest_n == 0 {
            let n = a.head_n as f32;
            let c3 = [a.c3[0] / n, a.c3[1] / n, a.c3[2] / n];
            let nu = a.z3 / n - dot(c3, self.bias);
            let bmax = c.bias_max_dps * DEG;
            if nu.abs() < 4.0 * bmax {
                let rate = a.head_rate / n;
                let sigma = c.bias_sigma_heading_dps
                    * DEG
                    * (1.0 + rate / (c.bias_motion_rate_ref_dps * DEG));
                let pc = mat3_vec(&self.bias_p, c3);
                let s = dot(c3, pc) + sigma * sigma;
                if s.is_finite() && s > 1e-30 {
                    for j in 0..3 {
                        self.bias[j] += pc[j] / s * nu;
                        for l in 0..3 {
                            self.bias_p[j][l] -= pc[j] * pc[l] / s;
                        }
                    }
                }
            }
        }
        for b in self.bias.iter_mut() {
            *b = b.clamp(-c.bias_max_dps * DEG, c.bias_max_dps * DEG);
        }
        // Keep P symmetric against rounding.
        for j in 0..3 {
            for l in (j + 1)..3 {
                let m = 0.5 * (self.bias_p[j][l] + self.bias_p[l][j]);
                self.bias_p[j][l] = m;
                self.bias_p[l][j] = m;
            }
        }
    }

    /// Heading correction towards the horizontal direction of `field_e` (a field or north
    /// vector in E'), with gain `k` (or the start-up `1/n` if larger).
    fn heading_step(&mut self, q6: Quat, field_e: Vec3, k: f32) {
        let qd = self.q_delta;
        // Rotate the horizontal part by q_δ: cos δ = w² − z², sin δ = 2wz.
        let (cd, sd) = (qd[0] * qd[0] - qd[3] * qd[3], 2.0 * qd[0] * qd[3]);
        let mx = cd * field_e[0] - sd * field_e[1];
        let my = sd * field_e[0] + cd * field_e[1];
        if mx * mx + my * my < 1e-12 {
            return;
        }
        // The turn about up that brings the field's horizontal part onto north (+y).
        self.mag.count = self.mag.count.saturating_add(1);
        let steady = k >= 1.0 / self.mag.count as f32;
        let k = k.max(1.0 / self.mag.count as f32);
        let err = if my > 4.0 * mx.abs() {
            // Small error (< 14°), the steady state: atan by its series to x⁷ (error < 1e-6 rad,
            // then scaled by k ≪ 1), cheaper than atan2.
            let x = mx / my;
            let x2 = x * x;
            x * (1.0 - x2 * (1.0 / 3.0 - x2 * (0.2 - x2 / 7.0)))
        } else {
            libm::atan2f(mx, my)
        };
        self.heading_bias_collect(q6, k * err, k, steady);
        // Rotations about z compose like complex numbers (w + i·z).
        let r = z_rotation(k * err);
        let (w, z) = (r[0] * qd[0] - r[3] * qd[3], r[0] * qd[3] + r[3] * qd[0]);
        let n = 1.0 / libm::sqrtf(w * w + z * z);
        self.q_delta = [w * n, 0.0, 0.0, z * n];
    }

    /// The heading correction `angle` (rad, about up, gain `k`) as a measurement of the
    /// vertical bias component, modelled like the inclination's: a residual bias `e` turns the
    /// heading at −r₃·e (r₃ the vertical row of board → E'), and the first-order correction
    /// filter passes it as `angle / Δt = −LP(r₃·e)`, so `LP(r₃·b̂) − angle/Δt` measures
    /// `LP(r₃)·b`. Without it the vertical bias is observed only at rest, and the heading lags
    /// its drift by bias · `tau_compass` (tens of degrees with datasheet-calibrated gyros).
    fn heading_bias_collect(&mut self, q6: Quat, angle: f32, k: f32, steady: bool) {
        let (w, x, y, z) = (q6[0], q6[1], q6[2], q6[3]);
        let r3 = [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ];
        let rb = dot(r3, self.bias);
        if !self.h_started {
            self.h_started = true;
            self.h_lp = r3;
            self.hb_lp = rb;
        } else {
            for j in 0..3 {
                self.h_lp[j] += k * (r3[j] - self.h_lp[j]);
            }
            self.hb_lp += k * (rb - self.hb_lp);
        }
        let span = self.head_dt;
        self.head_dt = 0.0;
        let c = &self.config;
        if steady && c.heading_bias && self.run_time > c.tau_acc && span > 0.0 {
            let a = &mut self.acc_bias;
            for j in 0..3 {
                a.c3[j] += self.h_lp[j];
            }
            a.z3 += self.hb_lp - angle / span;
            a.head_rate += self.rate_now;
            a.head_n += 1;
        }
    }

    fn mag_step(&mut self, q6: Quat, mag: Vec3, gyro: Vec3, dt: f32) {
        let norm = libm::sqrtf(dot(mag, mag));
        if norm <= 1e-6 {
            return;
        }
        let m_e = qrot(q6, mag);
        let dip = libm::atan2f(-m_e[2], libm::sqrtf(m_e[0] * m_e[0] + m_e[1] * m_e[1]));
        let c = self.config;
        let g = self.gains;
        let s = &mut self.mag;
        if !s.have_ref {
            s.have_ref = true;
            s.ref_norm = norm;
            s.ref_dip = dip;
            s.norm_lp = norm;
            s.dip_lp = dip;
            s.cand_norm = norm;
            s.cand_dip = dip;
        } else {
            s.norm_lp += g.mag_detect * (norm - s.norm_lp);
            s.dip_lp += g.mag_detect * (dip - s.dip_lp);
        }
        let th_dip = c.mag_th_dip_deg * DEG;
        let ok = (s.norm_lp - s.ref_norm).abs() < c.mag_th_norm * s.ref_norm
            && (s.dip_lp - s.ref_dip).abs() < th_dip;
        let mut gain = g.mag;
        if ok {
            s.disturbed = false;
            s.disturbed_time = 0.0;
            s.ref_norm += g.mag_ref * (s.norm_lp - s.ref_norm);
            s.ref_dip += g.mag_ref * (s.dip_lp - s.ref_dip);
            s.cand_norm = s.norm_lp;
            s.cand_dip = s.dip_lp;
            s.cand_time = 0.0;
            s.cand_rotation = 0.0;
        } else {
            s.disturbed = true;
            s.disturbed_time += dt;
            // Watch the new field: homogeneous if its norm and dip hold while the board turns.
            if (s.norm_lp - s.cand_norm).abs() < c.mag_th_norm * s.cand_norm
                && (s.dip_lp - s.cand_dip).abs() < th_dip
            {
                s.cand_time += dt;
                s.cand_rotation += libm::sqrtf(dot(gyro, gyro)) * dt;
                s.cand_norm += g.mag_ref * (s.norm_lp - s.cand_norm);
                s.cand_dip += g.mag_ref * (s.dip_lp - s.cand_dip);
            } else {
                s.cand_norm = s.norm_lp;
                s.cand_dip = s.dip_lp;
                s.cand_time = 0.0;
                s.cand_rotation = 0.0;
            }
            if s.cand_time >= c.mag_new_time
                && s.cand_rotation >= c.mag_new_min_gyro_dps * DEG * s.cand_time
            {
                s.ref_norm = s.cand_norm;
                s.ref_dip = s.cand_dip;
                s.disturbed = false;
                s.disturbed_time = 0.0;
            } else if s.disturbed_time >= c.mag_max_rejection_time {
                gain /= c.mag_rejection_factor;
            } else {
                return;
            }
        }
        self.heading_step(q6, m_e, gain);
    }

    fn compass_step(&mut self, q6: Quat, reading: CompassReading) {
        let dt = self.compass_dt;
        self.compass_dt = 0.0;
        let qc = board_orientation(from_words(reading.words), reading.frame);
        let qc = [qc.w, qc.i, qc.j, qc.k];
        // Board axes: the compass' up and north; our up.
        let up_c = qrot(conj(qc), [0.0, 0.0, 1.0]);
        let up = qrot(conj(q6), [0.0, 0.0, 1.0]);
        let cos_max = libm::cosf(self.config.compass_max_tilt_deg * DEG);
        if dot(up_c, up) < cos_max {
            return;
        }
        let tau = if self.config.compass_inclination {
            self.config.tau_compass_own_tilt
        } else {
            self.config.tau_compass
        };
        let k = dt / (tau + dt);
        // The recovery trusts our tilt over the compass': with the compass' own tilt as the
        // inclination reference ours is only its lagged copy, and the recovery would turn the
        // lag (gyro bias · tau_acc_compass) into tan(dip) times as much heading error.
        if !self.config.compass_dip_correction || self.config.compass_inclination {
            let north = qrot(conj(qc), [0.0, 1.0, 0.0]);
            self.heading_step(q6, qrot(q6, north), k);
            return;
        }
        // The compass' east axis in E': perpendicular to the field m = cos I·n − sin I·up
        // (its heading is the field's horizontal direction in its own level frame), so with
        // e = ρ·ê + e_z·up and n = cos φ·ê + sin φ·(up × ê): ρ·cos φ = tan I · e_z.
        let e = qrot(q6, qrot(conj(qc), [1.0, 0.0, 0.0]));
        let rho = libm::sqrtf(e[0] * e[0] + e[1] * e[1]);
        if rho < 1e-3 {
            return;
        }
        let cos_phi = self.gains.tan_dip * e[2] / rho;
        // Beyond this the recovery amplifies word noise more than 1.4× (sin φ < 0.7).
        if cos_phi.abs() > 0.7 {
            return;
        }
        let sin_phi = libm::sqrtf(1.0 - cos_phi * cos_phi);
        let (ex, ey) = (e[0] / rho, e[1] / rho);
        let north = [
            cos_phi * ex - sin_phi * ey,
            cos_phi * ey + sin_phi * ex,
            0.0,
        ];
        self.heading_step(q6, north, k);
    }
}

fn to_unit(q: Quat) -> UnitQuaternion<f32> {
    UnitQuaternion::new_unchecked(Quaternion::new(q[0], q[1], q[2], q[3]))
}

fn mat3_mul(a: &[[f32; 3]; 3], b: &[[f32; 3]; 3]) -> [[f32; 3]; 3] {
    let mut m = [[0.0; 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    m
}

fn mat3_vec(a: &[[f32; 3]; 3], v: Vec3) -> Vec3 {
    [dot(a[0], v), dot(a[1], v), dot(a[2], v)]
}

fn inv3(m: &[[f32; 3]; 3]) -> Option<[[f32; 3]; 3]> {
    let c0 = cross(m[1], m[2]);
    let det = dot(m[0], c0);
    if !(det.is_finite() && det.abs() > 1e-36) {
        return None;
    }
    let c1 = cross(m[2], m[0]);
    let c2 = cross(m[0], m[1]);
    let d = 1.0 / det;
    // The inverse's columns are the cofactor rows.
    Some([
        [c0[0] * d, c1[0] * d, c2[0] * d],
        [c0[1] * d, c1[1] * d, c2[1] * d],
        [c0[2] * d, c1[2] * d, c2[2] * d],
    ])
}

impl OrientationEstimator for QuaternionFilter {
    fn update(&mut self, sample: &ImuSample) -> Result<(), SampleError> {
        Self::check(sample)?;
        let dt = sample.dt;
        if dt != self.gains.dt {
            self.gains = Gains::new(&self.config, dt);
        }
        self.run_time = (self.run_time + dt).min(1.0e6);
        self.gyro_step(sample.gyro, dt);
        let accel_usable = dot(sample.accel, sample.accel) <= ACCEL_LIMIT * ACCEL_LIMIT;
        self.compass_dt += dt;
        self.head_dt += dt;
        self.rate_now = libm::sqrtf(dot(sample.gyro, sample.gyro));
        let mag_usable = sample.mag.filter(|m| dot(*m, *m) <= MAG_LIMIT * MAG_LIMIT);
        if let Some(m) = mag_usable {
            let n2 = dot(m, m);
            if n2 > 1e-12 {
                let inv = 1.0 / libm::sqrtf(n2);
                self.rest_field_step([m[0] * inv, m[1] * inv, m[2] * inv], self.gains.rest);
            }
        } else if let Some(c) = sample.compass {
            let qc = board_orientation(from_words(c.words), c.frame);
            let north = qrot(conj([qc.w, qc.i, qc.j, qc.k]), [0.0, 1.0, 0.0]);
            let span = self.compass_dt;
            self.rest_field_step(north, span / (self.config.rest_tau + span));
        }
        if accel_usable {
            self.rest_step(sample.gyro, sample.accel, dt);
        } else {
            self.rest_time = 0.0;
            self.rest = false;
        }
        self.compass_seen |= sample.compass.is_some() && sample.mag.is_none();
        // The inclination reference of this sample, the low-pass gain and the time it covers.
        let reference = if self.config.compass_inclination && self.compass_seen {
            self.compass_tilt_dt += dt;
            match sample.compass {
                Some(c) if sample.mag.is_none() => {
                    let span = self.compass_tilt_dt;
                    self.compass_tilt_dt = 0.0;
                    let qc = board_orientation(from_words(c.words), c.frame);
                    let up = qrot(conj([qc.w, qc.i, qc.j, qc.k]), [0.0, 0.0, 9.81]);
                    let k = 1.0 - libm::expf(-span / (0.5 * self.config.tau_acc_compass));
                    Some((up, k, span))
                }
                _ => None,
            }
        } else if accel_usable {
            Some((sample.accel, self.gains.acc, dt))
        } else {
            None
        };
        let corr = reference.and_then(|(a, k, span)| self.accel_step(a, k).map(|r| (r, span)));
        // Board → E', shared by the bias model and the heading steps.
        let q6 = qmul(self.q_inc, self.q_gyr);
        if let (true, Some((_, k, _))) = (self.config.motion_bias, reference) {
            // The bias model's low-pass runs with the inclination filter it describes.
            self.model_step(q6, k);
        }
        self.bias_collect(corr, sample.gyro, dt);
        if sample.mag.is_some() {
            // An absurd field (beyond MAG_LIMIT) is skipped, not replaced by the compass.
            if let Some(m) = mag_usable {
                self.mag_step(q6, m, sample.gyro, dt);
            }
        } else if let Some(c) = sample.compass {
            self.compass_step(q6, c);
        }
        self.q_out = qmul(self.q_delta, q6);
        Ok(())
    }

    fn orientation(&self) -> UnitQuaternion<f32> {
        to_unit(self.q_out)
    }

    fn reset(&mut self) {
        *self = QuaternionFilter::with_valid_config(self.config);
    }

    fn name(&self) -> &'static str {
        "quaternion"
    }
}
