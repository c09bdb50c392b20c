//! The hinge constraint (1 DoF): the relative angular rate, in a's frame, lies along one axis
//! fixed in a (Seel et al. 2012, "Joint axis and position estimation from inertial measurement
//! data by exploiting kinematic constraints"; Laidig et al. 2017, "Exploiting kinematic
//! constraints to compensate magnetic disturbances when calculating joint angles of
//! approximate hinge joints from orientations estimated by inertial sensors"). The axis is
//! learned online as the principal direction of the relative rate; its perpendicular part is
//! then a measurement of the relative orientation: a wrong estimate `q̂` turns a's rate into b's
//! frame wrongly whenever the two segments turn together about another axis.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::filter::{Block, Jacobian};

/// Online estimate of a direction fixed in a's frame: the principal eigenvector of the
/// exponentially weighted second moment of the relative rate (one power-iteration step per
/// sample: bounded cost, and the estimate follows slowly-changing straps).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisEstimate {
    moment: Matrix3<f64>,
    axis: Vector3<f64>,
    started: bool,
}

impl Default for AxisEstimate {
    fn default() -> AxisEstimate {
        AxisEstimate {
            moment: Matrix3::zeros(),
            axis: Vector3::x(),
            started: false,
        }
    }
}

impl AxisEstimate {
    /// Take one relative rate `w` with forgetting gain `k` (= dt / τ).
    pub fn update(&mut self, w: &Vector3<f64>, k: f64) {
        self.moment += (w * w.transpose() - self.moment) * k;
        if !self.started {
            // Start from the first clear rotation rather than an arbitrary axis.
            if w.norm_squared() > 0.01 {
                self.axis = w.normalize();
                self.started = true;
            }
            return;
        }
        let next = self.moment * self.axis;
        let n = next.norm();
        if n > 1e-12 && n.is_finite() {
            self.axis = next / n;
        }
    }

    /// The axis (unit), meaningful once [`AxisEstimate::is_confident`].
    pub fn axis(&self) -> Vector3<f64> {
        self.axis
    }

    /// Whether the relative rate has at least `min_energy` (rad/s)² of energy and at least
    /// the share `share` of it lies along the axis (compared without a division: this runs
    /// every sample, on the filter's chain of dependent steps).
    pub fn is_confident(&self, min_energy: f64, share: f64) -> bool {
        let energy = self.moment.trace();
        energy >= min_energy
            && energy > 0.0
            && self.axis.dot(&(self.moment * self.axis)) >= share * energy
    }
}

/// The hinge measurement at one sample: `P⊥ (q̂ ω_b − ω_a) = 0`, `P⊥ = I − j jᵀ`, taken as its
/// two components along a basis `E = [e₁ e₂]` of the plane perpendicular to `j` (the third,
/// along `j`, is `0 = 0` and carries nothing). With `q = Exp(δθ) q̂` the relative rate is
/// `ŵ − [u]× δθ` (`u = q̂ ω_b`), so `H_θ = −Eᵀ [u]×`. Returns H, the innovation, the
/// variances and `Eᵀ` (for the bias columns).
pub fn hinge_measurement(
    axis: &Vector3<f64>,
    w: &Vector3<f64>,
    u: &Vector3<f64>,
    var: f64,
) -> (
    Jacobian<2>,
    SVector<f64, 2>,
    SVector<f64, 2>,
    SMatrix<f64, 2, 3>,
) {
    // A basis of the plane perpendicular to the unit axis without a square root (Duff et
    // al. 2017, "Building an orthonormal basis, revisited", JCGT 6(1)); the two rows have
    // equal noise, so which basis of the plane does not change the update.
    let sign = 1.0f64.copysign(axis.z);
    let a = -1.0 / (sign + axis.z);
    let b = axis.x * axis.y * a;
    let e1 = Vector3::new(1.0 + sign * axis.x * axis.x * a, sign * b, -sign * axis.x);
    let e2 = Vector3::new(b, sign + axis.y * axis.y * a, -axis.y);
    let et = SMatrix::<f64, 2, 3>::from_rows(&[e1.transpose(), e2.transpose()]);
    let mut h = Jacobian::default();
    h.set(Block::Theta, -et * u.cross_matrix());
    (h, -(et * w), SVector::<f64, 2>::repeat(var), et)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_converges_to_the_dominant_direction() {
        let mut a = AxisEstimate::default();
        let j = Vector3::new(0.2, 0.9, -0.3).normalize();
        let side = Vector3::new(1.0, 0.0, 0.0).cross(&j).normalize();
        for i in 0..5000 {
            let t = i as f64 * 0.01;
            let w = j * (3.0 * (2.0 * t).sin()) + side * (0.1 * (7.0 * t).cos());
            a.update(&w, 0.01 / 10.0);
        }
        assert!(a.axis().dot(&j).abs() > 0.999);
        assert!(a.is_confident(1.0, 0.99));
        assert!(!a.is_confident(1.0, 0.9999));
    }

    #[test]
    fn the_measurement_basis_spans_the_plane_perpendicular_to_any_axis() {
        // The square-root-free basis has its one special case at axis.z = −1 (and the sign
        // flips at z = ±0): all of them, the coordinate axes and a spread of directions.
        let mut axes = vec![
            Vector3::z(),
            -Vector3::z(),
            Vector3::x(),
            -Vector3::y(),
            Vector3::new(0.6, 0.8, 0.0),
            Vector3::new(0.6, 0.8, -0.0),
        ];
        for i in 0..50 {
            let (a, b) = (i as f64 * 0.37, i as f64 * 1.13);
            axes.push(Vector3::new(a.cos() * b.sin(), a.sin() * b.sin(), b.cos()));
        }
        for axis in axes {
            let w = Vector3::new(0.3, -0.2, 0.9);
            let (_, y, _, et) = hinge_measurement(&axis, &w, &Vector3::x(), 1.0);
            let (e1, e2) = (et.row(0).transpose(), et.row(1).transpose());
            for (v, what) in [(e1.norm() - 1.0, "|e1|"), (e2.norm() - 1.0, "|e2|")] {
                assert!(v.abs() < 1e-12, "{axis:?}: {what} off by {v}");
            }
            for (v, what) in [
                (e1.dot(&e2), "e1·e2"),
                (e1.dot(&axis), "e1·j"),
                (e2.dot(&axis), "e2·j"),
            ] {
                assert!(v.abs() < 1e-12, "{axis:?}: {what} = {v}");
            }
            // The innovation is the rate's part off the axis, whatever the basis.
            let off = w - axis * axis.dot(&w);
            assert!((y.norm() - off.norm()).abs() < 1e-12, "{axis:?}");
        }
    }
}
