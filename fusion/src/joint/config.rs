//! The joint estimator's parameters: one set for every joint and trial (`JointConfig::DEFAULT`).

use super::error::InvalidJointConfig;

/// The joint's rotational degrees of freedom, which decide the constraints used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointDof {
    /// A hinge: one axis, fixed in both segments (knee, elbow flexion).
    Hinge,
    /// Two axes, one fixed in each segment (a universal joint; wrist, ankle).
    Universal,
    /// A ball joint (shoulder, hip): only the shared joint centre.
    Ball,
}

impl JointDof {
    /// From the number of rotational degrees of freedom (1, 2 or 3).
    pub fn from_count(n: u8) -> Option<JointDof> {
        match n {
            1 => Some(JointDof::Hinge),
            2 => Some(JointDof::Universal),
            3 => Some(JointDof::Ball),
            _ => None,
        }
    }
}

/// Noise levels and time constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointConfig {
    /// Orientation random walk of the relative orientation, rad/√s: both gyros' noise and
    /// bias drift together.
    pub orientation_walk: f64,
    /// Initial orientation sigma, rad (the frames are aligned at the start, as after a
    /// calibration pose, to within this).
    pub initial_sigma_rad: f64,
    /// Sigma of the joint-centre acceleration mismatch, m/s² (accelerometer noise, skin and
    /// strap motion).
    pub accel_sigma: f64,
    /// Extra mismatch sigma per (rad/s)² of the larger of the two sensors' centripetal terms
    /// and per rad/s² of angular acceleration, m: lever-arm errors grow with both.
    pub accel_sigma_per_lever: f64,
    /// Initial sigma of an estimated lever arm, m (per component; start at zero).
    pub lever_sigma_m: f64,
    /// Random walk of an estimated lever arm, m/√s (lets it follow strap movement).
    pub lever_walk: f64,
    /// Initial sigma of each gyro bias component, rad/s (start at zero).
    pub bias_sigma: f64,
    /// Random walk of the gyro biases, rad/s/√s.
    pub bias_walk: f64,
    /// Initial sigma of each accelerometer's board-fixed offset, m/s² per component (start at
    /// zero); 0: the offsets are not estimated (the accelerometers are calibrated).
    pub accel_offset_sigma: f64,
    /// Random walk of the accelerometer offsets, m/s²/√s (temperature drift).
    pub accel_offset_walk: f64,
    /// Sigma of the relative angular rate across the constrained axes, rad/s (gyro noise,
    /// joint play).
    pub rate_sigma: f64,
    /// Extra sigma per rad/s of relative rate, for the error of the estimated axes.
    pub rate_sigma_rel: f64,
    /// Time constant of the joint-axis estimate (exponential forgetting), s.
    pub axis_tau_s: f64,
    /// Relative-rate energy (rad/s)² the axis estimate needs before it is used.
    pub axis_min_energy: f64,
    /// The axis is used once this share of the relative-rate energy lies along it (hinge) or
    /// this share lies outside the normal (universal joint).
    pub axis_confidence: f64,
}

impl JointConfig {
    /// The one parameter set used everywhere (see `docs/joint.md` for how it was chosen).
    pub const DEFAULT: JointConfig = JointConfig {
        orientation_walk: 0.003,
        initial_sigma_rad: 1.0,
        accel_sigma: 0.3,
        accel_sigma_per_lever: 0.01,
        lever_sigma_m: 0.2,
        lever_walk: 1e-4,
        bias_sigma: 0.01,
        bias_walk: 1e-5,
        accel_offset_sigma: 0.0,
        accel_offset_walk: 0.0,
        rate_sigma: 0.05,
        rate_sigma_rel: 0.2,
        axis_tau_s: 30.0,
        axis_min_energy: 0.25,
        axis_confidence: 0.9,
    };

    /// [`JointConfig::DEFAULT`] for boards whose accelerometers carry datasheet calibration
    /// only (the garment's ADXL345: 0 g offsets of 40 mg in x, y and 60 mg in z, 1σ, thesis
    /// 3.4.2): each accelerometer's offset is estimated with a prior of 0.6 m/s² — the
    /// datasheet's z spread; not fitted to any run — and a drift of 10⁻³ m/s²/√s.
    pub const UNCALIBRATED_ACCEL: JointConfig = JointConfig {
        accel_offset_sigma: 0.6,
        accel_offset_walk: 1e-3,
        ..JointConfig::DEFAULT
    };

    /// Check every field.
    pub fn validate(&self) -> Result<(), InvalidJointConfig> {
        let positive = [
            ("orientation_walk", self.orientation_walk),
            ("initial_sigma_rad", self.initial_sigma_rad),
            ("accel_sigma", self.accel_sigma),
            ("lever_sigma_m", self.lever_sigma_m),
            ("rate_sigma", self.rate_sigma),
            ("bias_sigma", self.bias_sigma),
            ("axis_tau_s", self.axis_tau_s),
            ("axis_min_energy", self.axis_min_energy),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(InvalidJointConfig::NotPositive(name));
            }
        }
        let non_negative = [
            ("accel_sigma_per_lever", self.accel_sigma_per_lever),
            ("lever_walk", self.lever_walk),
            ("bias_walk", self.bias_walk),
            ("rate_sigma_rel", self.rate_sigma_rel),
            ("accel_offset_sigma", self.accel_offset_sigma),
            ("accel_offset_walk", self.accel_offset_walk),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(InvalidJointConfig::Negative(name));
            }
        }
        if !(self.axis_confidence > 0.5 && self.axis_confidence < 1.0) {
            return Err(InvalidJointConfig::AxisConfidence);
        }
        Ok(())
    }
}

impl Default for JointConfig {
    fn default() -> JointConfig {
        JointConfig::DEFAULT
    }
}
