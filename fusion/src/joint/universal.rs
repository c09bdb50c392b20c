//! The universal-joint constraint (2 DoF): axis j₁ fixed in a, axis j₂ fixed in b, and the
//! relative rate `w = θ̇₁ j₁ + θ̇₂ q j₂` (a frame) never has a component along their common
//! normal `n = j₁ × q j₂` (Laidig et al. 2022, "Magnetometer-free realtime inertial motion
//! tracking by exploitation of kinematic constraints in 2-DoF joints"; Olsson et al. 2020 for
//! the 2-DoF model). A wrong relative heading tilts `n` and shows up as a component along it.
//!
//! The axes are learned online without an initial guess: two relative rates a moment apart
//! span the plane of j₁ and the current `q j₂`, so their cross product is perpendicular to j₁
//! in a's frame (and, seen in b's frame, to j₂). Each axis is the least-excited direction of
//! the moment of those cross products (one inverse power-iteration step per sample).

use nalgebra::{Matrix3, SVector, Vector3};

use super::filter::{Block, Jacobian};

/// Samples between the two rates whose cross product gives a plane normal.
const LAG: usize = 5;

/// The two axes and the statistics that learn them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UniversalAxes {
    /// Moment of the plane normals in a's frame (its null direction is j₁).
    normals_a: Matrix3<f64>,
    /// The same in b's frame (j₂).
    normals_b: Matrix3<f64>,
    j1: Vector3<f64>,
    j2: Vector3<f64>,
    /// Recent relative rates, a frame and b frame (ring buffer).
    recent_a: [Vector3<f64>; LAG],
    recent_b: [Vector3<f64>; LAG],
    next: usize,
    filled: usize,
    /// Mean square relative rate, and mean square of its part along the normal.
    energy: f64,
    residual: f64,
}

impl Default for UniversalAxes {
    fn default() -> UniversalAxes {
        UniversalAxes {
            normals_a: Matrix3::zeros(),
            normals_b: Matrix3::zeros(),
            j1: Vector3::new(1.0, 1.0, 1.0).normalize(),
            j2: Vector3::new(1.0, -1.0, 1.0).normalize(),
            recent_a: [Vector3::zeros(); LAG],
            recent_b: [Vector3::zeros(); LAG],
            next: 0,
            filled: 0,
            energy: 0.0,
            residual: 0.0,
        }
    }
}

/// The axes' common normal at one sample, not normalised: `m = q j₂`, `c = j₁ × m`, and
/// `|c|²`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Normal {
    m: Vector3<f64>,
    c: Vector3<f64>,
    cc: f64,
}

/// One step of inverse power iteration towards the smallest eigenvector of a PSD moment.
fn towards_null(moment: &Matrix3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
    // (tr M · I − M) v: the shifted matrix's dominant eigenvector is M's least-excited one.
    let next = v * moment.trace() - moment * v;
    let n = next.norm();
    if n > 1e-12 && n.is_finite() {
        next * (1.0 / n)
    } else {
        *v
    }
}

impl UniversalAxes {
    /// Take the relative rate `w` (a frame) under the current estimate `rot` (q as a rotation
    /// matrix) and the axes' `normal` at this sample (from [`UniversalAxes::normal`], before
    /// this update), forgetting gain `k`.
    pub fn update(
        &mut self,
        w: &Vector3<f64>,
        rot: &Matrix3<f64>,
        normal: Option<&Normal>,
        k: f64,
    ) {
        let w_b = rot.tr_mul(w);
        if self.filled == LAG {
            let c_a = w.cross(&self.recent_a[self.next]);
            let c_b = w_b.cross(&self.recent_b[self.next]);
            self.normals_a += (c_a * c_a.transpose() - self.normals_a) * k;
            self.normals_b += (c_b * c_b.transpose() - self.normals_b) * k;
            self.j1 = towards_null(&self.normals_a, &self.j1);
            self.j2 = towards_null(&self.normals_b, &self.j2);
        }
        self.recent_a[self.next] = *w;
        self.recent_b[self.next] = w_b;
        self.next = (self.next + 1) % LAG;
        self.filled = (self.filled + 1).min(LAG);
        if let Some(normal) = normal {
            let along = normal.c.dot(w);
            self.energy += (w.norm_squared() - self.energy) * k;
            self.residual += (along * along / normal.cc - self.residual) * k;
        }
    }

    /// The normal `j₁ × q j₂` of the current axes under `rot`, if they are not (nearly)
    /// parallel (`|c| > 0.2`).
    pub fn normal(&self, rot: &Matrix3<f64>) -> Option<Normal> {
        let m = rot * self.j2;
        let c = self.j1.cross(&m);
        let cc = c.norm_squared();
        (cc > 0.04).then_some(Normal { m, c, cc })
    }

    /// Enough relative motion, and at least `share` of it in the plane of the axes.
    pub fn is_confident(&self, min_energy: f64, share: f64) -> bool {
        self.energy >= min_energy && self.residual <= (1.0 - share) * self.energy
    }

    /// Axis j₁ (a frame) and j₂ (b frame).
    pub fn axes(&self) -> (Vector3<f64>, Vector3<f64>) {
        (self.j1, self.j2)
    }

    /// The measurement `c · w = 0` at one sample (`u = q ω_b`, `c = j₁ × m`, `m = q j₂`), of
    /// noise variance `var |c|²` for a rate noise of `var` along the unit normal: the normal
    /// is not normalised, which keeps a square root and a division off the filter's chain of
    /// dependent steps. With `q = Exp(δθ) q̂`: `δw = δθ × u` and `δc = j₁ × (δθ × m)`, so
    /// `∂(c·w)/∂δθ = u × c + m × (w × j₁)`. Returns H, the innovation, the variance and `c`
    /// (for the bias columns).
    pub fn measurement(
        &self,
        w: &Vector3<f64>,
        u: &Vector3<f64>,
        normal: &Normal,
        var: f64,
    ) -> (Jacobian<1>, SVector<f64, 1>, f64, Vector3<f64>) {
        let Normal { m, c, cc } = *normal;
        let grad = u.cross(&c) + m.cross(&w.cross(&self.j1));
        let mut h = Jacobian::default();
        h.set(Block::Theta, grad.transpose());
        (h, SVector::<f64, 1>::new(-c.dot(w)), var * cc, c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    #[test]
    fn measurement_jacobian_matches_finite_differences() {
        let axes = UniversalAxes {
            j1: Vector3::new(0.1, 0.2, 0.97).normalize(),
            j2: Vector3::new(0.05, 0.99, 0.1).normalize(),
            ..UniversalAxes::default()
        };
        let q = UnitQuaternion::from_scaled_axis(Vector3::new(0.3, -0.2, 0.5));
        let rate_a = Vector3::new(0.4, -1.0, 0.7);
        let rate_b = Vector3::new(-0.3, 0.8, 1.1);
        let value = |q: &UnitQuaternion<f64>| {
            let w = q * rate_b - rate_a;
            axes.j1.cross(&(q * axes.j2)).dot(&w)
        };
        let u = q * rate_b;
        let rot = q.to_rotation_matrix().into_inner();
        let normal = axes.normal(&rot).unwrap();
        let (h, y, var, c) = axes.measurement(&(u - rate_a), &u, &normal, 0.5);
        let h = h.get(Block::Theta).unwrap();
        assert!((y[0] + value(&q)).abs() < 1e-5);
        // The rate noise along the unit normal, scaled to the unnormalised one.
        assert!((c - axes.j1.cross(&(q * axes.j2))).norm() < 1e-12);
        assert!((var - 0.5 * c.norm_squared()).abs() < 1e-12);
        for i in 0..3 {
            let mut d = Vector3::zeros();
            d[i] = 1e-3;
            let plus = value(&(UnitQuaternion::from_scaled_axis(d) * q));
            let minus = value(&(UnitQuaternion::from_scaled_axis(-d) * q));
            let numeric = (plus - minus) / 2e-3;
            assert!((numeric - h[i]).abs() < 2e-2, "{i}: {numeric} vs {}", h[i]);
        }
    }
}
