//! Parameters of the quaternion filter and the per-dt gains derived from them.

use super::DEG;

/// Time constant of the linear-acceleration activity that stretches the accelerometer low-pass
/// ([`QuaternionConfig::accel_trust_ref`]), s: about one back-and-forth of a limb or a body.
pub(super) const ACCEL_ACTIVITY_TAU: f32 = 1.0;

/// Parameters of [`QuaternionFilter`]. Defaults are one set, developed on the six BROAD trials
/// and used for every sensor; docs/filter.md gives their leave-one-trial-out figures.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "std", serde(default, deny_unknown_fields))]
pub struct QuaternionConfig {
    /// Time constant of the accelerometer low-pass filter in the almost-inertial frame, s
    /// (each of the two first-order stages has half of it). Longer rejects more linear
    /// acceleration; shorter corrects gyro drift faster. Default 4 s.
    pub tau_acc: f32,
    /// Linear acceleration that has doubled the accelerometer low-pass' time constant, m/s²
    /// (RMS, over about 1 s, of the specific force's deviation from the filtered
    /// gravity in I): `tau = tau_acc · (1 + rms / accel_trust_ref)`, at most
    /// `accel_trust_max · tau_acc`. The low-pass passes about 1/(ωτ)² of a back-and-forth
    /// translation at ω, so a longer time constant while the body is being accelerated keeps
    /// translations out of the inclination; at rest and in slow motion `tau_acc` keeps the gyro
    /// drift corrected. Not used on the garment's learnt-offset path (`compass_inclination`
    /// with compass words), where the departure also holds the tilt lag of datasheet gyros.
    /// Default 2 (chosen on `fusion/tests/broad_like.rs`).
    pub accel_trust_ref: f32,
    /// Largest stretch of the accelerometer time constant (≥ 1; 1: none). Default 1 (off):
    /// 4 removes simulated translations (`fusion/tests/broad_like.rs`, fast 7.85° → 0.90°) but
    /// the leave-one-out procedure rejects it on BROAD in every fold (its fast trials: the
    /// departure from the filtered gravity also holds gyro errors in fast rotation, and a longer
    /// time constant lets them tilt the estimate; docs/filter.md).
    pub accel_trust_max: f32,
    /// Time constant of the heading correction from the magnetometer, s. Default 15 s (the
    /// choice of the leave-one-out procedure on all six BROAD trials, docs/filter.md).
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
    /// With compass words and no magnetometer (the garment): the accelerometer's board-fixed
    /// offset is learnt against the HMC6343's factory-calibrated tilt at quasi-static moments
    /// and removed before the accelerometer is used (`accel_offset.rs`; the ADXL345's 0 g
    /// offsets, 40 mg ≈ 2.3° 1σ per axis, are not removed by datasheet calibration). The
    /// compass' tilt itself is no inclination reference in sustained acceleration (a normalised,
    /// 10-Hz, up to 100-ms-old direction). Default true; the daemon turns it off for a sensor
    /// whose accelerometer has a fitted calibration.
    pub compass_inclination: bool,
    /// Time constant of the accelerometer low-pass filter in the almost-inertial frame with
    /// `compass_inclination`, s (the garment's 10-bit gyros with datasheet calibration drift
    /// faster than a raw-magnetometer IMU's, so it is shorter than `tau_acc`). Default 1 s
    /// (tuned on `tier2 simulate`).
    pub tau_acc_compass: f32,
    /// Time constant with which the accelerometer's offset follows the compass' tilt at
    /// quasi-static moments (garment, `compass_inclination`), s of such moments. Default 5.
    pub tau_accel_offset: f32,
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
    /// Estimate a board-fixed field offset (hard iron: a calibration residual, a magnet that
    /// travels with the sensor) online and remove it (`hard_iron.rs`). Default true.
    pub hard_iron: bool,
    /// Length of the hard-iron fit's sliding window, s. Default 20.
    pub hard_iron_time: f32,
    /// A hard-iron fit is used only if the corrected field's norm then varies by at most this
    /// (RMS, relative). Default 0.02.
    pub hard_iron_max_residual: f32,
    /// … and if the field has spread at least this far (relative to its norm, standard
    /// deviation in the least-spread direction) within the forgetting time. Default 0.2.
    pub hard_iron_min_spread: f32,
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
        accel_trust_ref: 2.0,
        accel_trust_max: 1.0,
        tau_mag: 15.0,
        tau_compass: 5.0,
        tau_compass_own_tilt: 0.5,
        compass_inclination: true,
        tau_acc_compass: 1.0,
        tau_accel_offset: 5.0,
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
        hard_iron: true,
        hard_iron_time: 20.0,
        hard_iron_max_residual: 0.02,
        hard_iron_min_spread: 0.2,
        compass_max_tilt_deg: 10.0,
        compass_dip_deg: 65.0,
        compass_dip_correction: true,
    };

    /// Whether every parameter is usable: time constants, thresholds and standard deviations
    /// finite and positive (the rejection factor and `accel_trust_max` ≥ 1).
    pub fn is_valid(&self) -> bool {
        let pos = |v: f32| v.is_finite() && v > 0.0;
        [
            self.tau_acc,
            self.accel_trust_ref,
            self.tau_mag,
            self.tau_compass,
            self.tau_compass_own_tilt,
            self.tau_acc_compass,
            self.tau_accel_offset,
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
            self.hard_iron_time,
            self.hard_iron_max_residual,
            self.hard_iron_min_spread,
        ]
        .iter()
        .all(|v| pos(*v))
            && self.compass_dip_deg.is_finite()
            && self.compass_dip_deg.abs() < 85.0
            && self.mag_rejection_factor.is_finite()
            && self.mag_rejection_factor >= 1.0
            && self.accel_trust_max.is_finite()
            && self.accel_trust_max >= 1.0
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
             the rejection factor and accel_trust_max >= 1",
        )
    }
}

#[cfg(feature = "std")]
impl std::error::Error for InvalidQuaternionConfig {}

/// Per-dt filter coefficients (recomputed only when dt changes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Gains {
    pub(super) dt: f32,
    pub(super) acc: f32,
    pub(super) acc_compass: f32,
    pub(super) rest: f32,
    pub(super) accel_activity: f32,
    pub(super) mag: f32,
    pub(super) mag_detect: f32,
    pub(super) mag_ref: f32,
    pub(super) rest_field_cos: f32,
    pub(super) tan_dip: f32,
}

impl Gains {
    pub(super) fn new(c: &QuaternionConfig, dt: f32) -> Gains {
        let k = |tau: f32| 1.0 - libm::expf(-dt / tau);
        Gains {
            dt,
            acc: k(0.5 * c.tau_acc),
            acc_compass: k(0.5 * c.tau_acc_compass),
            rest: k(c.rest_tau),
            accel_activity: k(ACCEL_ACTIVITY_TAU),
            mag: k(c.tau_mag),
            mag_detect: k(c.mag_tau_detect),
            mag_ref: k(c.mag_tau_ref),
            rest_field_cos: libm::cosf(c.rest_th_field_deg * DEG),
            tan_dip: libm::tanf(c.compass_dip_deg * DEG),
        }
    }
}
