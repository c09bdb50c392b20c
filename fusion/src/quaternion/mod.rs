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
//!   code). What the two stages still pass of a back-and-forth at ω, ≈ 1/(ωτ)², can be cut by
//!   stretching τ with the RMS linear acceleration seen in I
//!   ([`QuaternionConfig::accel_trust_ref`]; off by default, docs/filter.md says why).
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
//! Offline, [`smooth`] runs the filter forward, backward and forward again over a whole
//! recording and averages the two directions (a zero-phase version of the same corrections).
//!
//! Without a magnetometer and without compass words the filter runs in 6-axis mode: `q_δ`
//! stays where it is and heading drifts only with the unobservable vertical bias.
//!
//! Compass words (the garment's HMC6343): readings whose tilt disagrees with ours by more than
//! [`QuaternionConfig::compass_max_tilt_deg`] were tilt-compensated with a corrupted
//! (accelerated) gravity vector and are skipped. Norm and dip are not available from words.
//! With [`QuaternionConfig::compass_inclination`] (default; for an ADXL345 with datasheet values
//! only, whose 0 g offsets are off by up to ≈ 2.3°) the accelerometer's offset is learnt against
//! the reading's up direction at quasi-static moments and removed (`accel_offset.rs`), the
//! low-pass has the time constant [`QuaternionConfig::tau_acc_compass`], and the reading's north
//! axis is the heading reference.
//! Without it (a calibrated accelerometer: the daemon switches it off per sensor) the compass'
//! tilt errors, which turn its heading by tilt error · tan(dip), are undone: its east axis is
//! perpendicular to the field whatever tilt it assumed, so with our tilt and the site's dip
//! ([`QuaternionConfig::compass_dip_deg`]) the true north follows from it.

mod accel_offset;
mod bias;
mod compass_words;
mod config;
mod hard_iron;
mod inclination;
mod magnetic;
mod offline;
mod rest;
mod vecmath;

use core::f32::consts::PI;

use nalgebra::UnitQuaternion;

use crate::angles::board_orientation;
use crate::compass::from_words;
use crate::estimator::{ImuSample, OrientationEstimator, SampleError};

use accel_offset::AccelOffset;
use bias::BiasAccumulator;
use config::Gains;
pub use config::{InvalidQuaternionConfig, QuaternionConfig};
use hard_iron::{FitLimits, HardIron};
use magnetic::MagState;
pub use offline::smooth;
use vecmath::{conj, dot, qmul, qrot, to_unit, Quat, Vec3, IDENTITY};

pub(super) const DEG: f32 = PI / 180.0;
/// Larger specific forces (≈ 1000 g) or fields (200 × the earth's) are no measurement of the
/// vertical or of north; such samples only advance the gyro state (and squaring them stays
/// finite).
const ACCEL_LIMIT: f32 = 1.0e4;
const MAG_LIMIT: f32 = 1.0e4;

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
    /// Mean square of the linear acceleration (specific force minus filtered gravity), (m/s²)².
    lin_acc_ms: f32,
    /// The low-pass gain of the latest accelerometer step (stretched by `lin_acc_ms`).
    acc_gain: f32,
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
    /// Gyro and accelerometer were close to their low-pass values at the latest sample (the
    /// rest thresholds without the bias limit, not yet for `rest_min_time`).
    rest_steady: bool,
    rest_started: bool,
    /// Rest detector: low-pass field direction (board axes), its value when the current rest
    /// candidate began, whether a field has been seen.
    rest_field_lp: Vec3,
    rest_field_anchor: Vec3,
    rest_field_valid: bool,
    /// Time since the first sample, s (saturates; only compared with `tau_acc`).
    run_time: f32,
    mag: MagState,
    /// The online hard-iron fit.
    hard_iron: HardIron,
    /// Time since the last compass heading update, s.
    compass_dt: f32,
    /// Compass words have been seen (the garment): inclination from their tilt if configured.
    compass_seen: bool,
    /// Time since the last compass-tilt inclination update, s.
    compass_tilt_dt: f32,
    /// The accelerometer's offset, learnt against the compass' tilt.
    accel_offset: AccelOffset,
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
            lin_acc_ms: 0.0,
            acc_gain: 0.0,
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
            rest_steady: false,
            rest_started: false,
            rest_field_lp: [0.0; 3],
            rest_field_anchor: [0.0; 3],
            rest_field_valid: false,
            run_time: 0.0,
            mag: MagState::default(),
            hard_iron: HardIron::default(),
            compass_dt: 0.0,
            compass_seen: false,
            compass_tilt_dt: 0.0,
            accel_offset: AccelOffset::default(),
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

    /// The board-fixed field offset removed from the magnetometer, µT, once a fit was accepted.
    pub fn hard_iron(&self) -> Option<[f32; 3]> {
        self.hard_iron.valid.then_some(self.hard_iron.offset)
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
        let mut mag_usable = sample.mag.filter(|m| dot(*m, *m) <= MAG_LIMIT * MAG_LIMIT);
        if let (Some(m), true) = (mag_usable, self.config.hard_iron) {
            let limits = FitLimits {
                time: self.config.hard_iron_time,
                max_residual: self.config.hard_iron_max_residual,
                min_spread: self.config.hard_iron_min_spread,
            };
            self.hard_iron.feed(m, dt, &limits);
            mag_usable = Some(self.hard_iron.correct(m));
        }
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
            self.rest_steady = false;
        }
        self.compass_seen |= sample.compass.is_some() && sample.mag.is_none();
        // The inclination reference of this sample, the low-pass gain and the time it covers.
        let reference = if self.config.compass_inclination && self.compass_seen {
            // The garment: the accelerometer with its offset learnt from the compass' tilt
            // (accel_offset.rs says why not the compass' tilt itself).
            self.compass_tilt_dt += dt;
            if accel_usable {
                self.accel_offset.feed(sample.accel, self.rest_steady, dt);
            }
            if let (Some(c), None) = (sample.compass, sample.mag) {
                let span = self.compass_tilt_dt;
                self.compass_tilt_dt = 0.0;
                let qc = board_orientation(from_words(c.words), c.frame);
                let up = qrot(conj([qc.w, qc.i, qc.j, qc.k]), [0.0, 0.0, 1.0]);
                let k = span / (self.config.tau_accel_offset + span);
                self.accel_offset.compass_up(up, k);
            }
            accel_usable.then(|| {
                (
                    self.accel_offset.correct(sample.accel),
                    self.gains.acc_compass,
                    dt,
                )
            })
        } else if accel_usable {
            Some((sample.accel, self.gains.acc, dt))
        } else {
            None
        };
        // The stretch under linear acceleration is not used with the garment's learnt-offset
        // accelerometer: its activity measure there also sees the tilt lag the datasheet gyros
        // leave (docs/filter.md: natural motion, torso 1.56 → 1.80°).
        let max_stretch = if self.config.compass_inclination && self.compass_seen {
            1.0
        } else {
            self.config.accel_trust_max
        };
        let corr = reference
            .and_then(|(a, k, span)| self.accel_step(a, k, max_stretch).map(|r| (r, span)));
        // Board → E', shared by the bias model and the heading steps.
        let q6 = qmul(self.q_inc, self.q_gyr);
        if let (true, Some(_)) = (self.config.motion_bias, reference) {
            // The bias model's low-pass runs with the inclination filter it describes.
            self.model_step(q6, self.acc_gain);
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
