//! Sensitivities of the LPR530AL pair from turns between still poses (thesis sec. 3.4.4).
//!
//! [`GyroCalibration::fit_sensitivity`] (the idea of Tedaldi,
//! Pretto and Menegatti, ICRA 2014): between two still poses on a jig the accelerometer gives
//! the gravity direction in board axes at both ends, and integrating the gyro rates over the
//! turn with the right sensitivities must carry the first direction onto the second. One scale
//! factor per board axis is fitted, minimising Σ‖g_after − R(s)ᵀ·g_before‖² over the turns by
//! Levenberg–Marquardt with an exact Jacobian. Board z is the mean of chips A and B, so only
//! their mean sensitivity is observable: one z factor scales both (a 2 % error on one chip and
//! −2 % on the other cancel in the mean and cannot be told apart). The 1× outputs share the
//! sensing element and so the scale of the 4× output of the same chip axis.
//!
//! ```
//! use fusion::calibration::{GyroCalibration, GyroTurn, TurnSample};
//! use protocol::{GyroCounts, Saturation};
//!
//! // A part whose x, y, z sensitivities are 2 % low, 3 % and 1 % high.
//! let truth = GyroCalibration::DATASHEET.with_sensitivity_scale([0.98, 1.03, 1.01]);
//! let zero = truth.zero_4x[0] as u16;
//! // One second at 90 counts above zero on output `k` (≈ 87°), from a tilted pose.
//! let samples = |k: usize| {
//!     let mut c = [zero; 4];
//!     c[k] += 90;
//!     if k == 1 { c[3] += 90 } // z is measured by both chips
//!     let counts = GyroCounts { a_x: c[0], a_z: c[1], b_y: c[2], b_z: c[3] };
//!     vec![TurnSample { counts, saturation: Saturation::default() }; 60]
//! };
//! let (x, y, z) = (samples(0), samples(2), samples(1));
//! let turn = |s, before| {
//!     let t = GyroTurn { gravity_before: before, gravity_after: before, samples: s,
//!         dt_s: 1.0 / 60.0, zero_4x: Some([f64::from(zero); 4]), zero_1x: None };
//!     GyroTurn { gravity_after: truth.carry_gravity(&t).unwrap(), ..t }
//! };
//! let turns = [turn(&x, [0.0, 0.6, 0.8]), turn(&y, [0.6, 0.0, 0.8]), turn(&z, [0.8, 0.0, 0.6])];
//! let fit = GyroCalibration::DATASHEET.fit_sensitivity(&turns).unwrap();
//! assert!((fit.scale[1] - 1.03).abs() < 1e-6 && fit.rms_fit_rad < 1e-6);
//! // The first two never turn the board about z: that scale is not observed.
//! assert!(GyroCalibration::DATASHEET.fit_sensitivity(&turns[..2]).is_err());
//! ```

use nalgebra::{Matrix3, Vector3};
use protocol::{GyroCounts, Saturation};

use super::GyroCalibration;
use crate::calibration::lm::{levenberg_marquardt, LmOptions};
use crate::calibration::FitError;

/// Fewest turns [`GyroCalibration::fit_sensitivity`] accepts: each turn fixes two degrees of
/// freedom (a direction), and there are three scales.
pub const MIN_TURNS: usize = 2;

/// Least rotation across gravity, rad, the turns must show the least-observed combination of
/// scales through (the square root of the smallest eigenvalue of the Gauss–Newton normal matrix
/// JᵀJ at the start): 0.5 rad, so a 1 % scale error moves the predicted gravity by 0.29° (root
/// sum square over the turns), the size of one pose's gravity-direction error after the
/// accelerometer fit. Below it the noise of a few turns would set the scale.
pub const MIN_OBSERVED_ROTATION_RAD: f64 = 0.5;

/// Largest fitted scale error accepted, as a fraction: 15 %, seven times the 2 % (1σ) spread
/// assumed for the LPR530AL's initial sensitivity (SENSORS.md; sim-bus): a fit further off is
/// more likely a wrongly cut turn than the part.
pub const MAX_SCALE_ERROR: f64 = 0.15;

/// One gyro sample of a turn: the four counts as sent and which came from the 1× output.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TurnSample {
    /// The counts, `[a_x, a_z, b_y, b_z]`.
    pub counts: GyroCounts,
    /// Outputs sent from the 1× output (the 4× one saturated).
    pub saturation: Saturation,
}

/// The board turned from one still pose to the next, the unit of the sensitivity fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroTurn<'a> {
    /// The accelerometer's still reading before the turn, board axes (only its direction is
    /// used, so g or m/s² alike).
    pub gravity_before: [f64; 3],
    /// The still reading after the turn.
    pub gravity_after: [f64; 3],
    /// The gyro samples from the still pose before to the one after, in order, one per `dt_s`
    /// (the rate of each holds until the next: the packets' sample-and-hold).
    pub samples: &'a [TurnSample],
    /// Sample period, s.
    pub dt_s: f64,
    /// Zero-rate counts of the 4× outputs for this turn (e.g. the mean of the still poses at its
    /// ends, which follows the bias drift, thesis sec. 3.4.4); `None`: the calibration's.
    pub zero_4x: Option<[f64; 4]>,
    /// Zero-rate counts of the 1× outputs for this turn (e.g.
    /// [`GyroCalibration::zero_1x_following`] the 4× ones); `None`: the calibration's.
    pub zero_1x: Option<[f64; 4]>,
}

/// Why [`GyroCalibration::fit_sensitivity`] refused.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GyroScaleError {
    /// Fewer turns than [`MIN_TURNS`].
    TooFewTurns {
        /// Turns needed.
        needed: usize,
        /// Turns given.
        got: usize,
    },
    /// Turn `index` has no samples, a zero or non-finite gravity reading, or a sample period
    /// that is not a positive number.
    BadTurn {
        /// Index into the turns.
        index: usize,
    },
    /// The turns do not observe the scales: their least-observed combination (mostly board axis
    /// `axis`, 0 = x) is seen through only `rotation_rad` of rotation across gravity (turns
    /// about the gravity direction alone show nothing).
    Unobserved {
        /// Board axis, 0 = x, 1 = y, 2 = z.
        axis: usize,
        /// √λ_min of JᵀJ, rad.
        rotation_rad: f64,
    },
    /// A fitted scale is more than [`MAX_SCALE_ERROR`] from 1.
    Implausible {
        /// The fitted scales, x, y, z.
        scale: [f64; 3],
    },
    /// The least-squares solver failed.
    Fit(FitError),
}

impl core::fmt::Display for GyroScaleError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        const AXES: [&str; 3] = ["x", "y", "z"];
        match self {
            GyroScaleError::TooFewTurns { needed, got } => {
                write!(
                    f,
                    "too few turns between still poses: need {needed}, got {got}"
                )
            }
            GyroScaleError::BadTurn { index } => write!(
                f,
                "turn {index} has no samples, no gravity direction or no sample period"
            ),
            GyroScaleError::Unobserved { axis, rotation_rad } => write!(
                f,
                "the turns do not observe the board {} sensitivity: rotation across gravity \
                 {:.1}° (need {:.1}°); turn the board about {} with that axis away from vertical",
                AXES[(*axis).min(2)],
                rotation_rad.to_degrees(),
                MIN_OBSERVED_ROTATION_RAD.to_degrees(),
                AXES[(*axis).min(2)]
            ),
            GyroScaleError::Implausible { scale } => write!(
                f,
                "fitted scales {:.4} {:.4} {:.4} are more than {:.0} % from the datasheet",
                scale[0],
                scale[1],
                scale[2],
                MAX_SCALE_ERROR * 100.0
            ),
            GyroScaleError::Fit(e) => write!(f, "the scale fit failed: {e}"),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for GyroScaleError {}

/// A sensitivity fit ([`GyroCalibration::fit_sensitivity`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroScaleFit {
    /// The calibration with its sensitivities scaled by `scale`.
    pub calibration: GyroCalibration,
    /// Fitted sensitivity ÷ the starting one, per board axis x, y, z (z: both chips).
    pub scale: [f64; 3],
    /// Standard error of each scale (1σ), from the residual scatter and (JᵀJ)⁻¹.
    pub scale_sd: [f64; 3],
    /// Rotation across gravity each board axis was seen through, rad (√ of JᵀJ's diagonal).
    pub observed_rad: [f64; 3],
    /// Root-mean-square angle between the measured and predicted gravity after each turn with
    /// the starting sensitivities, rad.
    pub rms_start_rad: f64,
    /// The same with the fitted sensitivities, rad.
    pub rms_fit_rad: f64,
    /// Turns used.
    pub turns: usize,
}

/// One turn's carried gravity and its derivative at one scale (the fit's cache).
#[derive(Clone, Copy)]
struct Carried {
    turn: usize,
    scale: Vector3<f64>,
    gravity: Vector3<f64>,
    derivative: Matrix3<f64>,
}

fn skew(u: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -u.z, u.y, u.z, 0.0, -u.x, -u.y, u.x, 0.0)
}

/// Exp(u) on SO(3) and its right Jacobian J_r(u), with Exp(u + δ) ≈ Exp(u)·Exp(J_r(u)·δ)
/// (Rodrigues; series below 1 mrad, where the closed forms lose digits).
fn exp_and_right_jacobian(u: &Vector3<f64>) -> (Matrix3<f64>, Matrix3<f64>) {
    let th2 = u.norm_squared();
    let th = libm::sqrt(th2);
    let (a, b, c) = if th < 1e-3 {
        (1.0 - th2 / 6.0, 0.5 - th2 / 24.0, 1.0 / 6.0 - th2 / 120.0)
    } else {
        let (sn, cs) = (libm::sin(th), libm::cos(th));
        (sn / th, (1.0 - cs) / th2, (th - sn) / (th2 * th))
    };
    let k = skew(u);
    let k2 = k * k;
    let i = Matrix3::identity();
    (i + k * a + k2 * b, i - k * b + k2 * c)
}

fn unit(v: [f64; 3]) -> Option<Vector3<f64>> {
    let v = Vector3::from(v);
    let n = v.norm();
    (n.is_finite() && n > 0.0).then(|| v / n)
}

impl GyroTurn<'_> {
    fn directions(&self) -> Option<(Vector3<f64>, Vector3<f64>)> {
        if self.samples.is_empty() || !(self.dt_s.is_finite() && self.dt_s > 0.0) {
            return None;
        }
        for z in [&self.zero_4x, &self.zero_1x].into_iter().flatten() {
            if !z.iter().all(|v| v.is_finite()) {
                return None;
            }
        }
        Some((unit(self.gravity_before)?, unit(self.gravity_after)?))
    }
}

impl GyroCalibration {
    /// The calibration with the sensitivities of board axis x, y and z multiplied by
    /// `scale[0..3]`: x → A x, y → B y, z → A z and B z; 4× and 1× alike (one sensing element).
    pub fn with_sensitivity_scale(&self, scale: [f64; 3]) -> GyroCalibration {
        // Output order [a_x, a_z, b_y, b_z] → board axis.
        let by_output = [scale[0], scale[2], scale[1], scale[2]];
        let mut out = *self;
        for (i, k) in by_output.iter().enumerate() {
            out.sens_4x[i] = (f64::from(self.sens_4x[i]) * k) as f32;
            out.sens_1x[i] = (f64::from(self.sens_1x[i]) * k) as f32;
        }
        out
    }

    /// Zero-rate counts of the 1× outputs that carry the rate bias the 4× levels `zero_4x` show:
    /// each one's offset from the datasheet level, ÷ the 4×/1× gain (both outputs amplify one
    /// sensing element's rate around the zero-rate level, LPR530AL datasheet). Still data never
    /// shows the 1× outputs; [`DATASHEET`](Self::DATASHEET)'s 1× level leaves the chip's whole
    /// bias in every saturated sample.
    pub fn zero_1x_following(&self, zero_4x: [f64; 4]) -> [f64; 4] {
        let ds = GyroCalibration::DATASHEET;
        core::array::from_fn(|i| {
            let gain = f64::from(self.sens_1x[i]) / f64::from(self.sens_4x[i]);
            let gain = if gain.is_finite() { gain } else { 0.0 };
            f64::from(ds.zero_1x[i]) + (zero_4x[i] - f64::from(ds.zero_4x[i])) * gain
        })
    }

    /// Board rates, rad/s, in f64 for the fit (as [`rates`](Self::rates), faults aside).
    fn board_rates_f64(
        &self,
        s: &TurnSample,
        zero_4x: Option<&[f64; 4]>,
        zero_1x: Option<&[f64; 4]>,
    ) -> [f64; 3] {
        let c = [s.counts.a_x, s.counts.a_z, s.counts.b_y, s.counts.b_z];
        let sat = [
            s.saturation.a_x,
            s.saturation.a_z,
            s.saturation.b_y,
            s.saturation.b_z,
        ];
        let (mut r, mut w) = ([0.0f64; 4], [0.0f64; 4]);
        for i in 0..4 {
            let (zero, sens) = if sat[i] {
                (
                    zero_1x.map_or(f64::from(self.zero_1x[i]), |z| z[i]),
                    f64::from(self.sens_1x[i]),
                )
            } else {
                (
                    zero_4x.map_or(f64::from(self.zero_4x[i]), |z| z[i]),
                    f64::from(self.sens_4x[i]),
                )
            };
            let sens = if sens == 0.0 || !sens.is_finite() {
                1.0
            } else {
                sens
            };
            r[i] = (f64::from(c[i]) - zero) / sens;
            w[i] = sens * sens;
        }
        [r[0], r[2], (w[1] * r[1] + w[3] * r[3]) / (w[1] + w[3])]
    }

    /// Gravity in board axes after `turn` as the rates with sensitivities × `scale` carry it
    /// from `before` (unit), and its derivative with respect to `scale` (columns x, y, z).
    ///
    /// Board rates ω: gravity in board axes turns as ġ = −ω × g, so over one sample
    /// g ← Exp(u)·g with u = −ω·dt. With ω = ω₀ ⊘ s, ∂u/∂s_j = (ω_j·dt / s_j)·e_j, and
    /// ∂(Exp(u)·g)/∂u = −Exp(u)·[g]×·J_r(u), carried along with the gravity.
    fn carry(
        &self,
        turn: &GyroTurn,
        before: Vector3<f64>,
        scale: &Vector3<f64>,
    ) -> (Vector3<f64>, Matrix3<f64>) {
        let mut g = before;
        let mut d = Matrix3::<f64>::zeros();
        let dt = turn.dt_s;
        for s in turn.samples {
            let w0 = Vector3::from(self.board_rates_f64(
                s,
                turn.zero_4x.as_ref(),
                turn.zero_1x.as_ref(),
            ));
            let w = w0.component_div(scale);
            let u = -w * dt;
            let (e, jr) = exp_and_right_jacobian(&u);
            let du = Matrix3::from_diagonal(&w.component_div(scale)) * dt;
            d = e * (d - skew(&g) * jr * du);
            g = e * g;
        }
        (g, d)
    }

    /// Gravity direction (unit, board axes) after `turn` as this calibration's rates carry the
    /// direction before it. `None` for a turn [`fit_sensitivity`](Self::fit_sensitivity)
    /// would call bad.
    pub fn carry_gravity(&self, turn: &GyroTurn) -> Option<[f64; 3]> {
        let (before, _) = turn.directions()?;
        let (g, _) = self.carry(turn, before, &Vector3::repeat(1.0));
        Some(g.into())
    }

    /// Angle between the measured gravity after `turn` and the one this calibration predicts,
    /// rad. `None` for a bad turn.
    pub fn gravity_prediction_error(&self, turn: &GyroTurn) -> Option<f64> {
        let (_, after) = turn.directions()?;
        let g = Vector3::from(self.carry_gravity(turn)?);
        Some(libm::atan2(g.cross(&after).norm(), g.dot(&after)))
    }

    /// Fit one sensitivity scale per board axis from turns between still poses (see the module
    /// docs), starting from this calibration's sensitivities and using its zero rates (or each
    /// turn's own). Refuses turns that do not observe every axis ([`MIN_OBSERVED_ROTATION_RAD`])
    /// and scales more than [`MAX_SCALE_ERROR`] off.
    pub fn fit_sensitivity(&self, turns: &[GyroTurn]) -> Result<GyroScaleFit, GyroScaleError> {
        if turns.len() < MIN_TURNS {
            return Err(GyroScaleError::TooFewTurns {
                needed: MIN_TURNS,
                got: turns.len(),
            });
        }
        for (index, t) in turns.iter().enumerate() {
            if t.directions().is_none() {
                return Err(GyroScaleError::BadTurn { index });
            }
        }
        let dirs = |t: &GyroTurn| t.directions().unwrap_or_default();
        // Normal matrix JᵀJ, cost and the rms angle at `scale`.
        let normal = |scale: &Vector3<f64>| {
            let (mut jtj, mut cost, mut sq) = (Matrix3::<f64>::zeros(), 0.0, 0.0);
            for t in turns {
                let (before, after) = dirs(t);
                let (g, d) = self.carry(t, before, scale);
                jtj += d.transpose() * d;
                cost += (after - g).norm_squared();
                let angle = libm::atan2(g.cross(&after).norm(), g.dot(&after));
                sq += angle * angle;
            }
            (jtj, cost, libm::sqrt(sq / turns.len() as f64))
        };
        let ones = Vector3::repeat(1.0);
        let (jtj0, _, rms_start_rad) = normal(&ones);
        // Observability: the least-observed combination of scales, and the axis it is mostly.
        let eig = jtj0.symmetric_eigen();
        let k = eig.eigenvalues.imin();
        let rotation_rad = libm::sqrt(eig.eigenvalues[k].max(0.0));
        if rotation_rad.is_nan() || rotation_rad < MIN_OBSERVED_ROTATION_RAD {
            return Err(GyroScaleError::Unobserved {
                axis: eig.eigenvectors.column(k).iamax(),
                rotation_rad,
            });
        }
        // One residual per component of each turn's predicted gravity; the carry is shared by a
        // turn's three, so the last one is kept.
        let mut last: Option<Carried> = None;
        let fit = levenberg_marquardt(ones, 3 * turns.len(), LmOptions::default(), |i, s| {
            let k = i / 3;
            let (g, d) = match last {
                Some(c) if c.turn == k && c.scale == *s => (c.gravity, c.derivative),
                _ => {
                    let (before, _) = dirs(&turns[k]);
                    let (g, d) = self.carry(&turns[k], before, s);
                    last = Some(Carried {
                        turn: k,
                        scale: *s,
                        gravity: g,
                        derivative: d,
                    });
                    (g, d)
                }
            };
            let (_, after) = dirs(&turns[k]);
            let c = i % 3;
            (after[c] - g[c], -d.row(c).transpose())
        })
        .map_err(GyroScaleError::Fit)?;
        let s = fit.params;
        let scale: [f64; 3] = s.into();
        if scale
            .iter()
            .any(|v| !v.is_finite() || (v - 1.0).abs() > MAX_SCALE_ERROR)
        {
            return Err(GyroScaleError::Implausible { scale });
        }
        let (jtj, cost, rms_fit_rad) = normal(&s);
        // Two degrees of freedom per turn (a direction), three parameters.
        let dof = (2 * turns.len()).saturating_sub(3).max(1) as f64;
        let var = cost / dof;
        let scale_sd = match jtj.try_inverse() {
            Some(inv) => core::array::from_fn(|j| libm::sqrt((var * inv[(j, j)]).max(0.0))),
            None => [f64::NAN; 3],
        };
        Ok(GyroScaleFit {
            calibration: self.with_sensitivity_scale(scale),
            scale,
            scale_sd,
            observed_rad: core::array::from_fn(|j| libm::sqrt(jtj0[(j, j)])),
            rms_start_rad,
            rms_fit_rad,
            turns: turns.len(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use nalgebra::UnitQuaternion;

    /// Integer zero levels, so synthetic counts are exact.
    fn start() -> GyroCalibration {
        GyroCalibration {
            zero_4x: [380.0, 383.0, 379.0, 381.0],
            zero_1x: [381.0, 382.0, 380.0, 381.0],
            ..GyroCalibration::DATASHEET
        }
    }

    /// Gravity before each synthetic turn, and the turn's peak offsets (4× counts) about board
    /// x, y, z: single axes, mixtures, and one past the 4× range about x (sent from 1×).
    const POSES: [([f64; 3], [f64; 3]); 8] = [
        ([0.3, 0.5, 0.8], [250.0, 0.0, 0.0]),
        ([-0.7, 0.2, 0.6], [0.0, 250.0, 0.0]),
        ([0.8, 0.6, 0.0], [0.0, 0.0, 250.0]),
        ([0.1, -0.9, 0.4], [150.0, -120.0, 80.0]),
        ([0.0, 0.0, -1.0], [-200.0, 90.0, -60.0]),
        ([0.5, -0.5, -0.7], [60.0, 200.0, -150.0]),
        ([-0.2, 0.9, -0.3], [420.0, 0.0, 40.0]),
        ([0.9, 0.1, 0.4], [-100.0, -100.0, 200.0]),
    ];

    /// Min-jerk bump with peak 1 at τ = ½.
    fn bump(tau: f64) -> f64 {
        30.0 * tau * tau * (1.0 - tau) * (1.0 - tau) / 1.875
    }

    /// Counts for board offsets `d` (4× counts per axis); x beyond the 4× range from 1×.
    fn counts(cal: &GyroCalibration, d: [f64; 3]) -> TurnSample {
        let z4 = cal.zero_4x;
        let sat_x = d[0].abs() > 300.0;
        let a_x = if sat_x {
            f64::from(cal.zero_1x[0]) + d[0] * f64::from(cal.sens_1x[0] / cal.sens_4x[0])
        } else {
            f64::from(z4[0]) + d[0]
        };
        TurnSample {
            counts: GyroCounts {
                a_x: a_x.round() as u16,
                a_z: (f64::from(z4[1]) + d[2]).round() as u16,
                b_y: (f64::from(z4[2]) + d[1]).round() as u16,
                b_z: (f64::from(z4[3]) + d[2]).round() as u16,
            },
            saturation: Saturation {
                a_x: sat_x,
                ..Saturation::default()
            },
        }
    }

    /// The true board rate of `s` for a part whose sensitivities are `k` × `cal`'s (written
    /// out here, apart from the code under test).
    fn true_rate(cal: &GyroCalibration, k: [f64; 3], s: &TurnSample) -> Vector3<f64> {
        let (zx, sx) = if s.saturation.a_x {
            (cal.zero_1x[0], cal.sens_1x[0])
        } else {
            (cal.zero_4x[0], cal.sens_4x[0])
        };
        let r = |c: u16, zero: f32, sens: f32, k: f64| {
            (f64::from(c) - f64::from(zero)) / (f64::from(sens) * k)
        };
        Vector3::new(
            r(s.counts.a_x, zx, sx, k[0]),
            r(s.counts.b_y, cal.zero_4x[2], cal.sens_4x[2], k[1]),
            r(s.counts.a_z, cal.zero_4x[1], cal.sens_4x[1], k[2]),
        )
    }

    /// The synthetic turns: one second at 60 Hz each, the rate's direction drifting during the
    /// turn; gravity after from a quaternion integration of the true rates held per sample.
    fn synthetic(k: [f64; 3]) -> Vec<(Vec<TurnSample>, [f64; 3], [f64; 3])> {
        let cal = start();
        POSES
            .iter()
            .map(|(before, peak)| {
                let samples: Vec<TurnSample> = (0..60)
                    .map(|i| {
                        let tau = (i as f64 + 0.5) / 60.0;
                        let b = bump(tau);
                        counts(
                            &cal,
                            [
                                peak[0] * b * (1.0 + 0.3 * tau),
                                peak[1] * b * (1.0 - 0.4 * tau),
                                peak[2] * b,
                            ],
                        )
                    })
                    .collect();
                let mut q = UnitQuaternion::identity();
                for s in &samples {
                    q *= UnitQuaternion::from_scaled_axis(true_rate(&cal, k, s) / 60.0);
                }
                let g = Vector3::from(*before).normalize();
                (samples, g.into(), (q.inverse() * g).into())
            })
            .collect()
    }

    fn turns<'a>(data: &'a [(Vec<TurnSample>, [f64; 3], [f64; 3])]) -> Vec<GyroTurn<'a>> {
        data.iter()
            .map(|(s, b, a)| GyroTurn {
                gravity_before: *b,
                gravity_after: *a,
                samples: s,
                dt_s: 1.0 / 60.0,
                zero_4x: None,
                zero_1x: None,
            })
            .collect()
    }

    #[test]
    fn sensitivity_fit_recovers_known_scales() {
        let k = [0.97, 1.02, 1.015];
        let data = synthetic(k);
        let t = turns(&data);
        let fit = start().fit_sensitivity(&t).unwrap();
        for j in 0..3 {
            assert!(
                (fit.scale[j] / k[j] - 1.0).abs() < 1e-6,
                "axis {j}: {:?} vs {k:?}",
                fit.scale
            );
            assert!(fit.observed_rad[j] > 1.0, "{:?}", fit.observed_rad);
        }
        assert_eq!(fit.turns, POSES.len());
        // 2–3 % scale errors on ~100° turns leave degrees; the fit leaves nothing.
        assert!(
            fit.rms_start_rad > 1f64.to_radians(),
            "{}",
            fit.rms_start_rad
        );
        assert!(fit.rms_fit_rad < 1e-6, "{}", fit.rms_fit_rad);
        assert!(fit.scale_sd.iter().all(|v| *v < 1e-6), "{:?}", fit.scale_sd);
        // The written calibration: x → A x, y → B y, z → both z outputs; 1× as 4×.
        let c = fit.calibration;
        let ds = GyroCalibration::DATASHEET;
        for (i, j) in [(0, 0), (1, 2), (2, 1), (3, 2)] {
            assert!((f64::from(c.sens_4x[i] / ds.sens_4x[i]) - fit.scale[j]).abs() < 1e-6);
            assert!((f64::from(c.sens_1x[i] / ds.sens_1x[i]) - fit.scale[j]).abs() < 1e-6);
        }
        assert_eq!(c.zero_4x, start().zero_4x);
        // The fitted calibration predicts every turn.
        for turn in &t {
            assert!(c.gravity_prediction_error(turn).unwrap() < 1e-5);
        }
        // Each turn's own zero levels are used when given: a wrong one spoils the fit.
        let mut off = t.clone();
        for turn in &mut off {
            turn.zero_4x = Some([390.0, 383.0, 379.0, 381.0]);
        }
        let bad = start().fit_sensitivity(&off);
        assert!(
            bad.map_or(true, |f| f.rms_fit_rad > 1e-3),
            "a 10-count zero error went unnoticed"
        );
        // So are its 1× levels (one turn has 1× samples of x): wrong by 2 counts, that turn
        // is mispredicted.
        let mut off = t.clone();
        for turn in &mut off {
            turn.zero_1x = Some([383.0, 382.0, 380.0, 381.0]);
        }
        let f = start().fit_sensitivity(&off).unwrap();
        assert!(f.rms_fit_rad > 1e-3, "{}", f.rms_fit_rad);
    }

    #[test]
    fn one_x_zero_levels_follow_the_4x_bias() {
        let ds = GyroCalibration::DATASHEET;
        let base = f64::from(ds.zero_4x[0]);
        // 8 counts of bias at 4× are 8 · 0.83/3.33 ≈ 2 counts at 1×, the same rate.
        let z = ds.zero_1x_following([base + 8.0, base, base - 4.0, base]);
        let gain = 0.83 / 3.33;
        assert!(
            (z[0] - f64::from(ds.zero_1x[0]) - 8.0 * gain).abs() < 1e-5,
            "{z:?}"
        );
        assert!((z[1] - f64::from(ds.zero_1x[1])).abs() < 1e-9);
        assert!((z[2] - f64::from(ds.zero_1x[2]) + 4.0 * gain).abs() < 1e-5);
        // Scaling both sensitivities alike keeps the gain.
        let scaled = ds.with_sensitivity_scale([1.05, 1.0, 1.0]);
        assert!((scaled.zero_1x_following([base + 8.0; 4])[0] - z[0]).abs() < 1e-5);
    }

    #[test]
    fn datasheet_data_gives_unit_scales() {
        let data = synthetic([1.0; 3]);
        let fit = start().fit_sensitivity(&turns(&data)).unwrap();
        assert!(
            fit.scale.iter().all(|s| (s - 1.0).abs() < 1e-4),
            "{:?}",
            fit.scale
        );
        assert!(fit.rms_start_rad < 1e-6 && fit.rms_fit_rad < 1e-6);
    }

    #[test]
    fn continuous_motion_sampled_at_60_hz_gives_the_scales() {
        // A continuous turn with a turning rate axis, sampled at the start of each 1/60 s and
        // quantised to whole counts; the truth integrated in 40 steps per sample.
        let k = [1.03, 0.985, 0.99];
        let cal = start();
        let data: Vec<(Vec<TurnSample>, [f64; 3], [f64; 3])> = POSES
            .iter()
            .map(|(before, peak)| {
                let rate = |t: f64| {
                    let tau = t; // a 1 s turn
                    let b = bump(tau);
                    [
                        peak[0] * b * (1.0 + 0.3 * tau),
                        peak[1] * b * (1.0 - 0.4 * tau),
                        peak[2] * b,
                    ]
                };
                // Offsets in counts → board rate of the true part (4× path).
                let omega = |d: [f64; 3]| {
                    Vector3::new(
                        d[0] / (f64::from(cal.sens_4x[0]) * k[0]),
                        d[1] / (f64::from(cal.sens_4x[2]) * k[1]),
                        d[2] / (f64::from(cal.sens_4x[1]) * k[2]),
                    )
                };
                let samples: Vec<TurnSample> = (0..=60)
                    .map(|i| counts(&cal, rate(i as f64 / 60.0)))
                    .collect();
                let mut q = UnitQuaternion::identity();
                let steps = 60 * 40;
                for i in 0..steps {
                    let t = (i as f64 + 0.5) / steps as f64;
                    q *= UnitQuaternion::from_scaled_axis(omega(rate(t)) / steps as f64);
                }
                let g = Vector3::from(*before).normalize();
                (samples, g.into(), (q.inverse() * g).into())
            })
            .collect();
        let fit = cal.fit_sensitivity(&turns(&data)).unwrap();
        for (j, (got, want)) in fit.scale.iter().zip(k).enumerate() {
            let e = got / want - 1.0;
            // Measured: −3.4e-4, +0.1e-4, −4.3e-4 — whole counts (±½ count ≈ ±0.5 °/s, ±2 °/s
            // on the 1× output) leave ~0.05° per turn, ≈ 2·10⁻⁴ (1σ) on the scales over 8 turns.
            assert!(e.abs() < 1e-3, "axis {j}: {e:+.2e} ({:?})", fit.scale);
        }
        assert!(fit.rms_fit_rad < 0.1f64.to_radians(), "{}", fit.rms_fit_rad);
    }

    #[test]
    fn unobserved_axes_are_refused() {
        let cal = start();
        let run = |pairs: &[([f64; 3], [f64; 3])]| {
            let data: Vec<_> = pairs
                .iter()
                .map(|(before, peak)| {
                    let samples: Vec<TurnSample> = (0..60)
                        .map(|i| {
                            let b = bump((i as f64 + 0.5) / 60.0);
                            counts(&cal, peak.map(|p| p * b))
                        })
                        .collect();
                    let mut q = UnitQuaternion::identity();
                    for s in &samples {
                        q *= UnitQuaternion::from_scaled_axis(true_rate(&cal, [1.0; 3], s) / 60.0);
                    }
                    let g = Vector3::from(*before).normalize();
                    (samples, g.into(), (q.inverse() * g).into())
                })
                .collect();
            cal.fit_sensitivity(&turns(&data))
        };
        // Every turn about board x: y and z never turn.
        let e = run(&[
            ([0.0, 0.0, 1.0], [250.0, 0.0, 0.0]),
            ([0.0, 1.0, 0.0], [-200.0, 0.0, 0.0]),
            ([0.3, 0.5, 0.8], [150.0, 0.0, 0.0]),
        ]);
        let unobserved = match e {
            Err(GyroScaleError::Unobserved { axis, rotation_rad }) => (axis, rotation_rad),
            other => panic!("turns about x alone fitted: {other:?}"),
        };
        assert!(unobserved.0 != 0 && unobserved.1 < 1e-9, "{unobserved:?}");
        // Turns about the gravity direction alone show nothing, whatever the axis.
        let e = run(&[
            ([0.0, 0.0, 1.0], [0.0, 0.0, 250.0]),
            ([1.0, 0.0, 0.0], [250.0, 0.0, 0.0]),
            ([0.0, -1.0, 0.0], [0.0, 200.0, 0.0]),
        ]);
        let Err(err) = e else {
            panic!("turns about gravity fitted: {e:?}")
        };
        assert!(matches!(err, GyroScaleError::Unobserved { .. }), "{err:?}");
        let text = std::format!("{err}");
        assert!(text.contains("do not observe"), "{text}");
        // Too few turns, and a turn without a gravity direction.
        let data = synthetic([1.0; 3]);
        let mut t = turns(&data);
        assert_eq!(
            cal.fit_sensitivity(&t[..1]),
            Err(GyroScaleError::TooFewTurns { needed: 2, got: 1 })
        );
        t[3].gravity_after = [0.0; 3];
        assert_eq!(
            cal.fit_sensitivity(&t),
            Err(GyroScaleError::BadTurn { index: 3 })
        );
    }

    #[test]
    fn absurd_scales_are_refused() {
        let data = synthetic([0.8, 1.0, 1.0]);
        let e = start().fit_sensitivity(&turns(&data));
        let Err(GyroScaleError::Implausible { scale }) = e else {
            panic!("a 20 % scale error accepted: {e:?}")
        };
        assert!((scale[0] - 0.8).abs() < 1e-6, "{scale:?}");
    }

    #[test]
    fn carry_derivative_matches_finite_differences() {
        let data = synthetic([1.0; 3]);
        let cal = start();
        let s = Vector3::new(0.98, 1.01, 1.02);
        for turn in turns(&data) {
            let (before, _) = turn.directions().unwrap();
            let (_, d) = cal.carry(&turn, before, &s);
            for j in 0..3 {
                let h = 1e-6;
                let mut sp = s;
                let mut sm = s;
                sp[j] += h;
                sm[j] -= h;
                let fd =
                    (cal.carry(&turn, before, &sp).0 - cal.carry(&turn, before, &sm).0) / (2.0 * h);
                assert!(
                    (fd - d.column(j)).norm() < 1e-7 * (1.0 + fd.norm()),
                    "column {j}: {fd} vs {}",
                    d.column(j)
                );
            }
        }
    }
}
