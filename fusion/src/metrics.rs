//! Error measures: the thesis' error angle between unit vectors (sec. 5.1, 5.2) and BROAD's
//! orientation errors (`bench/broad_eval.py`), computed the same way as that script, in f64.

use nalgebra::UnitQuaternion;

/// The angle between two vectors, rad, in [0, π] (`atan2(|u×v|, u·v)`, accurate at 0 and π).
/// `None` if either is zero or not finite.
pub fn error_angle(u: [f32; 3], v: [f32; 3]) -> Option<f32> {
    let u = u.map(|x| x as f64);
    let v = v.map(|x| x as f64);
    if !u.iter().chain(v.iter()).all(|x| x.is_finite()) {
        return None;
    }
    let nu = libm::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
    let nv = libm::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if nu == 0.0 || nv == 0.0 {
        return None;
    }
    let c = [
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    ];
    let cross = libm::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
    let dot = u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
    Some(libm::atan2(cross, dot) as f32)
}

/// BROAD's per-sample orientation errors, rad.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OrientationError {
    /// Total rotation angle of q_e = q_est ⊗ q_truth⁻¹: `2·acos(|w|)`.
    pub total: f64,
    /// Rotation about the vertical: `2·atan(|z/w|)` (π when w = 0).
    pub heading: f64,
    /// Tilt, independent of heading: `2·acos(√(w² + z²))`.
    pub inclination: f64,
}

/// BROAD's errors between scalar-first quaternions `[w, x, y, z]` (sensor → ENU), normalised
/// first as `broad_eval.py` does. `None` for zero or non-finite input.
pub fn orientation_error_wxyz(est: [f64; 4], truth: [f64; 4]) -> Option<OrientationError> {
    let norm = |q: &[f64; 4]| libm::sqrt(q.iter().map(|c| c * c).sum::<f64>());
    let (na, nb) = (norm(&est), norm(&truth));
    if !(na.is_finite() && nb.is_finite() && na > 0.0 && nb > 0.0) {
        return None;
    }
    let [aw, ax, ay, az] = est.map(|c| c / na);
    // Inverse of the (unit) truth.
    let [bw, bx, by, bz] = [
        truth[0] / nb,
        -truth[1] / nb,
        -truth[2] / nb,
        -truth[3] / nb,
    ];
    let w = aw * bw - ax * bx - ay * by - az * bz;
    let z = aw * bz + ax * by - ay * bx + az * bw;
    let w = w.abs();
    let total = 2.0 * libm::acos(w.min(1.0));
    let heading = if w > 0.0 {
        2.0 * libm::atan((z / w).abs())
    } else {
        core::f64::consts::PI
    };
    let inclination = 2.0 * libm::acos(libm::sqrt(w * w + z * z).min(1.0));
    Some(OrientationError {
        total,
        heading,
        inclination,
    })
}

/// As [`orientation_error_wxyz`] for nalgebra quaternions.
pub fn orientation_error(
    est: &UnitQuaternion<f32>,
    truth: &UnitQuaternion<f32>,
) -> Option<OrientationError> {
    let w = |q: &UnitQuaternion<f32>| [q.w as f64, q.i as f64, q.j as f64, q.k as f64];
    orientation_error_wxyz(w(est), w(truth))
}

/// Running root-mean-square of errors (BROAD's per-trial RMSE).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Rms {
    sum_sq: f64,
    n: u64,
}

impl Rms {
    /// Add one error; non-finite values are ignored.
    pub fn add(&mut self, e: f64) {
        if e.is_finite() {
            self.sum_sq += e * e;
            self.n += 1;
        }
    }

    /// Samples added.
    pub fn count(&self) -> u64 {
        self.n
    }

    /// √(Σe²/n), or `None` before any sample.
    pub fn value(&self) -> Option<f64> {
        (self.n > 0).then(|| libm::sqrt(self.sum_sq / self.n as f64))
    }
}

/// RMS of BROAD's three errors.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OrientationRms {
    /// Total.
    pub total: Rms,
    /// Heading.
    pub heading: Rms,
    /// Inclination.
    pub inclination: Rms,
}

impl OrientationRms {
    /// Add one sample's errors.
    pub fn add(&mut self, e: OrientationError) {
        self.total.add(e.total);
        self.heading.add(e.heading);
        self.inclination.add(e.inclination);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn error_angle_matches_table_5_1() {
        // Table 5.1, 30° step: measured (0.623, 0.603, 0.498), expected (0.725, 0.478, 0.496),
        // error 9.25°.
        let e = error_angle([0.623, 0.603, 0.498], [0.725, 0.478, 0.496]).unwrap();
        assert!((e.to_degrees() - 9.25).abs() < 0.1, "{}", e.to_degrees());
        assert!(error_angle([1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]).unwrap() > 3.1);
        assert!(error_angle([0.0; 3], [1.0, 0.0, 0.0]).is_none());
    }

    #[test]
    fn broad_errors_split_heading_and_tilt() {
        let truth = UnitQuaternion::from_euler_angles(0.2, -0.4, 1.0);
        // A pure heading error (about ENU z, applied on the earth side).
        let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.3);
        let e = orientation_error(&(yaw * truth), &truth).unwrap();
        assert!((e.total - 0.3).abs() < 1e-5 && (e.heading - 0.3).abs() < 1e-5);
        assert!(e.inclination.abs() < 1e-3);
        // A pure tilt error.
        let tilt = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.2);
        let e = orientation_error(&(tilt * truth), &truth).unwrap();
        assert!((e.inclination - 0.2).abs() < 1e-5 && e.heading.abs() < 1e-5);
        // q and −q are the same orientation.
        let e = orientation_error_wxyz([-1.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]).unwrap();
        assert!(e.total.abs() < 1e-12);
        assert!(orientation_error_wxyz([0.0; 4], [1.0, 0.0, 0.0, 0.0]).is_none());
        let mut r = Rms::default();
        r.add(3.0);
        r.add(4.0);
        r.add(f64::NAN);
        assert!((r.value().unwrap() - 12.5f64.sqrt()).abs() < 1e-12);
    }
}
