//! ADXL345 calibration (thesis sec. 3.4.2, 5.4): per-axis sensitivity and offset found by
//! minimising Σ(|a| − 1 g)² over still samples — the thesis used MATLAB's `fmincon`; we use
//! Levenberg–Marquardt — and a 9-parameter variant with cross-axis terms.
//!
//! Model (g, counts c):
//!
//! ```text
//! 6 parameters:  a_i = s_i·c_i − o_i                      (s in mg/LSB, o in mg)
//! 9 parameters:  a   = M·c − o,  M = | s_x   0    0  |
//!                                    | k_yx  s_y  0  |
//!                                    | k_zx  k_zy s_z|
//! ```
//!
//! The offset o is the reading at 0 g (Table 5.3's "offset"). M is lower triangular because
//! |a| does not change when a is rotated: a full 3×3 M would leave three rotation parameters
//! undetermined, and the triangular form fixes the board's x axis and xy plane to the sensor's.
//!
//! ```
//! use fusion::calibration::AccelCalibration;
//! // Six axis-extreme poses (method B) from a part with 3.8 mg/LSB and 20 mg offsets.
//! let (s, o) = (3.8, 20.0);
//! let poses: Vec<[f64; 3]> = [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0],
//!     [0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]
//!     .iter().map(|g| g.map(|a: f64| (a * 1000.0 + o) / s)).collect();
//! let cal = AccelCalibration::fit_6(&poses).unwrap();
//! assert!((cal.sensitivity_mg[0] - 3.8).abs() < 1e-6 && (cal.offset_mg[2] - 20.0).abs() < 1e-4);
//! ```

use nalgebra::{SVector, Vector3};
use protocol::AccelCounts;

use super::lm::{levenberg_marquardt, LmOptions};
use super::FitError;

/// Standard gravity, m/s² (the unit "g" of the calibration).
pub const STANDARD_GRAVITY: f64 = 9.806_65;

/// Datasheet typical sensitivity at full resolution, mg/LSB (ADXL345; thesis Table 5.3 A).
pub const DATASHEET_SENSITIVITY_MG: f64 = 3.9;

/// An accelerometer calibration: `a = M·c − o` in mg (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
pub struct AccelCalibration {
    /// s_x, s_y, s_z, mg/LSB.
    pub sensitivity_mg: [f64; 3],
    /// o_x, o_y, o_z: the output at 0 g, mg.
    pub offset_mg: [f64; 3],
    /// Cross-axis terms k_yx, k_zx, k_zy, mg/LSB (zero in the 6-parameter model).
    #[cfg_attr(feature = "std", serde(default))]
    pub cross_mg: [f64; 3],
}

impl Default for AccelCalibration {
    fn default() -> Self {
        AccelCalibration::DATASHEET
    }
}

/// min, max and mean of |a| over a set of still samples (Table 5.4), g.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagnitudeStats {
    /// Smallest |a|.
    pub min: f64,
    /// Largest |a|.
    pub max: f64,
    /// Mean |a|.
    pub mean: f64,
    /// Root-mean-square of |a| − 1 g.
    pub rms_error: f64,
}

impl AccelCalibration {
    /// Method A of sec. 5.4.2: datasheet typical values, 3.9 mg/LSB and no offset.
    pub const DATASHEET: AccelCalibration = AccelCalibration {
        sensitivity_mg: [DATASHEET_SENSITIVITY_MG; 3],
        offset_mg: [0.0; 3],
        cross_mg: [0.0; 3],
    };

    /// Acceleration in g from counts (f64, so averaged counts can be used).
    pub fn apply_g(&self, c: [f64; 3]) -> [f64; 3] {
        let s = self.sensitivity_mg;
        let k = self.cross_mg;
        let o = self.offset_mg;
        [
            (s[0] * c[0] - o[0]) / 1000.0,
            (k[0] * c[0] + s[1] * c[1] - o[1]) / 1000.0,
            (k[1] * c[0] + k[2] * c[1] + s[2] * c[2] - o[2]) / 1000.0,
        ]
    }

    /// Specific force in m/s² (board axes) from raw counts.
    pub fn apply(&self, c: AccelCounts) -> [f32; 3] {
        let g = self.apply_g([c.x as f64, c.y as f64, c.z as f64]);
        g.map(|v| (v * STANDARD_GRAVITY) as f32)
    }

    /// Table 5.4's statistics of |a| over still samples (counts). `None` for an empty set.
    pub fn magnitude_stats(&self, still: &[[f64; 3]]) -> Option<MagnitudeStats> {
        if still.is_empty() {
            return None;
        }
        let (mut min, mut max, mut sum, mut sq) = (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0.0);
        for c in still {
            let m = Vector3::from(self.apply_g(*c)).norm();
            min = min.min(m);
            max = max.max(m);
            sum += m;
            sq += (m - 1.0) * (m - 1.0);
        }
        let n = still.len() as f64;
        Some(MagnitudeStats {
            min,
            max,
            mean: sum / n,
            rms_error: libm::sqrt(sq / n),
        })
    }

    /// The 6-parameter fit (sensitivity and offset per axis) from still samples, in counts —
    /// one per sample or, better, the mean of each still pose. Needs at least 6 samples whose
    /// gravity directions span all three axes with both signs or enough slant to separate
    /// sensitivity from offset; otherwise [`FitError::IllConditioned`].
    pub fn fit_6(still: &[[f64; 3]]) -> Result<AccelCalibration, FitError> {
        check(still)?;
        let start = SVector::<f64, 6>::from_column_slice(&[
            DATASHEET_SENSITIVITY_MG,
            DATASHEET_SENSITIVITY_MG,
            DATASHEET_SENSITIVITY_MG,
            0.0,
            0.0,
            0.0,
        ]);
        let r = levenberg_marquardt(start, still.len(), LmOptions::default(), |i, t| {
            let c = still[i];
            let a =
                Vector3::new(t[0] * c[0] - t[3], t[1] * c[1] - t[4], t[2] * c[2] - t[5]) / 1000.0;
            let m = a.norm().max(1e-12);
            let u = a / m / 1000.0; // ∂|a|/∂(mg-level a)
            (
                m - 1.0,
                SVector::<f64, 6>::from_column_slice(&[
                    u.x * c[0],
                    u.y * c[1],
                    u.z * c[2],
                    -u.x,
                    -u.y,
                    -u.z,
                ]),
            )
        })?;
        let p = r.params;
        finish(AccelCalibration {
            sensitivity_mg: [p[0], p[1], p[2]],
            offset_mg: [p[3], p[4], p[5]],
            cross_mg: [0.0; 3],
        })
    }

    /// The 9-parameter fit (adds the cross-axis terms k_yx, k_zx, k_zy). Starts from the
    /// 6-parameter solution. Needs at least 9 well-spread samples.
    pub fn fit_9(still: &[[f64; 3]]) -> Result<AccelCalibration, FitError> {
        check(still)?;
        if still.len() < 9 {
            return Err(FitError::TooFewSamples {
                needed: 9,
                got: still.len(),
            });
        }
        let six = AccelCalibration::fit_6(still)?;
        let (s, o) = (six.sensitivity_mg, six.offset_mg);
        let start = SVector::<f64, 9>::from_column_slice(&[
            s[0], s[1], s[2], o[0], o[1], o[2], 0.0, 0.0, 0.0,
        ]);
        let r = levenberg_marquardt(start, still.len(), LmOptions::default(), |i, t| {
            let c = still[i];
            let a = Vector3::new(
                t[0] * c[0] - t[3],
                t[6] * c[0] + t[1] * c[1] - t[4],
                t[7] * c[0] + t[8] * c[1] + t[2] * c[2] - t[5],
            ) / 1000.0;
            let m = a.norm().max(1e-12);
            let u = a / m / 1000.0;
            (
                m - 1.0,
                SVector::<f64, 9>::from_column_slice(&[
                    u.x * c[0],
                    u.y * c[1],
                    u.z * c[2],
                    -u.x,
                    -u.y,
                    -u.z,
                    u.y * c[0],
                    u.z * c[0],
                    u.z * c[1],
                ]),
            )
        })?;
        let p = r.params;
        finish(AccelCalibration {
            sensitivity_mg: [p[0], p[1], p[2]],
            offset_mg: [p[3], p[4], p[5]],
            cross_mg: [p[6], p[7], p[8]],
        })
    }
}

fn check(still: &[[f64; 3]]) -> Result<(), FitError> {
    if still.len() < 6 {
        return Err(FitError::TooFewSamples {
            needed: 6,
            got: still.len(),
        });
    }
    if !still.iter().flatten().all(|v| v.is_finite()) {
        return Err(FitError::NonFinite);
    }
    Ok(())
}

/// A fit with a non-positive sensitivity fell into the mirror-image minimum (|a| is unchanged
/// by s → −s, o → −o) or is nonsense: refuse it.
fn finish(cal: AccelCalibration) -> Result<AccelCalibration, FitError> {
    if cal.sensitivity_mg.iter().all(|s| *s > 0.0) {
        Ok(cal)
    } else {
        Err(FitError::IllConditioned { rcond: 0.0 })
    }
}
